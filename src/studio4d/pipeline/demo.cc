// The demo chain and its report (see demo.h).
#include "studio4d/pipeline/demo.h"

#include <algorithm>
#include <chrono>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "studio4d/capture/capture.h"
#include "studio4d/core/error.h"
#include "studio4d/core/rig.h"
#include "studio4d/pipeline/report.h"

namespace fs = std::filesystem;

namespace studio4d::pipeline {

namespace {
double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace

void DemoOptions::Check() const {
  if (out_dir.empty()) ThrowInputError("--out must be set");
  if (frames < 1) ThrowInputError("--frames must be at least 1, got {}", frames);
  if (!(voxel_m >= 0.002 && voxel_m <= 0.1)) {
    ThrowInputError("--voxel must be between 0.002 and 0.1 m, got {}", voxel_m);
  }
  if (threads < 0) ThrowInputError("--threads must be >= 0, got {}", threads);
}

DemoReport RunDemo(const DemoOptions& options) {
  options.Check();
  DemoReport report;
  const fs::path capture_dir = options.out_dir / "capture";
  if (fs::exists(options.out_dir) && !fs::is_directory(options.out_dir)) {
    ThrowInputError("{}: exists and is not a folder; choose another --out",
                    options.out_dir.string());
  }
  // A folder of someone else's is not the demo's to write into (synth
  // refuses the same): only an empty folder or an earlier demo's.
  if (fs::is_directory(options.out_dir) && !fs::is_empty(options.out_dir) &&
      !fs::exists(capture_dir / "capture.json")) {
    ThrowInputError(
        "{}: exists and is not a demo's folder (no capture/capture.json); choose a new "
        "--out or remove it",
        options.out_dir.string());
  }
  synth::CheckCaptureOutput(capture_dir);

  // 1. The synthetic capture (the folder is replaced only if it is a capture).
  auto start = std::chrono::steady_clock::now();
  synth::SynthOptions synth_options;
  synth_options.preset = options.preset;
  synth_options.motion = options.motion;
  synth_options.frames = options.frames;
  synth_options.seed = options.seed;
  const synth::SyntheticStudio studio(synth_options);
  spdlog::info("demo 1/3: rendering the synthetic studio ({} cameras, {} frames) into {}",
               studio.num_cameras(), options.frames, capture_dir.string());
  studio.WriteCapture(capture_dir);
  report.synth_s = SecondsSince(start);

  // 2. The one-command run: calibration from the board images included.
  start = std::chrono::steady_clock::now();
  spdlog::info("demo 2/3: studio4d run (calibrate, segment, hull, texture) into {}",
               options.out_dir.string());
  RunOptions run;
  run.capture_dir = capture_dir;
  run.out_dir = options.out_dir;
  // The folder is the demo's own, whichever take (preset, seed) it held
  // before: without run.json the run does not refuse it as another take's
  // (frames whose records still match are kept all the same).
  std::error_code ec;
  fs::remove(Workspace(options.out_dir).RunPath(), ec);
  // The synthetic board is printed on a 2 mm plate lying on the floor.
  run.board_height_m = 0.002;
  run.processor.hull.voxel_size = options.voxel_m;
  run.processor.texture = options.texture;
  run.save_masks = true;  // scored below against the true masks
  run.threads = options.threads;
  report.run = RunPipeline(run);
  report.run_s = SecondsSince(start);

  // 3. Every figure against the truth, into the reports.
  start = std::chrono::steady_clock::now();
  spdlog::info("demo 3/3: scoring against the ground truth");
  EvaluateOptions evaluate;
  evaluate.capture_dir = capture_dir;
  evaluate.result_dir = options.out_dir;
  if (options.texture == TextureChoice::kOff) evaluate.texture_frames = 0;
  report.quality = EvaluateResult(evaluate);
  report.evaluate_s = SecondsSince(start);
  const core::Rig rig = core::ReadCalibJson(Workspace(options.out_dir).CalibPath());
  WriteRunReports(Workspace(options.out_dir), rig, run, report.run,
                  report.quality.ToJson());
  return report;
}

std::string DemoReport::ToString() const {
  return fmt::format(
      "{}{}"
      "time          synthetic capture {:.1f} s, run {:.1f} s (calibration {:.1f} s), "
      "evaluation {:.1f} s\n",
      quality.ToString(), run.ToString(), synth_s, run_s, run.calibrate_s, evaluate_s);
}

}  // namespace studio4d::pipeline
