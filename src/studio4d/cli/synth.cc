// `studio4d synth`: writes a synthetic capture with full ground truth.
#include <chrono>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"
#include "studio4d/synth/studio.h"

namespace studio4d::cli {

int RunSynth(int argc, char** argv) {
  CLI::App app(
      "Render a synthetic capture of the virtual 13-camera studio: calibration board, "
      "empty "
      "studio and a take of a moving actor, with ground truth (calib, masks, meshes) in "
      "truth/.",
      "synth");
  std::string out, preset = "small", motion = "mixed", format = "png";
  synth::SynthOptions options;
  app.add_option("--out", out,
                 "capture folder to write (replaced only if it is a capture)")
      ->required();
  app.add_option("--preset", preset,
                 "tiny (5 cams, 320x240), small (13, 406x309) or studio "
                 "(13, 1624x1236)")
      ->capture_default_str();
  app.add_option("--frames", options.frames, "frames of the take at 25 fps")
      ->capture_default_str();
  int64_t seed = static_cast<int64_t>(options.seed);
  app.add_option("--seed", seed, "random seed (rig variation, board poses, noise)")
      ->capture_default_str();
  app.add_option("--motion", motion, "walk, dance, touch or mixed")
      ->capture_default_str();
  app.add_option("--format", format,
                 "png, jpg, bayer (raw RGGB mosaic in PNG) or mp4 (the take as "
                 "frames/<camera>.mp4)")
      ->capture_default_str();
  app.add_option("--calibration-frames", options.calibration_frames,
                 "chessboard poses, the floor pose included (default: by preset, "
                 "small 183, tiny and studio 57)");
  app.add_option("--background-frames", options.background_frames,
                 "frames of the empty studio")
      ->capture_default_str();
  app.add_flag("--auto-exposure", options.auto_exposure,
               "cameras' gain steps by +-20% and white balance shifts during the take");
  app.add_option("--noise", options.noise_sigma, "sensor noise sigma in 8-bit levels")
      ->capture_default_str();
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  options.preset = synth::ParsePreset(preset);
  options.motion = synth::ParseMotion(motion);
  options.format = synth::ParseImageFormat(format);
  if (options.frames < 1)
    ThrowInputError("--frames must be at least 1, got {}", options.frames);
  if (options.background_frames < 1) {
    ThrowInputError("--background-frames must be at least 1, got {}",
                    options.background_frames);
  }
  if (app.count("--calibration-frames") > 0 && options.calibration_frames < 0) {
    ThrowInputError("--calibration-frames must be >= 0, got {}",
                    options.calibration_frames);
  }
  if (seed < 0) ThrowInputError("--seed must be >= 0, got {}", seed);
  options.seed = static_cast<uint64_t>(seed);
  // Written so that NaN fails too.
  if (!(options.noise_sigma >= 0 && options.noise_sigma < 50)) {
    ThrowInputError("--noise must be in [0, 50), got {}", options.noise_sigma);
  }
  CheckUserOptions(options);
  synth::CheckCaptureOutput(out);
  const auto start = std::chrono::steady_clock::now();
  const synth::SyntheticStudio studio(options);
  const capture::BoardSpec& board = studio.options().board;
  spdlog::info(
      "synth: preset {} ({} cameras), {} frames of '{}', {} poses of a {}x{} board "
      "({:.0f} cm squares), seed {}",
      synth::PresetName(options.preset), studio.num_cameras(), options.frames,
      synth::MotionName(options.motion), studio.options().calibration_frames, board.cols,
      board.rows, 100 * board.square, options.seed);
  studio.WriteCapture(out);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  spdlog::info("synth: wrote {} in {:.1f} s", out, seconds);
  return 0;
}

}  // namespace studio4d::cli
