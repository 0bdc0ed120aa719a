// `studio4d eval`: every quality figure of a result against a synthetic
// capture's ground truth; a thin wrapper over pipeline::EvaluateResult.
#include <cstdio>

#include <CLI/CLI.hpp>

#include "studio4d/cli/commands.h"
#include "studio4d/pipeline/evaluate.h"

namespace studio4d::cli {

int RunEval(int argc, char** argv) {
  CLI::App app(
      "Score a result folder against the ground truth of a synthetic capture: "
      "calibration "
      "error, mask F1 (when masks were saved), distance to the true surface, "
      "leave-one-out "
      "texture PSNR and SSIM.",
      "eval");
  pipeline::EvaluateOptions options;
  std::string capture, result;
  bool as_json = false;
  app.add_option("--capture", capture, "synthetic capture folder (with truth/)")
      ->required();
  app.add_option("--result", result, "result folder of `studio4d run`")->required();
  app.add_option("--texture-frames", options.texture_frames,
                 "frames re-textured for the leave-one-out PSNR (0: skip)")
      ->capture_default_str();
  app.add_option("--texture-cameras", options.texture_cameras,
                 "held-out cameras per frame")
      ->capture_default_str();
  app.add_flag("--json", as_json, "print JSON instead of the table");
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  options.capture_dir = capture;
  options.result_dir = result;
  const pipeline::EvaluateReport report = pipeline::EvaluateResult(options);
  std::printf("%s\n", as_json ? report.ToJson().c_str() : report.ToString().c_str());
  return 0;
}

}  // namespace studio4d::cli
