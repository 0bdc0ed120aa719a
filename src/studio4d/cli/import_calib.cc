// `studio4d import-calib`: brings cameras calibrated elsewhere into calib.json.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"
#include "studio4d/core/rig.h"

namespace studio4d::cli {

int RunImportCalib(int argc, char** argv) {
  CLI::App app("Convert cameras calibrated elsewhere to calib.json (DESIGN.md).",
               "import-calib");
  std::string pmatrices, size, out;
  std::vector<std::string> yaml;
  bool no_mirror = false;
  app.add_option("--pmatrices", pmatrices,
                 "P-matrix list: line 1 the count, then 'NAME p11 ... p34' per camera");
  app.add_option("--size", size,
                 "image size WxH for --pmatrices (P matrices carry none)");
  app.add_flag("--no-mirror", no_mirror,
               "refuse left-handed P matrices instead of mirroring the world in x");
  app.add_option("--opencv-yaml", yaml,
                 "NAME=FILE: OpenCV FileStorage intrinsics (repeatable)");
  app.add_option("--out", out, "calib.json to write")->required();
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  if (pmatrices.empty() == yaml.empty()) {
    ThrowInputError("give exactly one of --pmatrices or --opencv-yaml");
  }
  core::Rig rig;
  if (!pmatrices.empty()) {
    core::PMatrixImportOptions options;
    if (std::sscanf(size.c_str(), "%dx%d", &options.width, &options.height) != 2 ||
        options.width <= 0 || options.height <= 0) {
      ThrowInputError("--size must be WxH (e.g. 720x576), got '{}'", size);
    }
    options.mirror_left_handed = !no_mirror;
    const core::PMatrixImport imported = core::ReadPMatrixList(pmatrices, options);
    if (imported.mirrored_x) {
      spdlog::warn("{}: left-handed P matrices; world mirrored in x (X' = (-x, y, z))",
                   pmatrices);
    }
    rig = imported.rig;
  } else {
    for (const auto& entry : yaml) {
      const auto eq = entry.find('=');
      if (eq == std::string::npos || eq == 0) {
        ThrowInputError("--opencv-yaml must be NAME=FILE, got '{}'", entry);
      }
      rig.cameras.push_back(
          core::ReadOpenCvYaml(entry.substr(eq + 1), entry.substr(0, eq)));
    }
    try {
      rig.Check();
    } catch (const Error& e) {
      ThrowInputError("{}", e.what());
    }
  }
  core::WriteCalibJson(rig, out);
  spdlog::info("wrote {} ({} cameras)", out, rig.size());
  return 0;
}

}  // namespace studio4d::cli
