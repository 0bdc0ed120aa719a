// `studio4d compose`: a mixed-reality scene file exported as one GLB, a
// moment of it or the whole scene animated (view/compose.h).
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"
#include "studio4d/view/compose.h"

namespace studio4d::cli {

int RunCompose(int argc, char** argv) {
  CLI::App app(
      "Export a scene file (instances of sequences with placement, time offset and "
      "speed; "
      "docs/viewer.md) as one GLB: the scene at one time step, or with --animated every "
      "step as a node shown in turn. Opens in Blender (File > Import > glTF 2.0).",
      "compose");
  std::string scene, out;
  view::ComposeOptions options;
  app.add_option("SCENE", scene, "scene.json")->required();
  app.add_option("--out", out, "GLB to write")->required();
  auto* frame =
      app.add_option("--frame", options.frame, "scene time step to export (1/25 s each)")
          ->capture_default_str();
  app.add_flag("--animated", options.animated, "the whole scene as an animation")
      ->excludes(frame);
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  options.scene_path = scene;
  options.out_path = out;
  const view::ComposeReport report = view::Compose(options);
  spdlog::info("wrote {}: {} instances, {} time steps, {} meshes, {:.1f} MB", out,
               report.instances, report.steps, report.meshes, report.bytes / 1e6);
  return 0;
}

}  // namespace studio4d::cli
