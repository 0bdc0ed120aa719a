// Known-background-colour classifiers (see key_colour.h).
#include "studio4d/segment/key_colour.h"

#include <algorithm>
#include <array>
#include <cstdint>

#include <opencv2/core.hpp>

#include "studio4d/core/error.h"

namespace studio4d::segment {

void ChromaOptions::Check() const {
  S4D_CHECK(ratio >= 1.0 && ratio <= 10.0, "chroma.ratio must be in [1, 10], got {}",
            ratio);
  S4D_CHECK(min_level >= 0 && min_level <= 255,
            "chroma.min_level must be in [0, 255], got {}", min_level);
}

void DarkOptions::Check() const {
  S4D_CHECK(threshold >= 0 && threshold <= 254,
            "dark.threshold must be in [0, 254], got {}", threshold);
  S4D_CHECK(min_auto >= 0 && min_auto <= max_auto && max_auto <= 254,
            "dark needs 0 <= min_auto <= max_auto <= 254, got {} and {}", min_auto,
            max_auto);
}

namespace {

void CheckBgr(const cv::Mat& bgr) {
  if (bgr.empty()) ThrowInputError("frame is empty");
  if (bgr.type() != CV_8UC3) {
    ThrowInputError("frame is not an 8-bit BGR image (type {})", bgr.type());
  }
}

// Otsu's threshold of a 256-bin histogram: the level t maximising the
// between-class variance of {<= t} and {> t}.
int OtsuThreshold(const std::array<int64_t, 256>& histogram) {
  double total = 0, sum = 0;
  for (int i = 0; i < 256; ++i) {
    total += static_cast<double>(histogram[i]);
    sum += static_cast<double>(i) * static_cast<double>(histogram[i]);
  }
  double below = 0, below_sum = 0, best = -1;
  int best_t = 0;
  for (int t = 0; t < 255; ++t) {
    below += static_cast<double>(histogram[t]);
    below_sum += static_cast<double>(t) * static_cast<double>(histogram[t]);
    const double above = total - below;
    if (below == 0 || above == 0) continue;
    const double m0 = below_sum / below, m1 = (sum - below_sum) / above;
    const double between = below * above * (m0 - m1) * (m0 - m1);
    if (between > best) {
      best = between;
      best_t = t;
    }
  }
  return best_t;
}

// The deepest valley of the smoothed histogram between the dark background's
// peak and Otsu's threshold. Otsu alone splits the two largest masses, which
// on a lit object are its bright faces and its shadowed ones: the shadows
// would go to the background. Below the object's shadows and above the
// background's lit folds the histogram has a valley; that is the threshold.
int ValleyBelow(const std::array<int64_t, 256>& histogram, int otsu) {
  constexpr int kHalfWindow = 4;
  std::array<double, 256> smooth{};
  for (int i = 0; i < 256; ++i) {
    double sum = 0;
    for (int j = std::max(0, i - kHalfWindow); j <= std::min(255, i + kHalfWindow); ++j) {
      sum += static_cast<double>(histogram[j]);
    }
    smooth[i] = sum;
  }
  int peak = 0;
  for (int i = 0; i <= otsu; ++i) {
    if (smooth[i] > smooth[peak]) peak = i;
  }
  double lowest = smooth[peak];
  for (int i = peak; i <= otsu; ++i) lowest = std::min(lowest, smooth[i]);
  // The middle of the highest run of bins at the minimum: of two equally
  // empty gaps (black | lit folds | object) the upper one keeps the folds out.
  int last = otsu;
  while (last > peak && smooth[last] > lowest) --last;
  int first = last;
  while (first > peak && smooth[first - 1] == lowest) --first;
  return (first + last) / 2;
}

}  // namespace

cv::Mat ChromaKeyMask(const cv::Mat& bgr, const ChromaOptions& options) {
  options.Check();
  CheckBgr(bgr);
  const int key = options.key == KeyColour::kGreen ? 1 : 0;
  const int a = key == 1 ? 0 : 1, b = 2;
  // Integer form of key >= ratio * other, exact for ratios in 1/256 steps.
  const int ratio256 = static_cast<int>(options.ratio * 256.0 + 0.5);
  const int min_level = options.min_level;
  cv::Mat mask(bgr.size(), CV_8UC1);
  for (int y = 0; y < bgr.rows; ++y) {
    const uint8_t* p = bgr.ptr<uint8_t>(y);
    uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      const int k = p[3 * x + key];
      const int other = std::max(p[3 * x + a], p[3 * x + b]);
      const bool screen = k >= min_level && 256 * k >= ratio256 * other;
      m[x] = screen ? 0 : 255;
    }
  }
  return mask;
}

cv::Mat DarkBackgroundMask(const cv::Mat& bgr, const DarkOptions& options,
                           int* threshold_used) {
  options.Check();
  CheckBgr(bgr);
  cv::Mat brightest(bgr.size(), CV_8UC1);
  std::array<int64_t, 256> histogram{};
  for (int y = 0; y < bgr.rows; ++y) {
    const uint8_t* p = bgr.ptr<uint8_t>(y);
    uint8_t* v = brightest.ptr<uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      v[x] = std::max({p[3 * x], p[3 * x + 1], p[3 * x + 2]});
      ++histogram[v[x]];
    }
  }
  const int threshold = options.threshold > 0
                            ? options.threshold
                            : std::clamp(ValleyBelow(histogram, OtsuThreshold(histogram)),
                                         options.min_auto, options.max_auto);
  if (threshold_used) *threshold_used = threshold;
  return brightest > threshold;
}

}  // namespace studio4d::segment
