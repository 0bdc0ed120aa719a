// Image-folder and video-file frame sources (see frame_source.h).
#include "studio4d/capture/frame_source.h"

#include <mutex>

#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include "studio4d/capture/videoio.h"

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/fingerprint.h"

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

ImageFolderSource::ImageFolderSource(CaptureInfo capture, FrameKind kind, bool raw)
    : capture_(std::move(capture)),
      kind_(kind),
      raw_(raw && capture_.bayer != Bayer::kNone) {}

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

std::filesystem::path ImageFolderSource::Path(int camera, int index) const {
  switch (kind_) {
    case FrameKind::kTake:
      return capture_.FramePath(camera, index);
    case FrameKind::kBackground:
      return capture_.BackgroundPath(camera, index);
    case FrameKind::kCalibration:
      break;
  }
  return capture_.CalibrationPath(camera, index);
}

FrameSet ImageFolderSource::Read(int index) const {
  FrameSet set;
  set.index = index;
  set.time_s = index / capture_.fps;
  const int n = capture_.num_cameras();
  set.images.resize(n);
  set.errors.resize(n);
  if (raw_) set.bayer = capture_.bayer;
  for (int c = 0; c < n; ++c) {
    try {
      if (raw_) {
        set.images[c] = core::ReadGrayImage(Path(c, index));
        continue;
      }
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

std::string ImageFolderSource::Fingerprint(int index) const {
  core::Fingerprint f;
  f.Add("images")
      .Add(static_cast<int64_t>(kind_))
      .Add(static_cast<int64_t>(capture_.bayer));
  f.Add(index);
  for (int c = 0; c < capture_.num_cameras(); ++c) {
    const std::filesystem::path path = Path(c, index);
    // The extension picks the decoder; a missing file is a state of its own.
    f.Add(path.filename().string());
    std::error_code ec;
    if (std::filesystem::is_regular_file(path, ec)) {
      f.AddFile(path);
    } else {
      f.Add("missing");
    }
  }
  return f.Hex();
}

// One open video per camera and where its decoder stands.
struct VideoFileSource::Impl {
  struct Reader {
    std::mutex mutex;
    cv::VideoCapture video;
    int next = -1;  // index of the frame the next read() returns; -1: closed
  };
  std::vector<std::unique_ptr<Reader>> readers;
  std::once_flag digests_once;
  std::vector<std::string> digests;  // of each camera's video file
};

VideoFileSource::VideoFileSource(CaptureInfo capture)
    : capture_(std::move(capture)), impl_(std::make_unique<Impl>()) {
  S4D_CHECK(static_cast<int>(capture_.frame_videos.size()) == capture_.num_cameras(),
            "VideoFileSource needs a capture whose frames are videos");
  for (int c = 0; c < capture_.num_cameras(); ++c) {
    impl_->readers.push_back(std::make_unique<Impl::Reader>());
  }
}

VideoFileSource::~VideoFileSource() = default;

FrameSet VideoFileSource::Read(int index) const {
  FrameSet set;
  set.index = index;
  set.time_s = index / capture_.fps;
  const int n = capture_.num_cameras();
  set.images.resize(n);
  set.errors.resize(n);
  // The cameras' videos decode side by side; each one forward only.
  tbb::parallel_for(0, n, [&](int c) {
    Impl::Reader& r = *impl_->readers[c];
    const std::string path = capture_.frame_videos[c].string();
    std::lock_guard<std::mutex> lock(r.mutex);
    if (r.next < 0 || index < r.next) {
      r.video.release();
      if (!r.video.open(path, cv::CAP_FFMPEG)) {
        set.errors[c] = fmt::format("{}: cannot open the video", path);
        r.next = -1;
        return;
      }
      r.next = 0;
    }
    while (r.next < index) {
      if (!r.video.grab()) {
        set.errors[c] = fmt::format("{}: the video ends at frame {}", path, r.next);
        r.next = -1;
        return;
      }
      ++r.next;
    }
    cv::Mat image;
    if (!r.video.read(image) || image.empty()) {
      set.errors[c] = fmt::format(
          "{}: cannot decode frame {} (the video ends or is damaged)", path, index);
      r.next = -1;
      return;
    }
    ++r.next;
    if (image.type() != CV_8UC3) {
      set.errors[c] = fmt::format("{}: frame {} is not 8-bit colour", path, index);
      return;
    }
    set.images[c] = std::move(image);
  });
  return set;
}

std::string VideoFileSource::Fingerprint(int index) const {
  std::call_once(impl_->digests_once, [&] {
    impl_->digests.resize(capture_.num_cameras());
    tbb::parallel_for(0, capture_.num_cameras(), [&](int c) {
      core::Fingerprint f;
      std::error_code ec;
      if (std::filesystem::is_regular_file(capture_.frame_videos[c], ec)) {
        f.AddFile(capture_.frame_videos[c]);
      } else {
        f.Add("missing");
      }
      impl_->digests[c] = f.Hex();
    });
  });
  core::Fingerprint f;
  f.Add("video").Add(index);
  for (int c = 0; c < capture_.num_cameras(); ++c) {
    f.Add(capture_.frame_videos[c].filename().string()).Add(impl_->digests[c]);
  }
  return f.Hex();
}

std::unique_ptr<FrameSource> OpenFrameSource(const CaptureInfo& capture, FrameKind kind) {
  if (kind == FrameKind::kTake && !capture.frame_videos.empty()) {
    return std::make_unique<VideoFileSource>(capture);
  }
  return std::make_unique<ImageFolderSource>(capture, kind);
}

std::vector<std::vector<cv::Mat>> ReadBackgrounds(const CaptureInfo& capture,
                                                  std::vector<std::string>* digests,
                                                  bool raw) {
  const ImageFolderSource source(capture, FrameKind::kBackground, raw);
  std::vector<std::vector<cv::Mat>> backgrounds(capture.num_cameras());
  for (int index : capture.background_indices) {
    FrameSet set = source.Read(index);
    if (set.num_missing() > 0) {
      ThrowInputError("{}: background frame {}: {}", capture.root.string(), index,
                      set.MissingSummary(capture.cameras));
    }
    if (digests) digests->push_back(source.Fingerprint(index));
    for (int c = 0; c < capture.num_cameras(); ++c)
      backgrounds[c].push_back(std::move(set.images[c]));
  }
  return backgrounds;
}

}  // namespace studio4d::capture
