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
      "Render a synthetic capture of the virtual studio, run the whole studio on it "
      "(calibrate, segment, hull, texture) and compare every stage with the ground "
      "truth.",
      "demo");
  pipeline::DemoOptions options;
  std::string out = options.out_dir.string(), preset = "small", motion = "mixed",
              texture = "atlas";
  app.add_option(
         "--out", out,
         "output folder (capture/, calib.json, meshes/, sequence.json, report.html)")
      ->capture_default_str();
  app.add_option("--preset", preset, "tiny, small or studio")->capture_default_str();
  app.add_option("--frames", options.frames, "frames of the take")->capture_default_str();
  app.add_option("--motion", motion, "walk, dance, touch or mixed")
      ->capture_default_str();
  int64_t seed = static_cast<int64_t>(options.seed);
  app.add_option("--seed", seed, "random seed of the synthetic studio")
      ->capture_default_str();
  app.add_option("--voxel", options.voxel_m, "hull voxel size (m)")
      ->capture_default_str();
  app.add_option("--texture", texture, "atlas, vertex or off")->capture_default_str();
  app.add_option("--threads", options.threads, "worker threads (0: all cores)")
      ->capture_default_str();
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  if (seed < 0) ThrowInputError("--seed must be >= 0, got {}", seed);
  options.seed = static_cast<uint64_t>(seed);
  options.out_dir = out;
  options.preset = synth::ParsePreset(preset);
  options.motion = synth::ParseMotion(motion);
  options.texture = pipeline::ParseTextureChoice(texture);
  CheckUserOptions(options);
  const pipeline::DemoReport report = pipeline::RunDemo(options);
  std::printf(
      "\n%s\nwrote %s: meshes/*.glb (open in any glTF viewer), sequence.json, "
      "report.html (open in a browser)\nwatch it: studio4d view %s\n",
      report.ToString().c_str(), out.c_str(), out.c_str());
  return 0;
}

}  // namespace studio4d::cli
