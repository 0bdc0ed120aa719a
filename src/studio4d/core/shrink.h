// Shrinking an image by a whole factor, as a sensor's binning does: each
// output pixel is the mean of its own factor x factor block. Because every
// output pixel depends on its block only, any part of the shrunk image can
// be made alone and comes out as it does in the whole, which lets the live
// path shrink only what segmentation reads. The same for a raw RGGB mosaic:
// each 2x2 quad is one colour pixel, as a colour sensor's 2x2 binning gives.
#pragma once

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>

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

// A raw 8-bit RGGB mosaic (one channel; R at even rows and columns, B at
// odd ones, its size ShrinksByBlocks(size, 2)) at half size in BGR: each
// 2x2 quad is one pixel, its R and B the quad's own and its G the mean of
// the quad's two, halves up. Debayering at full size and then halving
// reads three times the bytes for the same half-size image (the colours'
// positions differ by a full-size pixel at most). `gains_bgr` (a camera's
// white balance, each in (0, 16), taken to 1/256) scale the channels,
// rounded to nearest and saturated at 255; all 1: none.
cv::Mat HalveRggb(const cv::Mat& mosaic, const cv::Vec3f& gains_bgr = cv::Vec3f(1, 1, 1));

// The same for the pixels `rect` of the half-size image only, as
// ShrinkByBlocks does (`*bgr` already (width / 2) x (height / 2), CV_8UC3).
void HalveRggb(const cv::Mat& mosaic, const cv::Rect& rect, cv::Mat* bgr,
               int row_step = 1, const cv::Vec3f& gains_bgr = cv::Vec3f(1, 1, 1));

}  // namespace studio4d::core
