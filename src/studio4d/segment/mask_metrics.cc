// Pixel-count agreement of two masks (see mask_metrics.h).
#include "studio4d/segment/mask_metrics.h"

#include <opencv2/core.hpp>

#include "studio4d/core/error.h"

namespace studio4d::segment {

MaskScore CompareMasks(const cv::Mat& mask, const cv::Mat& truth) {
  if (mask.type() != CV_8UC1 || truth.type() != CV_8UC1) {
    ThrowInputError("masks must be 8-bit single-channel (types {} and {})", mask.type(),
                    truth.type());
  }
  if (mask.size() != truth.size()) {
    ThrowInputError("mask is {}x{} but the true mask is {}x{}", mask.cols, mask.rows,
                    truth.cols, truth.rows);
  }
  MaskScore s;
  for (int y = 0; y < mask.rows; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    const uint8_t* t = truth.ptr<uint8_t>(y);
    int64_t tp = 0, fp = 0, fn = 0;
    for (int x = 0; x < mask.cols; ++x) {
      const int a = m[x] != 0, b = t[x] != 0;
      tp += a & b;
      fp += a & (1 - b);
      fn += (1 - a) & b;
    }
    s.true_positive += tp;
    s.false_positive += fp;
    s.false_negative += fn;
  }
  s.true_negative = static_cast<int64_t>(mask.rows) * mask.cols - s.true_positive -
                    s.false_positive - s.false_negative;
  const double tp = static_cast<double>(s.true_positive);
  const double fp = static_cast<double>(s.false_positive);
  const double fn = static_cast<double>(s.false_negative);
  if (tp + fp + fn == 0) {
    s.precision = s.recall = s.f1 = s.iou = 1;
    return s;
  }
  s.precision = tp + fp > 0 ? tp / (tp + fp) : 0;
  s.recall = tp + fn > 0 ? tp / (tp + fn) : 0;
  s.f1 = 2 * tp / (2 * tp + fp + fn);
  s.iou = tp / (tp + fp + fn);
  return s;
}

}  // namespace studio4d::segment
