// Per-channel gain estimate and compensation (see photometric.h).
#include "studio4d/segment/photometric.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/prefetch.h"
#include "studio4d/core/vector_clones.h"

namespace studio4d::segment {

// A histogram finds the bin that holds the median, and only that bin's values
// are selected. nth_element over all of them cost a fifth of the spherical
// method's time at half size: its comparisons of noisy ratios mispredict
// every other branch.
float MedianOfRatios(const std::vector<float>& values) {
  S4D_CHECK(!values.empty(), "MedianOfRatios of no values");
  constexpr int kBinsPerUnit = 1024, kBins = 16 * kBinsPerUnit;  // ratios < 16
  const auto bin = [](float v) {
    return std::min(kBins - 1, static_cast<int>(v * kBinsPerUnit));
  };
  std::vector<uint32_t> counts(kBins, 0);
  for (const float v : values) ++counts[bin(v)];
  const size_t k = values.size() / 2;
  size_t below = 0;
  int median_bin = 0;
  while (below + counts[median_bin] <= k) below += counts[median_bin++];
  std::vector<float> in_bin;
  in_bin.reserve(counts[median_bin]);
  for (const float v : values) {
    if (bin(v) == median_bin) in_bin.push_back(v);
  }
  std::nth_element(in_bin.begin(), in_bin.begin() + (k - below), in_bin.end());
  return in_bin[k - below];
}

ChannelGains EstimateChannelGains(const cv::Mat& frame, const cv::Mat& background,
                                  int max_samples) {
  S4D_CHECK(frame.type() == CV_8UC3 && background.type() == CV_8UC3 &&
                frame.size() == background.size(),
            "EstimateChannelGains needs two BGR 8-bit images of one size");
  const int64_t pixels = static_cast<int64_t>(frame.rows) * frame.cols;
  const int step = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(pixels) /
                                                          std::max(1, max_samples))));
  std::array<std::vector<float>, 3> ratios;
  const size_t expected = static_cast<size_t>((frame.rows + step - 1) / step) *
                          static_cast<size_t>((frame.cols + step - 1) / step);
  for (auto& r : ratios) r.reserve(expected);
  for (int y = step / 2; y < frame.rows; y += step) {
    if (const int ahead = y + core::kPrefetchRowsAhead * step; ahead < frame.rows) {
      core::PrefetchRange(frame.ptr(ahead), 3 * frame.cols);
      core::PrefetchRange(background.ptr(ahead), 3 * frame.cols);
    }
    const cv::Vec3b* f = frame.ptr<cv::Vec3b>(y);
    const cv::Vec3b* b = background.ptr<cv::Vec3b>(y);
    for (int x = step / 2; x < frame.cols; x += step) {
      bool usable = true;
      for (int c = 0; c < 3; ++c) {
        usable &= b[x][c] >= 16 && b[x][c] <= 240 && f[x][c] >= 16 && f[x][c] <= 240;
      }
      if (!usable) continue;
      for (int c = 0; c < 3; ++c) ratios[c].push_back(float(f[x][c]) / float(b[x][c]));
    }
  }
  ChannelGains gains;
  gains.samples = static_cast<int>(ratios[0].size());
  if (gains.samples < 100) return ChannelGains{};
  for (int c = 0; c < 3; ++c) gains.bgr[c] = MedianOfRatios(ratios[c]);
  return gains;
}

bool PlausibleCameraGains(const ChannelGains& gains) {
  const double mean = (gains.bgr[0] + gains.bgr[1] + gains.bgr[2]) / 3.0;
  if (!(mean >= 0.5 && mean <= 2.0)) return false;
  for (double g : gains.bgr) {
    if (!(g >= 0.8 * mean && g <= 1.25 * mean)) return false;
  }
  return true;
}

namespace {

// The S4D_VECTOR_CLONES loops (core/vector_clones.h): float multiply-add
// without contraction rounds alike in every clone.

S4D_VECTOR_CLONES
void CompensateRow(const uint8_t* __restrict f, const uint8_t* __restrict b,
                   const float* __restrict inverse, const uint8_t* __restrict clip_from,
                   int n, uint8_t* __restrict o) {
  for (int i = 0; i < n; ++i) {
    const float v = std::min(static_cast<float>(f[i]) * inverse[i] + 0.5f, 255.0f);
    const uint8_t scaled = static_cast<uint8_t>(static_cast<int>(v));
    const bool clipped = (f[i] >= 254) & (b[i] >= clip_from[i]);
    o[i] = clipped ? b[i] : scaled;
  }
}

}  // namespace

void CompensateFrame(const cv::Mat& frame, const cv::Mat& background,
                     const ChannelGains& gains, cv::Mat* out) {
  S4D_CHECK(frame.type() == CV_8UC3 && background.type() == CV_8UC3 &&
                frame.size() == background.size(),
            "CompensateFrame needs two BGR 8-bit images of one size");
  out->create(frame.size(), CV_8UC3);
  // Per element of an interleaved row: 1/gain and the background level from
  // which the compensated background would clip. Flat per-element arrays and
  // float arithmetic keep the loop free of lookups and branches, so it
  // vectorises (a per-channel table lookup took three times as long).
  const int n = frame.cols * 3;
  std::vector<float> inverse(n);
  std::vector<uint8_t> clip_from(n);
  for (int i = 0; i < n; ++i) {
    const double g = gains.bgr[i % 3];
    inverse[i] = static_cast<float>(1.0 / g);
    clip_from[i] = static_cast<uint8_t>(std::min(255.0, std::ceil(250.0 / g)));
  }
  for (int y = 0; y < frame.rows; ++y) {
    if (y + core::kPrefetchRowsAhead < frame.rows) {
      core::PrefetchRange(frame.ptr(y + core::kPrefetchRowsAhead), n);
      core::PrefetchRange(background.ptr(y + core::kPrefetchRowsAhead), n);
    }
    CompensateRow(frame.ptr<uint8_t>(y), background.ptr<uint8_t>(y), inverse.data(),
                  clip_from.data(), n, out->ptr<uint8_t>(y));
  }
}

}  // namespace studio4d::segment
