// The per-camera background model: what the empty studio looks like, built
// from the background frames of a capture (PAPER.md 3.2, "acquire a reference
// background image in the absence of any object").
//
// The reference image is the per-pixel, per-channel median of the frames, so
// that a few frames with a passing flicker or a sensor glitch do not move it.
// A per-pixel noise estimate (scaled median absolute deviation) is kept as
// well; docs/segmentation.md reports whether it helps each method.
#pragma once

#include <vector>

#include <opencv2/core/mat.hpp>

namespace studio4d::segment {

class BackgroundModel {
 public:
  BackgroundModel() = default;

  // Builds the model from N >= 1 BGR 8-bit frames of one camera, all of one
  // size. InputError if there are none, if one is empty or not 8-bit BGR, or
  // if the sizes differ (the message names the frame by its position).
  static BackgroundModel FromFrames(const std::vector<cv::Mat>& frames);

  // Per-pixel median (BGR 8-bit). For an even N the two middle values are
  // averaged and rounded up, so the result stays an 8-bit image.
  const cv::Mat& median() const { return median_; }
  // Per-pixel noise: 1.4826 x the median over frames of the largest channel
  // deviation from the median (CV_32F, grey levels); zero when N < 3, where a
  // spread cannot be told from the object.
  const cv::Mat& noise() const { return noise_; }
  int num_frames() const { return num_frames_; }
  cv::Size size() const { return median_.size(); }
  bool empty() const { return median_.empty(); }

 private:
  cv::Mat median_;
  cv::Mat noise_;
  int num_frames_ = 0;
};

// Throws InputError unless `frame` is a non-empty BGR 8-bit image of the size
// of `background`; `what` names the frame in the message ("frame 12 of cam03").
void CheckFrameMatchesBackground(const cv::Mat& frame, const BackgroundModel& background,
                                 const char* what);

}  // namespace studio4d::segment
