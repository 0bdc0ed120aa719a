// `studio4d run`: capture folder -> calibration, masks, meshes, textures and
// reports in one command; a thin wrapper over pipeline::RunPipeline.
#include <unistd.h>

#include <chrono>
#include <cstdio>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/cli/commands.h"
#include "studio4d/cli/stage_flags.h"
#include "studio4d/core/error.h"
#include "studio4d/core/logging.h"
#include "studio4d/pipeline/run.h"
#include "studio4d/segment/segmenter.h"

namespace studio4d::cli {

int RunRun(int argc, char** argv) {
  CLI::App app(
      "Turn a capture into a textured 4D sequence: calibrate (unless --calib), then per "
      "frame, in memory, segment -> visual hull -> cleanup -> texture -> "
      "OUT/meshes/NNNNNN.glb; writes OUT/sequence.json, report.json and report.html.",
      "run");
  pipeline::RunOptions options;
  std::string capture, out, calib, bbox, texture = "atlas";
  SegmentFlagText segment_text;
  app.add_option("--capture", capture,
                 "capture folder (capture.json, background/, frames/)")
      ->required();
  app.add_option("--out", out, "result folder")->required();
  app.add_option("--calib", calib,
                 "calib.json of the rig (default: calibrate from the capture's "
                 "calibration/ images)");
  app.add_option("--frames", options.frames, "frame range A:B (B exclusive), A: or all");
  app.add_option("--texture", texture, "atlas (graph-cut view selection), vertex or off")
      ->capture_default_str();
  app.add_flag("--save-masks", options.save_masks,
               "also write OUT/masks/<camera>/NNNNNN.png");
  app.add_option("--threads", options.threads, "worker threads (0: all cores)")
      ->capture_default_str();
  app.add_option("--jpeg-quality", options.jpeg_quality, "JPEG quality of the atlases")
      ->capture_default_str();
  app.add_option("--downscale", options.processor.downscale,
                 "process images at 1/N of the cameras' resolution (segmentation, hull, "
                 "texture; 2: a quarter of the pixels)")
      ->capture_default_str();
  bool strict = false;
  app.add_flag("--strict", strict,
               "fail (exit 1) when a frame is skipped or empty or warns, not only when "
               "no frame is done");
  AddSegmentFlags(app, &options.processor.segment, &segment_text);
  AddHullFlags(app, &options.processor.hull, &bbox);
  AddCleanupFlags(app, &options.processor.cleanup);
  AddTextureFlags(app, &options.processor.texturing);
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  ApplySegmentFlags(segment_text, &options.processor.segment);
  ApplyHullFlags(bbox, &options.processor.hull);
  options.capture_dir = capture;
  options.out_dir = out;
  options.calib_path = calib;
  options.processor.texture = pipeline::ParseTextureChoice(texture);
  CheckUserOptions(options);

  const bool tty = isatty(fileno(stderr));
  const auto start = std::chrono::steady_clock::now();
  const pipeline::RunReport report = pipeline::RunPipeline(
      options, [&](const pipeline::RunFrame& frame, int done, int total) {
        const double elapsed =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
                .count();
        const double rate = done / std::max(elapsed, 1e-9);
        const std::string line = fmt::format(
            "run: {}/{} frames  {:.2f} frames/s  ETA {:.0f} s  (frame {}: {} triangles, "
            "{:.0f} ms)",
            done, total, rate, (total - done) / std::max(rate, 1e-9), frame.index,
            frame.triangles, frame.times.total_ms + frame.write_ms);
        if (tty) {
          std::fprintf(stderr, "\r%s\033[K%s", line.c_str(), done == total ? "\n" : "");
        } else if (done == total || done % std::max(1, total / 10) == 0) {
          spdlog::info("{}", line);
        }
      });
  std::printf("%s\nwrote %s (sequence.json, meshes/*.glb, report.html)\n",
              report.ToString().c_str(), out.c_str());
  if (strict) {
    int warnings = static_cast<int>(report.warnings.size());
    std::string first = report.warnings.empty() ? "" : report.warnings.front();
    for (const pipeline::RunFrame& f : report.frames) {
      warnings += static_cast<int>(f.warnings.size());
      if (first.empty() && !f.ok) first = f.error;
      if (first.empty() && !f.warnings.empty())
        first = fmt::format("frame {}: {}", f.index, f.warnings.front());
    }
    if (report.frames_skipped > 0 || report.frames_empty > 0 || warnings > 0) {
      ThrowInputError(
          "--strict: {} skipped, {} empty, {} warning(s) (first: {}); the results are in "
          "{} but the run failed",
          report.frames_skipped, report.frames_empty, warnings, first, out);
    }
  }
  return report.frames_done > 0 ? 0 : 1;
}

}  // namespace studio4d::cli
