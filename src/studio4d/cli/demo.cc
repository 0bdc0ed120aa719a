// `studio4d demo`: the whole chain on a synthetic capture, measured against
// its ground truth.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"
#include "studio4d/pipeline/demo.h"

namespace studio4d::cli {

int RunDemo(int argc, char** argv) {
  CLI::App app(
      "Render a synthetic capture of the virtual studio, then calibrate, segment and "
      "reconstruct "
      "it with the real pipeline and compare every stage with the ground truth.",
      "demo");
  pipeline::DemoOptions options;
  std::string out = options.out_dir.string(), preset = "small", motion = "mixed";
  app.add_option("--out", out,
                 "output folder (capture/, calib.json, masks/, meshes/, report.json)")
      ->capture_default_str();
  app.add_option("--preset", preset, "tiny, small or studio")->capture_default_str();
  app.add_option("--frames", options.frames, "frames of the take")->capture_default_str();
  app.add_option("--motion", motion, "walk, dance, touch or mixed")
      ->capture_default_str();
  app.add_option("--seed", options.seed, "random seed of the synthetic studio")
      ->capture_default_str();
  app.add_option("--voxel", options.voxel_m, "hull voxel size (m)")
      ->capture_default_str();
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  options.out_dir = out;
  options.preset = synth::ParsePreset(preset);
  options.motion = synth::ParseMotion(motion);
  if (options.frames < 1)
    ThrowInputError("--frames must be at least 1, got {}", options.frames);
  if (!(options.voxel_m >= 0.002 && options.voxel_m <= 0.1)) {
    ThrowInputError("--voxel must be between 0.002 and 0.1 m, got {}", options.voxel_m);
  }
  const pipeline::DemoReport report = pipeline::RunDemo(options);
  std::printf(
      "\n%s\nwrote %s (meshes/*.glb open in any glTF viewer; report.json has the "
      "figures)\n",
      report.ToString().c_str(), out.c_str());
  return 0;
}

}  // namespace studio4d::cli
