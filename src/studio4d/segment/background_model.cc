// Background model: per-pixel median of the background frames and a robust
// per-pixel noise scale (see background_model.h).
#include "studio4d/segment/background_model.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>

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

// Median of v[0..n) (destroys the order); for even n the two middle values
// averaged, rounded up.
int MedianOf(uint8_t* v, int n) {
  std::sort(v, v + n);  // n is small (a few to a few dozen frames)
  if (n % 2 == 1) return v[n / 2];
  return (v[n / 2 - 1] + v[n / 2] + 1) / 2;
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
  tbb::parallel_for(
      tbb::blocked_range<int>(0, rows), [&](const tbb::blocked_range<int>& r) {
        std::vector<uint8_t> values(n);
        std::vector<const uint8_t*> in(n);
        for (int y = r.begin(); y < r.end(); ++y) {
          for (int i = 0; i < n; ++i) in[i] = frames[i].ptr<uint8_t>(y);
          uint8_t* med = model.median_.ptr<uint8_t>(y);
          float* noise = model.noise_.ptr<float>(y);
          for (int x = 0; x < cols; ++x) {
            for (int c = 0; c < 3; ++c) {
              for (int i = 0; i < n; ++i) values[i] = in[i][3 * x + c];
              med[3 * x + c] = static_cast<uint8_t>(MedianOf(values.data(), n));
            }
            if (n < 3) continue;
            for (int i = 0; i < n; ++i) {
              int dev = 0;
              for (int c = 0; c < 3; ++c) {
                dev = std::max(dev, std::abs(in[i][3 * x + c] - med[3 * x + c]));
              }
              values[i] = static_cast<uint8_t>(dev);
            }
            noise[x] = 1.4826f * static_cast<float>(MedianOf(values.data(), n));
          }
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
