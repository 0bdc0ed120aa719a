// Shrinking an image by a whole factor, as a sensor's binning does: each
// output pixel is the mean of its own factor x factor block. Because every
// output pixel depends on its block only, any part of the shrunk image can
// be made alone and comes out as it does in the whole, which lets the live
// path shrink only what segmentation reads.
#pragma once

#include <opencv2/core/mat.hpp>

namespace studio4d::core {

// True when `size` is a whole number of factor x factor blocks (factor >= 1).
bool ShrinksByBlocks(const cv::Size& size, int factor);

// `image` (8-bit, 1 to 4 channels, its size ShrinksByBlocks) shrunk to
// (width / factor) x (height / factor): each pixel the mean of its block,
// rounded to nearest, halves up. Factor 1 returns the image itself.
cv::Mat ShrinkByBlocks(const cv::Mat& image, int factor);

// The same for the pixels `rect` of the shrunk image only, written into
// `*shrunk`, which must already be the shrunk size and type; the rest of it
// is left as it is. With row_step > 1, only rows rect.y, rect.y + row_step,
// ... of the rectangle (a threshold's sample rows: made in one call, the
// rows ahead can be prefetched).
void ShrinkByBlocks(const cv::Mat& image, int factor, const cv::Rect& rect,
                    cv::Mat* shrunk, int row_step = 1);

}  // namespace studio4d::core
