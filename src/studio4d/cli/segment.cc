// `studio4d segment`: foreground masks of a capture folder, by the paper's
// spherical-colour method (PAPER.md 3.2), a baseline or a key colour; a thin
// wrapper over segment::SegmentCapture, whose masks come from the frame
// path's segment::FrameSegmenter.
#include <optional>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/cli/commands.h"
#include "studio4d/cli/stage_flags.h"
#include "studio4d/core/error.h"
#include "studio4d/core/logging.h"
#include "studio4d/segment/segment_capture.h"

namespace studio4d::cli {

int RunSegment(int argc, char** argv) {
  CLI::App app(
      "Segment every frame of a capture into foreground and background: writes "
      "OUT/masks/<camera>/NNNNNN.png (0/255). On synthetic captures, reports mask F1 "
      "against truth/masks.",
      "segment");
  std::string capture_dir, out, frames;
  bool no_truth = false;
  segment::SegmentCaptureOptions options;
  SegmentFlagText segment_text;
  app.add_option("--capture", capture_dir,
                 "capture folder (capture.json, frames/ as images or videos, and "
                 "background/ for the methods that need it)")
      ->required();
  app.add_option("--out", out, "result folder; masks go to OUT/masks/")->required();
  app.add_option("--frames", frames, "frame range A:B (B exclusive), A: or all");
  app.add_flag("--no-truth", no_truth, "do not score against truth/masks");
  AddSegmentFlags(app, &options.segment, &segment_text);
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  ApplySegmentFlags(segment_text, &options.segment);
  options.frames = frames;
  options.score_truth = !no_truth;
  CheckUserOptions(options);
  const capture::CaptureInfo capture = capture::OpenCapture(capture_dir);
  std::optional<core::Progress> progress;  // made when the frame count is known
  const segment::SegmentCaptureReport report =
      segment::SegmentCapture(capture, options, out, [&](int, int total) {
        if (!progress) progress.emplace("segment", total);
        progress->Tick();
      });
  if (progress) progress->Finish();
  spdlog::info("segment ({}): {} cameras x {} frames in {:.1f} s -> {}/masks",
               segment::MethodName(options.segment.method), report.num_cameras,
               report.num_frames, report.seconds, out);
  if (report.num_warnings > 0) {
    spdlog::warn("segment: {} masks came with warnings (see above)", report.num_warnings);
  }
  if (report.scored) {
    spdlog::info(
        "segment: mask F1 against truth: mean {:.4f}, worst {:.4f}, mean IoU {:.4f}",
        report.mean_f1, report.min_f1, report.mean_iou);
  }
  return 0;
}

}  // namespace studio4d::cli
