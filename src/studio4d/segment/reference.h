// Test-only reference of the spherical segmentation (PAPER.md 3.2), written
// formula by formula in double precision with no tables, histograms or
// OpenCV morphology: equation (1) with atan and asin, nth_element medians,
// naive disc erosion/dilation and breadth-first connected components. The
// tests require the fast path (spherical.cc, morphology.cc) to give the same
// masks. Header-only; not part of the library.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <numbers>
#include <vector>

#include <opencv2/core.hpp>

#include "studio4d/segment/morphology.h"
#include "studio4d/segment/spherical.h"

namespace studio4d::segment::reference {

struct Levels {
  int rho = 0, theta = 0, phi = 0;
};

inline int Quantise(double normalised) {
  return static_cast<int>(std::floor(normalised * kSphericalLevels + 0.5));
}

// Equation (1), each coordinate normalised to [0, 1] and quantised.
inline Levels SphericalOf(int r, int g, int b) {
  const double R = r, G = g, B = b;
  const double rho = std::sqrt(R * R + G * G + B * B);
  double theta = 0;  // black and pure blue: undefined, 0 by convention
  if (R > 0) {
    theta = std::atan(G / R);
  } else if (G > 0) {
    theta = std::numbers::pi / 2;
  }
  const double phi = rho > 0 ? std::asin(std::sqrt(R * R + G * G) / rho) : 0.0;
  Levels l;
  l.rho = Quantise(rho / (255.0 * std::sqrt(3.0)));
  l.theta = Quantise(theta / (std::numbers::pi / 2));
  l.phi = Quantise(phi / (std::numbers::pi / 2));
  return l;
}

// The difference image (CV_32S, 1/16 level units, saturated at 65535).
inline cv::Mat Difference(const cv::Mat& frame, const cv::Mat& background,
                          const SphericalOptions& options) {
  std::vector<int> rho_levels;
  for (int y = 0; y < background.rows; ++y) {
    for (int x = 0; x < background.cols; ++x) {
      const cv::Vec3b b = background.at<cv::Vec3b>(y, x);
      rho_levels.push_back(SphericalOf(b[2], b[1], b[0]).rho);
    }
  }
  const size_t mid = (rho_levels.size() - 1) / 2;
  std::nth_element(rho_levels.begin(), rho_levels.begin() + mid, rho_levels.end());
  const IntegerWeights w = ToIntegerWeights(options, rho_levels[mid]);
  cv::Mat diff(frame.size(), CV_32S);
  for (int y = 0; y < frame.rows; ++y) {
    for (int x = 0; x < frame.cols; ++x) {
      const cv::Vec3b f = frame.at<cv::Vec3b>(y, x), b = background.at<cv::Vec3b>(y, x);
      const Levels lf = SphericalOf(f[2], f[1], f[0]), lb = SphericalOf(b[2], b[1], b[0]);
      const int angles =
          w.theta * std::abs(lf.theta - lb.theta) + w.phi * std::abs(lf.phi - lb.phi);
      const int c = DarkConfidence(std::min(lf.rho, lb.rho), options);
      const int d = w.rho * std::abs(lf.rho - lb.rho) + angles * c / 256;
      diff.at<int>(y, x) = std::min(d, 65535);
    }
  }
  return diff;
}

inline RobustThreshold Threshold(const cv::Mat& diff, const SphericalOptions& options) {
  std::vector<int> v(diff.begin<int>(), diff.end<int>());
  const size_t mid = (v.size() - 1) / 2;  // lower median
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  RobustThreshold t;
  t.median = v[mid];
  std::vector<int> deviations;
  for (int d : v) {
    if (d > t.median) deviations.push_back(d - t.median);
  }
  t.positives = static_cast<int>(deviations.size());
  if (!deviations.empty()) {
    const size_t m = (deviations.size() - 1) / 2;
    std::nth_element(deviations.begin(), deviations.begin() + m, deviations.end());
    t.scale = deviations[m];
  }
  const double scale = std::max<double>(t.scale, options.min_noise_scale * kWeightScale);
  const double max_median = options.max_background_median * kWeightScale;
  t.fallback = t.median > max_median;
  // Under the fallback s is no noise scale either: the threshold is absolute.
  t.threshold = t.fallback
                    ? max_median + options.k * options.min_noise_scale * kWeightScale
                    : t.median + options.k * scale;
  return t;
}

// Erosion (all disc neighbours inside the image set) or dilation (any).
inline cv::Mat Morph(const cv::Mat& mask, int radius, bool erode) {
  cv::Mat out(mask.size(), CV_8U);
  for (int y = 0; y < mask.rows; ++y) {
    for (int x = 0; x < mask.cols; ++x) {
      bool all = true, any = false;
      for (int dy = -radius; dy <= radius; ++dy) {
        for (int dx = -radius; dx <= radius; ++dx) {
          if (dx * dx + dy * dy > radius * radius + radius) continue;
          const int yy = y + dy, xx = x + dx;
          if (yy < 0 || xx < 0 || yy >= mask.rows || xx >= mask.cols) continue;
          const bool set = mask.at<uint8_t>(yy, xx) != 0;
          all &= set;
          any |= set;
        }
      }
      out.at<uint8_t>(y, x) = (erode ? all : any) ? 255 : 0;
    }
  }
  return out;
}

// Sets to `paint` the components of pixels equal to `value` for which
// select(area, touches_border) holds.
template <typename Select>
void PaintComponents(cv::Mat* mask, uint8_t value, bool eight, uint8_t paint,
                     Select select) {
  cv::Mat seen = cv::Mat::zeros(mask->size(), CV_8U);
  for (int y0 = 0; y0 < mask->rows; ++y0) {
    for (int x0 = 0; x0 < mask->cols; ++x0) {
      if (seen.at<uint8_t>(y0, x0) || mask->at<uint8_t>(y0, x0) != value) continue;
      std::vector<cv::Point> component;
      std::deque<cv::Point> queue{{x0, y0}};
      seen.at<uint8_t>(y0, x0) = 1;
      bool border = false;
      while (!queue.empty()) {
        const cv::Point p = queue.front();
        queue.pop_front();
        component.push_back(p);
        border |= p.x == 0 || p.y == 0 || p.x == mask->cols - 1 || p.y == mask->rows - 1;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            if ((dx == 0 && dy == 0) || (!eight && dx != 0 && dy != 0)) continue;
            const cv::Point q(p.x + dx, p.y + dy);
            if (q.x < 0 || q.y < 0 || q.x >= mask->cols || q.y >= mask->rows) continue;
            if (seen.at<uint8_t>(q) || mask->at<uint8_t>(q) != value) continue;
            seen.at<uint8_t>(q) = 1;
            queue.push_back(q);
          }
        }
      }
      if (select(static_cast<int>(component.size()), border)) {
        for (const cv::Point& p : component) mask->at<uint8_t>(p) = paint;
      }
    }
  }
}

