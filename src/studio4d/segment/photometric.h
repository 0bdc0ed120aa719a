// Photometric compensation of a frame against its camera's background, for
// cameras whose auto-exposure and auto white balance drift during a take: a
// gain per channel, estimated robustly from the pixels the background
// explains (the median of frame / background over well-exposed pixels: the
// actor is a minority of the image, so the median is the background's), is
// divided out before the comparison. Pixels clipped in the frame where the
// compensated background would clip too are given the background's value:
// clipping erased what they were, and a highlight that clips is not an actor.
#pragma once

#include <array>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace studio4d::segment {

struct ChannelGains {
  std::array<double, 3> bgr = {1, 1, 1};  // frame ~ gain * background
  int samples = 0;                        // pixels the estimate used
};

// Gains of `frame` relative to `background` (both BGR 8-bit, one size), from
// about `max_samples` pixels on a regular grid whose background and frame
// values are in [16, 240] (away from noise floor and clipping). Gains of 1
// when fewer than 100 pixels qualify.
// 8000 samples put the median's standard error near 0.1% for a background
// whose ratios spread by 5%; more cost time for nothing.
constexpr int kGainSamples = 8000;
ChannelGains EstimateChannelGains(const cv::Mat& frame, const cv::Mat& background,
                                  int max_samples = kGainSamples);

// The median EstimateChannelGains takes of each channel's ratios (all >= 0;
// non-empty): the value std::nth_element puts at size / 2, found in linear
// time. Exposed for tests.
float MedianOfRatios(const std::vector<float>& ratios);

// Whether gains look like a camera's exposure and white balance, not like a
// different scene: their mean within [0.5, 2] and each channel within
// [0.8, 1.25] of the mean. A frame filled by someone in front of the lens
// "fits" the background with gains like (3, 0.9, 4): that frame is
// foreground, not a white-balance change, and is not compensated.
bool PlausibleCameraGains(const ChannelGains& gains);

// frame / gains per channel, rounded; a channel at >= 254 in the frame whose
// background * gain is >= 250 takes the background's value.
void CompensateFrame(const cv::Mat& frame, const cv::Mat& background,
                     const ChannelGains& gains, cv::Mat* out);

}  // namespace studio4d::segment
