// Background model: per-pixel median of the background frames and a robust
// per-pixel noise scale (see background_model.h).
#include "studio4d/segment/background_model.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <opencv2/core.hpp>

#include "studio4d/core/error.h"

namespace studio4d::segment {

namespace {

void CheckColorImage(const cv::Mat& image, const char* what, int index) {
  if (image.empty()) ThrowInputError("{} {} is empty", what, index);
  if (image.type() != CV_8UC3) {
    ThrowInputError(
        "{} {} is not an 8-bit BGR image (type {}); read it with ReadColorImage", what,
        index, image.type());
  }
}

// Sorts n rows of `length` bytes element by element (after it, rows[i][k]
// is the i-th smallest of the n values at k): odd-even transposition, n
// rounds of compare-exchange between neighbouring rows. Each exchange is a
// loop of min and max that the compiler vectorises, 32 pixels' channels an
// instruction; per pixel and channel, sorting five values took 10x longer.
void SortColumns(std::vector<uint8_t*>& rows, int length) {
  const int n = static_cast<int>(rows.size());
  for (int round = 0; round < n; ++round) {
    for (int i = round % 2; i + 1 < n; i += 2) {
      uint8_t* __restrict a = rows[i];
      uint8_t* __restrict b = rows[i + 1];
      for (int k = 0; k < length; ++k) {
        const uint8_t lo = std::min(a[k], b[k]);
        const uint8_t hi = std::max(a[k], b[k]);
        a[k] = lo;
        b[k] = hi;
      }
    }
  }
}

// The median row of sorted columns; for even n the two middle values
// averaged, rounded up.
void MedianRow(const std::vector<uint8_t*>& sorted, int length, uint8_t* out) {
  const int n = static_cast<int>(sorted.size());
  if (n % 2 == 1) {
    std::copy(sorted[n / 2], sorted[n / 2] + length, out);
    return;
  }
  const uint8_t* a = sorted[n / 2 - 1];
  const uint8_t* b = sorted[n / 2];
  for (int k = 0; k < length; ++k) out[k] = static_cast<uint8_t>((a[k] + b[k] + 1) / 2);
}

}  // namespace

BackgroundModel BackgroundModel::FromFrames(const std::vector<cv::Mat>& frames) {
  if (frames.empty()) {
    ThrowInputError(
        "no background frames: segmentation needs images of the empty studio "
        "(background/<camera>/NNNNNN.png in the capture folder)");
  }
  for (size_t i = 0; i < frames.size(); ++i) {
    CheckColorImage(frames[i], "background frame", static_cast<int>(i));
    if (frames[i].size() != frames[0].size()) {
      ThrowInputError(
          "background frame {} is {}x{} but frame 0 is {}x{}; one camera, one size", i,
          frames[i].cols, frames[i].rows, frames[0].cols, frames[0].rows);
    }
  }
  const int n = static_cast<int>(frames.size());
  const int rows = frames[0].rows;
  const int cols = frames[0].cols;
  BackgroundModel model;
  model.num_frames_ = n;
  model.median_.create(rows, cols, CV_8UC3);
  model.noise_ = cv::Mat::zeros(rows, cols, CV_32F);
  if (n == 1) {
    frames[0].copyTo(model.median_);
    return model;
  }
  tbb::parallel_for(tbb::blocked_range<int>(0, rows),
                    [&](const tbb::blocked_range<int>& r) {
                      // One row of every frame, sorted across the frames: the median row
                      // is then the middle one.
                      const int length = 3 * cols;
                      std::vector<uint8_t> buffer(static_cast<size_t>(n) * length);
                      std::vector<uint8_t> dev_buffer(static_cast<size_t>(n) * cols);
                      std::vector<uint8_t*> values(n), devs(n);
                      std::vector<uint8_t> dev_median(cols);
                      for (int i = 0; i < n; ++i) {
                        values[i] = buffer.data() + static_cast<size_t>(i) * length;
                        devs[i] = dev_buffer.data() + static_cast<size_t>(i) * cols;
                      }
                      for (int y = r.begin(); y < r.end(); ++y) {
                        for (int i = 0; i < n; ++i) {
                          const uint8_t* in = frames[i].ptr<uint8_t>(y);
                          std::copy(in, in + length, values[i]);
                        }
                        std::vector<uint8_t*> sorted = values;
                        SortColumns(sorted, length);
                        uint8_t* med = model.median_.ptr<uint8_t>(y);
                        MedianRow(sorted, length, med);
                        if (n < 3) continue;
                        // Noise: the median over frames of each pixel's largest channel
                        // deviation from the median.
                        for (int i = 0; i < n; ++i) {
                          const uint8_t* in = frames[i].ptr<uint8_t>(y);
                          uint8_t* dev = devs[i];
                          for (int x = 0; x < cols; ++x) {
                            int d = 0;
                            for (int c = 0; c < 3; ++c)
                              d = std::max(d, std::abs(in[3 * x + c] - med[3 * x + c]));
                            dev[x] = static_cast<uint8_t>(d);
                          }
                        }
                        std::vector<uint8_t*> sorted_devs = devs;
                        SortColumns(sorted_devs, cols);
                        MedianRow(sorted_devs, cols, dev_median.data());
                        float* noise = model.noise_.ptr<float>(y);
                        for (int x = 0; x < cols; ++x) noise[x] = 1.4826f * dev_median[x];
                      }
                    });
  return model;
}

void CheckFrameMatchesBackground(const cv::Mat& frame, const BackgroundModel& background,
                                 const char* what) {
  S4D_CHECK(!background.empty(), "background model not built");
  if (frame.empty()) ThrowInputError("{} is empty", what);
  if (frame.type() != CV_8UC3) {
    ThrowInputError("{} is not an 8-bit BGR image (type {})", what, frame.type());
  }
  if (frame.size() != background.size()) {
    ThrowInputError(
        "{} is {}x{} but the background of its camera is {}x{}; frames and background "
        "must come from the same camera at the same resolution",
        what, frame.cols, frame.rows, background.size().width, background.size().height);
  }
}

}  // namespace studio4d::segment
