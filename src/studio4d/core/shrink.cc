// Block-mean shrinking (see shrink.h).
#include "studio4d/core/shrink.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/prefetch.h"
#include "studio4d/core/vector_clones.h"

namespace studio4d::core {
namespace {

// Below this many rows a grey or 4-channel part is halved here rather than
// by OpenCV.
constexpr int kRowsForOpenCv = 8;

// One output row of `width` pixels of CN channels, factor 2 (the live path's
// half-size images): the few rows of a threshold sample.
template <int CN>
void HalveRow(const uint8_t* __restrict r0, const uint8_t* __restrict r1,
              uint8_t* __restrict out, int width) {
  for (int x = 0; x < width; ++x) {
    for (int c = 0; c < CN; ++c) {
      const int i = 2 * CN * x + c;
      out[CN * x + c] =
          static_cast<uint8_t>((r0[i] + r0[i + CN] + r1[i] + r1[i + CN] + 2) >> 2);
    }
  }
}

// The same for colour rows in two passes that GCC vectorises (the one above,
// with its stride of two pixels, runs at about 3 ns a pixel): every input
// byte's rounded block mean with its right neighbour pixel's, then every
// other pixel kept. The means are made from the inputs directly: made from
// a stored row of pair sums, the loads at an offset of three bytes straddle
// stores still in flight, which cannot be forwarded.
// Not inlined: the loops vectorise only with their own restrict pointers.
[[gnu::noinline]] S4D_VECTOR_CLONES void HalveRowBgr(const uint8_t* __restrict r0,
                                                     const uint8_t* __restrict r1,
                                                     uint8_t* __restrict out, int width,
                                                     uint8_t* __restrict b) {
  // b needs bytes 6x .. 6x+2 of every pixel x, up to 6 * width - 4: the
  // last pixel's right neighbour is its own second half.
  const int n = 6 * width - 3;
  for (int i = 0; i < n; ++i)
    b[i] = static_cast<uint8_t>((r0[i] + r1[i] + r0[i + 3] + r1[i + 3] + 2) >> 2);
  // Pixel x is bytes 6x .. 6x+2 of b; copied 4 at a time, the 4th byte is
  // overwritten by the next pixel (the last pixel is copied alone).
  for (int x = 0; x + 1 < width; ++x) std::memcpy(out + 3 * x, b + 6 * x, 4);
  if (width > 0) std::memcpy(out + 3 * (width - 1), b + 6 * (width - 1), 3);
}

// One half-size row of an RGGB mosaic's quads: r0 the quads' R G row, r1
// their G B row. Not inlined, for the restrict pointers (see above).
[[gnu::noinline]] S4D_VECTOR_CLONES void HalveRowRggb(const uint8_t* __restrict r0,
                                                      const uint8_t* __restrict r1,
                                                      uint8_t* __restrict out,
                                                      int width) {
  for (int x = 0; x < width; ++x) {
    out[3 * x] = r1[2 * x + 1];
    out[3 * x + 1] = static_cast<uint8_t>((r0[2 * x + 1] + r1[2 * x] + 1) >> 1);
    out[3 * x + 2] = r0[2 * x];
  }
}

// The same with white-balance gains in 8.8 fixed point, the products
// rounded to nearest and saturated: integer steps the loop vectorises.
[[gnu::noinline]] S4D_VECTOR_CLONES void HalveRowRggbGains(
    const uint8_t* __restrict r0, const uint8_t* __restrict r1, uint8_t* __restrict out,
    int width, uint32_t gain_b, uint32_t gain_g, uint32_t gain_r) {
  const auto scale = [](uint32_t v, uint32_t gain) {
    return static_cast<uint8_t>(std::min<uint32_t>((v * gain + 128) >> 8, 255));
  };
  for (int x = 0; x < width; ++x) {
    out[3 * x] = scale(r1[2 * x + 1], gain_b);
    out[3 * x + 1] = scale((r0[2 * x + 1] + r1[2 * x] + 1) >> 1, gain_g);
    out[3 * x + 2] = scale(r0[2 * x], gain_r);
  }
}

// Prefetches the two input rows of output row y + kPrefetchRowsAhead *
// row_step (when still inside `rect`) of a factor-2 shrink, `bytes_per_pixel`
// input bytes a pixel. A tracked region's rows are short: read cold without
// the prefetch, they took twice as long.
void PrefetchRowPairAhead(const cv::Mat& image, int y, const cv::Rect& rect, int row_step,
                          int bytes_per_pixel) {
  if (y + kPrefetchRowsAhead * row_step >= rect.br().y) return;
  const int ahead = 2 * (y + kPrefetchRowsAhead * row_step);
  const int offset = 2 * bytes_per_pixel * rect.x,
            bytes = 2 * bytes_per_pixel * rect.width;
  PrefetchRange(image.ptr<uint8_t>(ahead) + offset, bytes);
  PrefetchRange(image.ptr<uint8_t>(ahead + 1) + offset, bytes);
}

}  // namespace

bool ShrinksByBlocks(const cv::Size& size, int factor) {
  return factor >= 1 && size.width % factor == 0 && size.height % factor == 0;
}

void ShrinkByBlocks(const cv::Mat& image, int factor, const cv::Rect& rect,
                    cv::Mat* shrunk, int row_step) {
  S4D_CHECK(image.depth() == CV_8U && image.channels() <= 4,
            "ShrinkByBlocks: 8-bit images of 1 to 4 channels, got type {}", image.type());
  S4D_CHECK(ShrinksByBlocks(image.size(), factor),
            "ShrinkByBlocks: {}x{} is not a whole number of {}-pixel blocks", image.cols,
            image.rows, factor);
  const cv::Size size(image.cols / factor, image.rows / factor);
  S4D_CHECK(shrunk->size() == size && shrunk->type() == image.type(),
            "ShrinkByBlocks: the output must be {}x{} of the image's type", size.width,
            size.height);
  S4D_CHECK((rect & cv::Rect(cv::Point(), size)) == rect,
            "ShrinkByBlocks: the rectangle is outside the shrunk image");
  S4D_CHECK(row_step >= 1, "ShrinkByBlocks: row_step must be >= 1, got {}", row_step);
  const int cn = image.channels();
  if (factor == 2 && cn == 3) {
    // HalveRowBgr's scratch: the means, a row's.
    std::vector<uint8_t> means(6 * rect.width + 1);
    for (int y = rect.y; y < rect.br().y; y += row_step) {
      PrefetchRowPairAhead(image, y, rect, row_step, 3);
      HalveRowBgr(image.ptr<uint8_t>(2 * y) + 6 * rect.x,
                  image.ptr<uint8_t>(2 * y + 1) + 6 * rect.x,
                  shrunk->ptr<uint8_t>(y) + 3 * rect.x, rect.width, means.data());
    }
    return;
  }
  if (factor == 2 && row_step == 1 && rect.height >= kRowsForOpenCv) {
    // OpenCV's area resize halves with the same rounding (shrink_test holds
    // it to every pixel) and with vector code for every machine; a call
    // costs a table over the width, which a few rows do not repay.
    cv::Mat part = (*shrunk)(rect);
    cv::resize(image(cv::Rect(2 * rect.x, 2 * rect.y, 2 * rect.width, 2 * rect.height)),
               part, rect.size(), 0, 0, cv::INTER_AREA);
    S4D_CHECK(part.data == shrunk->ptr(rect.y, rect.x), "ShrinkByBlocks: resize moved");
    return;
  }
  if (factor == 2) {
    for (int y = rect.y; y < rect.br().y; y += row_step) {
      const uint8_t* r0 = image.ptr<uint8_t>(2 * y) + 2 * cn * rect.x;
      const uint8_t* r1 = image.ptr<uint8_t>(2 * y + 1) + 2 * cn * rect.x;
      uint8_t* out = shrunk->ptr<uint8_t>(y) + cn * rect.x;
      switch (cn) {
        case 1:
          HalveRow<1>(r0, r1, out, rect.width);
          break;
        case 2:
          HalveRow<2>(r0, r1, out, rect.width);
          break;
        default:
          HalveRow<4>(r0, r1, out, rect.width);
          break;
      }
    }
    return;
  }
  const int area = factor * factor;
  for (int y = rect.y; y < rect.br().y; y += row_step) {
    uint8_t* out = shrunk->ptr<uint8_t>(y);
    for (int x = rect.x; x < rect.br().x; ++x) {
      for (int c = 0; c < cn; ++c) {
        int sum = 0;
        for (int dy = 0; dy < factor; ++dy) {
          const uint8_t* row = image.ptr<uint8_t>(factor * y + dy) + factor * cn * x + c;
          for (int dx = 0; dx < factor; ++dx) sum += row[cn * dx];
        }
        out[cn * x + c] = static_cast<uint8_t>((sum + area / 2) / area);
      }
    }
  }
}

cv::Mat ShrinkByBlocks(const cv::Mat& image, int factor) {
  if (factor == 1) return image;
  cv::Mat shrunk(image.rows / factor, image.cols / factor, image.type());
  ShrinkByBlocks(image, factor, cv::Rect(0, 0, shrunk.cols, shrunk.rows), &shrunk);
  return shrunk;
}

void HalveRggb(const cv::Mat& mosaic, const cv::Rect& rect, cv::Mat* bgr, int row_step,
               const cv::Vec3f& gains_bgr) {
  S4D_CHECK(mosaic.type() == CV_8UC1,
            "HalveRggb: an 8-bit one-channel mosaic, got type {}", mosaic.type());
  S4D_CHECK(ShrinksByBlocks(mosaic.size(), 2),
            "HalveRggb: {}x{} is not a whole number of quads", mosaic.cols, mosaic.rows);
  const cv::Size size(mosaic.cols / 2, mosaic.rows / 2);
  S4D_CHECK(bgr->size() == size && bgr->type() == CV_8UC3,
            "HalveRggb: the output must be {}x{} BGR", size.width, size.height);
  S4D_CHECK((rect & cv::Rect(cv::Point(), size)) == rect,
            "HalveRggb: the rectangle is outside the half-size image");
  S4D_CHECK(row_step >= 1, "HalveRggb: row_step must be >= 1, got {}", row_step);
  for (int c = 0; c < 3; ++c) {
    S4D_CHECK(gains_bgr[c] > 0 && gains_bgr[c] < 16, "HalveRggb: gain {} of {}",
              gains_bgr[c], c);
  }
  const bool plain = gains_bgr == cv::Vec3f(1, 1, 1);
  uint32_t fixed[3];
  for (int c = 0; c < 3; ++c)
    fixed[c] = static_cast<uint32_t>(std::lround(256 * gains_bgr[c]));
  for (int y = rect.y; y < rect.br().y; y += row_step) {
    PrefetchRowPairAhead(mosaic, y, rect, row_step, 1);
    const uint8_t* r0 = mosaic.ptr<uint8_t>(2 * y) + 2 * rect.x;
    const uint8_t* r1 = mosaic.ptr<uint8_t>(2 * y + 1) + 2 * rect.x;
    uint8_t* out = bgr->ptr<uint8_t>(y) + 3 * rect.x;
    if (plain) {
      HalveRowRggb(r0, r1, out, rect.width);
    } else {
      HalveRowRggbGains(r0, r1, out, rect.width, fixed[0], fixed[1], fixed[2]);
    }
  }
}

cv::Mat HalveRggb(const cv::Mat& mosaic, const cv::Vec3f& gains_bgr) {
  cv::Mat bgr(mosaic.rows / 2, mosaic.cols / 2, CV_8UC3);
  HalveRggb(mosaic, cv::Rect(0, 0, bgr.cols, bgr.rows), &bgr, 1, gains_bgr);
  return bgr;
}

}  // namespace studio4d::core