inline cv::Mat Clean(const cv::Mat& raw, const CleanOptions& options) {
  cv::Mat m = raw.clone();
  if (options.open_radius > 0) {
    m = Morph(Morph(m, options.open_radius, true), options.open_radius, false);
  }
  if (options.close_radius > 0) {
    m = Morph(Morph(m, options.close_radius, false), options.close_radius, true);
  }
  const int64_t pixels = static_cast<int64_t>(m.rows) * m.cols;
  const int min_blob = MinBlobArea(options, pixels);
  const int max_hole = MaxHoleArea(options, pixels);
  PaintComponents(&m, 255, true, 0, [&](int area, bool) { return area < min_blob; });
  PaintComponents(&m, 0, false, 255,
                  [&](int area, bool border) { return !border && area < max_hole; });
  return m;
}

// The whole method: mask of `frame` against the background median.
inline cv::Mat SegmentSpherical(const cv::Mat& frame, const cv::Mat& background,
                                const SphericalOptions& options,
                                const CleanOptions& clean,
                                RobustThreshold* threshold = nullptr) {
  const cv::Mat diff = Difference(frame, background, options);
  const RobustThreshold t = Threshold(diff, options);
  if (threshold) *threshold = t;
  cv::Mat raw(frame.size(), CV_8U);
  for (int y = 0; y < frame.rows; ++y) {
    for (int x = 0; x < frame.cols; ++x) {
      raw.at<uint8_t>(y, x) = diff.at<int>(y, x) > t.threshold ? 255 : 0;
    }
  }
  return Clean(raw, clean);
}

}  // namespace studio4d::segment::reference
