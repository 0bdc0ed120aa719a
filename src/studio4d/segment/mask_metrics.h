// Agreement of a foreground mask with the true one: precision, recall, F1
// (the Dice coefficient) and IoU (Jaccard), counted over pixels. Used by the
// tests and by `studio4d segment`'s report on synthetic captures.
#pragma once

#include <cstdint>

#include <opencv2/core/mat.hpp>

namespace studio4d::segment {

struct MaskScore {
  int64_t true_positive = 0;
  int64_t false_positive = 0;
  int64_t false_negative = 0;
  int64_t true_negative = 0;
  // Both masks empty: precision = recall = F1 = IoU = 1 (nothing to find,
  // nothing found). Otherwise a 0/0 ratio is 0.
  double precision = 0;
  double recall = 0;
  double f1 = 0;
  double iou = 0;
};

// Non-zero pixels are foreground in both CV_8UC1 masks. InputError if the
// sizes differ or a mask is not single-channel 8-bit.
MaskScore CompareMasks(const cv::Mat& mask, const cv::Mat& truth);

}  // namespace studio4d::segment
