// Per-channel gain estimate and compensation (see photometric.h).
#include "studio4d/segment/photometric.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>

#include "studio4d/core/error.h"

namespace studio4d::segment {

ChannelGains EstimateChannelGains(const cv::Mat& frame, const cv::Mat& background,
                                  int max_samples) {
  S4D_CHECK(frame.type() == CV_8UC3 && background.type() == CV_8UC3 &&
                frame.size() == background.size(),
            "EstimateChannelGains needs two BGR 8-bit images of one size");
  const int64_t pixels = static_cast<int64_t>(frame.rows) * frame.cols;
  const int step = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(pixels) /
                                                          std::max(1, max_samples))));
  std::array<std::vector<float>, 3> ratios;
  for (int y = step / 2; y < frame.rows; y += step) {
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
  for (int c = 0; c < 3; ++c) {
    auto& r = ratios[c];
    std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
    gains.bgr[c] = r[r.size() / 2];
  }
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

void CompensateFrame(const cv::Mat& frame, const cv::Mat& background,
                     const ChannelGains& gains, cv::Mat* out) {
  S4D_CHECK(frame.type() == CV_8UC3 && background.type() == CV_8UC3 &&
                frame.size() == background.size(),
            "CompensateFrame needs two BGR 8-bit images of one size");
  out->create(frame.size(), CV_8UC3);
  // Per channel and input level: the compensated level, by table.
  std::array<std::array<uint8_t, 256>, 3> table;
  std::array<int, 3> clip_background;  // background levels that clip after the gain
  for (int c = 0; c < 3; ++c) {
    for (int v = 0; v < 256; ++v) {
      table[c][v] = cv::saturate_cast<uint8_t>(std::lround(v / gains.bgr[c]));
    }
    clip_background[c] = static_cast<int>(std::ceil(250.0 / gains.bgr[c]));
  }
  for (int y = 0; y < frame.rows; ++y) {
    const cv::Vec3b* f = frame.ptr<cv::Vec3b>(y);
    const cv::Vec3b* b = background.ptr<cv::Vec3b>(y);
    cv::Vec3b* o = out->ptr<cv::Vec3b>(y);
    for (int x = 0; x < frame.cols; ++x) {
      for (int c = 0; c < 3; ++c) {
        const bool clipped = f[x][c] >= 254 && b[x][c] >= clip_background[c];
        o[x][c] = clipped ? b[x][c] : table[c][f[x][c]];
      }
    }
  }
}

}  // namespace studio4d::segment
