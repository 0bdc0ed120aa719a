// Image-folder frame source (see frame_source.h).
#include "studio4d/capture/frame_source.h"

#include <fmt/format.h>

#include "studio4d/core/error.h"

namespace studio4d::capture {

int FrameSet::num_missing() const {
  int missing = 0;
  for (const cv::Mat& image : images) missing += image.empty();
  return missing;
}

std::string FrameSet::MissingSummary(const std::vector<std::string>& cameras) const {
  std::string s;
  for (size_t c = 0; c < images.size(); ++c) {
    if (!images[c].empty()) continue;
    if (!s.empty()) s += "; ";
    s += fmt::format("{}: {}", c < cameras.size() ? cameras[c] : std::to_string(c),
                     c < errors.size() ? errors[c] : "missing");
  }
  return s;
}

ImageFolderSource::ImageFolderSource(CaptureInfo capture, FrameKind kind)
    : capture_(std::move(capture)), kind_(kind) {}

const std::vector<int>& ImageFolderSource::indices() const {
  switch (kind_) {
    case FrameKind::kTake:
      return capture_.frame_indices;
    case FrameKind::kBackground:
      return capture_.background_indices;
    case FrameKind::kCalibration:
      break;
  }
  return capture_.calibration_indices;
}

FrameSet ImageFolderSource::Read(int index) const {
  FrameSet set;
  set.index = index;
  set.time_s = index / capture_.fps;
  const int n = capture_.num_cameras();
  set.images.resize(n);
  set.errors.resize(n);
  for (int c = 0; c < n; ++c) {
    try {
      switch (kind_) {
        case FrameKind::kTake:
          set.images[c] = ReadFrame(capture_, c, index);
          break;
        case FrameKind::kBackground:
          set.images[c] = ReadBackground(capture_, c, index);
          break;
        case FrameKind::kCalibration:
          set.images[c] = ReadCalibrationImage(capture_, c, index);
          break;
      }
    } catch (const InputError& e) {
      set.images[c].release();
      set.errors[c] = e.what();
    }
  }
  return set;
}

}  // namespace studio4d::capture
