// Whole-capture segmentation, frame by frame (see segment_capture.h).
#include "studio4d/segment/segment_capture.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>
#include <opencv2/core.hpp>

#include "studio4d/capture/frame_source.h"
#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/segment/frame_segmenter.h"
#include "studio4d/segment/mask_metrics.h"

namespace fs = std::filesystem;

namespace studio4d::segment {

void SegmentCaptureOptions::Check() const { segment.Check(); }

fs::path MaskPath(const fs::path& out_dir, const std::string& camera, int index) {
  return out_dir / "masks" / camera / fmt::format("{:06d}.png", index);
}

SegmentCaptureReport SegmentCapture(const capture::CaptureInfo& capture,
                                    const SegmentCaptureOptions& options,
                                    const fs::path& out_dir,
                                    const SegmentProgress& progress) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  if (capture.num_cameras() == 0)
    ThrowInputError("{}: capture has no cameras", capture.root.string());
  const bool needs_background = MethodNeedsBackground(options.segment.method);
  if (needs_background && capture.background_indices.empty()) {
    ThrowInputError(
        "{}: no background frames; method {} needs images of the empty studio in "
        "background/<camera>/NNNNNN.png (without them use --method chroma for a "
        "green/blue screen or dark for a black background)",
        capture.root.string(), MethodName(options.segment.method));
  }
  const std::vector<int> frames =
      capture::SelectFrames(capture.frame_indices, options.frames);
  if (frames.empty()) {
    ThrowInputError("{}: no frames selected (range '{}', {} frames in the capture)",
                    capture.root.string(), options.frames, capture.frame_indices.size());
  }
  const bool score = options.score_truth && capture.has_truth;
  const int num_cameras = capture.num_cameras();
  const int num_frames = static_cast<int>(frames.size());
  const FrameSegmenter segmenter(capture.cameras,
                                 needs_background
                                     ? ReadBackgrounds(capture)
                                     : std::vector<std::vector<cv::Mat>>(num_cameras),
                                 options.segment);
  const std::unique_ptr<capture::FrameSource> source =
      capture::OpenFrameSource(capture, capture::FrameKind::kTake);
  // [camera][frame in `frames`]
  std::vector<std::vector<double>> f1(num_cameras, std::vector<double>(num_frames)),
      iou(num_cameras, std::vector<double>(num_frames));
  std::atomic<int> warnings{0};
  std::mutex progress_mutex;
  int done = 0;

  auto run_frame = [&](int f) {
    const int index = frames[f];
    const capture::FrameSet set = source->Read(index);
    if (set.num_missing() > 0)
      ThrowInputError("frame {}: {}", index, set.MissingSummary(capture.cameras));
    FrameMasks masks;
    try {
      masks = segmenter.Segment(set.images);
    } catch (const InputError& e) {
      ThrowInputError("frame {}: {}", index, e.what());
    }
    for (int cam = 0; cam < num_cameras; ++cam) {
      const std::string& name = capture.cameras[cam];
      const SegmentInfo& info = masks.infos[cam];
      spdlog::debug("segment: camera {} frame {}: threshold {:.4g}, {:.2f}% foreground",
                    name, index, info.threshold, 100 * info.foreground_fraction);
      if (!info.warning.empty()) {
        ++warnings;
        spdlog::warn("segment: camera {} frame {}: {}", name, index, info.warning);
      }
      if (options.write_masks)
        core::WriteImage(MaskPath(out_dir, name, index), masks.masks[cam]);
      if (score) {
        const MaskScore s = CompareMasks(
            masks.masks[cam], core::ReadGrayImage(capture.TruthMaskPath(cam, index)));
        f1[cam][f] = s.f1;
        iou[cam][f] = s.iou;
      }
    }
    if (progress) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      progress(++done, num_frames);
    }
  };
  if (options.parallel && !source->sequential()) {
    // Frames in flight stay few: each one's cameras already fill the cores.
    tbb::parallel_for(0, num_frames, run_frame);
  } else {
    for (int f = 0; f < num_frames; ++f) run_frame(f);
  }

  SegmentCaptureReport report;
  report.num_cameras = num_cameras;
  report.num_frames = num_frames;
  report.num_warnings = warnings.load();
  if (score) {
    report.scored = true;
    double sum_f1 = 0, sum_iou = 0;
    int count = 0;
    report.min_f1 = 1;
    for (int cam = 0; cam < num_cameras; ++cam) {
      double cam_sum = 0;
      for (size_t i = 0; i < f1[cam].size(); ++i) {
        cam_sum += f1[cam][i];
        sum_iou += iou[cam][i];
        report.min_f1 = std::min(report.min_f1, f1[cam][i]);
        ++count;
      }
      sum_f1 += cam_sum;
      report.camera_mean_f1.push_back(f1[cam].empty() ? 0 : cam_sum / f1[cam].size());
    }
    report.mean_f1 = sum_f1 / count;
    report.mean_iou = sum_iou / count;
  }
  report.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace studio4d::segment
