// Mask cleaning after the threshold (PAPER.md 3.2: "clean the resulting
// object image using morphologic operations such as erosion and dilation by
// disc"): an opening removes speckle, a closing bridges thin gaps, then
// foreground blobs that are too small are dropped and background holes that
// are too small are filled. Shared by all segmentation methods.
#pragma once

#include <opencv2/core/mat.hpp>

namespace studio4d::segment {

struct CleanOptions {
  // Disc radius (px) of the opening (erode, then dilate); 0 skips it.
  int open_radius = 1;
  // Disc radius (px) of the closing (dilate, then erode); 0 skips it. Off by
  // default: it bridges the gap between legs and arms and the body.
  int close_radius = 0;
  // Foreground blobs (8-connected) smaller than this fraction of the image
  // are removed (1e-4 is 200 px at 1624x1236); 0 keeps all.
  double min_blob_fraction = 1e-4;
  // Background holes (4-connected, not touching the image border) smaller
  // than this fraction of the image are filled; 0 fills none.
  double max_hole_fraction = 1e-4;

  void Check() const;
};

// The disc of radius r: offsets with dx^2 + dy^2 <= r^2 + r (the digital disc
// of radius r + 1/2), as a (2r+1)^2 CV_8U kernel.
cv::Mat DiscKernel(int radius);

// Cleans a CV_8UC1 0/255 mask in place. Pixels outside the image neither
// erode nor dilate (OpenCV's default border for morphology).
void CleanMask(const CleanOptions& options, cv::Mat* mask);
// The same for a mask that is part of an image of `image_pixels` pixels
// (the blob and hole sizes are fractions of the whole image).
void CleanMask(const CleanOptions& options, cv::Mat* mask, int64_t image_pixels);

// The size thresholds in pixels for an image of `pixels` pixels.
int MinBlobArea(const CleanOptions& options, int64_t pixels);
int MaxHoleArea(const CleanOptions& options, int64_t pixels);

}  // namespace studio4d::segment
