// Segmentation of one instant: every camera's image of a frame -> its mask.
// The one place the drivers segment (the frame path's FrameProcessor, the
// `segment` command's SegmentCapture), so a mask means the same whichever
// command made it.
//
// The background models are built once per camera; since a Segmenter is not
// thread-safe, each frame in flight borrows a full set of per-camera
// segmenters from a pool, and one frame's cameras run in parallel.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "studio4d/segment/segmenter.h"

namespace studio4d::segment {

struct FrameMasks {
  // CV_8UC1 0/255, per camera; read-only (a mask made within a region is
  // written again by its segmenter once released: Segmenter::SegmentWithin).
  std::vector<cv::Mat> masks;
  std::vector<SegmentInfo> infos;  // per camera
  // What was segmented, when prepared. A camera segmented within its region
  // from an image prepared in parts (Prepare::fill) has only the parts read
  // made: its region (with the rows of its threshold sample); the other
  // pixels are undefined.
  std::vector<cv::Mat> images;
  double mean_foreground_fraction = 0;
};

class FrameSegmenter {
 public:
  // `backgrounds[c]`: camera c's background frames (BGR 8-bit; may be empty
  // for the methods that need none). InputError naming the camera when a
  // camera's frames make no model.
  FrameSegmenter(std::vector<std::string> cameras,
                 std::vector<std::vector<cv::Mat>> backgrounds,
                 const SegmentOptions& options);
  ~FrameSegmenter();
  FrameSegmenter(const FrameSegmenter&) = delete;
  FrameSegmenter& operator=(const FrameSegmenter&) = delete;

  int num_cameras() const;
  const std::vector<std::string>& cameras() const;
  const SegmentOptions& options() const;
  // Makes the per-camera segmenters of `frames` frames in flight now rather
  // than when the first such frames arrive (each set builds every camera's
  // background model).
  void Reserve(int frames) const;

  // Turns camera c's image into the one to segment (e.g. shrinks it); the
  // results land in FrameMasks::images. `whole(c, image)` makes all of it;
  // `fill` (optional), where a part can be made alone and alike (an area
  // shrink by a whole factor), makes only rows rect.y, rect.y + row_step,
  // ... of `rect` (in the prepared image's pixels) of `*prepared`, which is
  // already `size(c)` and of `type(c)` (when set; else the image's own: a raw
  // mosaic's prepared image is BGR): then a camera segmented within a region
  // has only what it reads made.
  struct Prepare {
    std::function<cv::Mat(int camera, const cv::Mat& image)> whole;
    std::function<cv::Size(int camera)> size;
    std::function<int(int camera)> type;
    std::function<void(int camera, const cv::Mat& image, const cv::Rect& rect,
                       int row_step, cv::Mat* prepared)>
        fill;
  };

  // The masks of one frame, cameras in parallel (on the caller's TBB arena).
  // Safe to call from several threads at once. InputError naming the camera
  // when its image is not the background's size or kind.
  //
  // `regions` (optional, one per camera, at the prepared images' size): where
  // each camera's foreground is known to lie; a camera with a non-empty
  // region is segmented there only (Segmenter::SegmentWithin, the threshold
  // from every `sample_row_step`-th row; 0: SampleRowStep of the image's
  // size), one with an empty region whole.
  FrameMasks Segment(const std::vector<cv::Mat>& images, const Prepare& prepare = {},
                     const std::vector<cv::Rect>& regions = {},
                     int sample_row_step = 0) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace studio4d::segment
