// Whole-capture segmentation, parallel over cameras (see segment_capture.h).
#include "studio4d/segment/segment_capture.h"

#include <algorithm>
#include <chrono>
#include <exception>
#include <mutex>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>
#include <opencv2/core.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/logging.h"
#include "studio4d/segment/mask_metrics.h"

namespace fs = std::filesystem;

namespace studio4d::segment {

void SegmentCaptureOptions::Check() const { segment.Check(); }

fs::path MaskPath(const fs::path& out_dir, const std::string& camera, int index) {
  return out_dir / "masks" / camera / fmt::format("{:06d}.png", index);
}

SegmentCaptureReport SegmentCapture(const capture::CaptureInfo& capture,
                                    const SegmentCaptureOptions& options,
                                    const fs::path& out_dir) {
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
  std::vector<std::vector<double>> f1(num_cameras), iou(num_cameras);
  std::vector<int> warnings(num_cameras, 0);
  core::Progress progress("segment", num_cameras * static_cast<int>(frames.size()),
                          "masks");
  std::mutex error_mutex;
  std::exception_ptr error;

  auto run_camera = [&](int cam) {
    try {
      const std::string& name = capture.cameras[cam];
      std::vector<cv::Mat> background;
      for (int index :
           needs_background ? capture.background_indices : std::vector<int>{}) {
        background.push_back(capture::ReadBackground(capture, cam, index));
      }
      std::unique_ptr<Segmenter> segmenter;
      try {
        segmenter = MakeSegmenter(background, options.segment);
      } catch (const InputError& e) {
        ThrowInputError("camera {}: {}", name, e.what());
      }
      for (int index : frames) {
        const cv::Mat frame = capture::ReadFrame(capture, cam, index);
        SegmentInfo info;
        cv::Mat mask;
        try {
          mask = segmenter->Segment(frame, &info);
        } catch (const InputError& e) {
          ThrowInputError("{} (frame {} of camera {})", e.what(), index, name);
        }
        spdlog::debug("segment: camera {} frame {}: threshold {:.4g}, {:.2f}% foreground",
                      name, index, info.threshold, 100 * info.foreground_fraction);
        if (!info.warning.empty()) {
          ++warnings[cam];
          spdlog::warn("segment: camera {} frame {}: {}", name, index, info.warning);
        }
        if (options.write_masks) core::WriteImage(MaskPath(out_dir, name, index), mask);
        if (score) {
          const MaskScore s =
              CompareMasks(mask, core::ReadGrayImage(capture.TruthMaskPath(cam, index)));
          f1[cam].push_back(s.f1);
          iou[cam].push_back(s.iou);
        }
        progress.Tick();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
    }
  };
  if (options.parallel) {
    tbb::parallel_for(0, num_cameras, run_camera);
  } else {
    for (int cam = 0; cam < num_cameras; ++cam) run_camera(cam);
  }
  if (error) std::rethrow_exception(error);
  progress.Finish();

  SegmentCaptureReport report;
  report.num_cameras = num_cameras;
  report.num_frames = static_cast<int>(frames.size());
  for (int w : warnings) report.num_warnings += w;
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
