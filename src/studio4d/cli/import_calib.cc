// `studio4d import-calib`: brings cameras calibrated elsewhere into calib.json.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"
#include "studio4d/core/rig.h"
#include "studio4d/core/rig_formats.h"

namespace studio4d::cli {

int RunImportCalib(int argc, char** argv) {
  CLI::App app(
      "Convert cameras calibrated elsewhere to calib.json (docs/formats.md): Middlebury "
      "*_par.txt, COLMAP text models, OpenCV YAML (one camera, or stereoCalibrate's "
      "M1 D1 M2 D2 R T), P-matrix lists. The format is recognised from the files "
      "unless --format names it. Rotations orthogonal only to their printed digits "
      "are replaced by the nearest rotation (with a warning).",
      "import-calib");
  std::vector<std::string> inputs, yaml, names;
  std::string pmatrices, size, out, format = "auto";
  bool no_mirror = false;
  app.add_option("--in", inputs,
                 "calibration file(s): a *_par.txt, a COLMAP folder (or its "
                 "cameras.txt), OpenCV YAML (stereo: intrinsics.yml extrinsics.yml), a "
                 "P-matrix list, a calib.json");
  app.add_option("--format", format,
                 "auto, middlebury, colmap, opencv-stereo, opencv-yaml, pmatrices, "
                 "calib-json")
      ->capture_default_str();
  app.add_option("--pmatrices", pmatrices,
                 "P-matrix list: line 1 the count, then 'NAME p11 ... p34' per camera "
                 "(same as --in FILE --format pmatrices)");
  app.add_option("--size", size,
                 "image size WxH where the file has none (P matrices; Middlebury "
                 "without its images beside the file; stereo YAML without it)");
  app.add_flag("--no-mirror", no_mirror,
               "refuse left-handed P matrices instead of mirroring the world in x");
  app.add_option("--opencv-yaml", yaml,
                 "NAME=FILE: OpenCV FileStorage intrinsics (repeatable)");
  app.add_option("--names", names, "opencv-stereo: names of the two cameras")
      ->expected(2);
  app.add_option("--out", out, "calib.json to write")->required();
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  if (!pmatrices.empty()) {
    inputs.push_back(pmatrices);
    if (format == "auto") format = "pmatrices";
  }
  if (inputs.empty() == yaml.empty()) {
    ThrowInputError(
        "give the calibration with --in FILE (or --pmatrices), or cameras "
        "with --opencv-yaml NAME=FILE; not both");
  }
  core::CalibImportOptions options;
  options.format = core::ParseCalibFormat(format);
  options.mirror_left_handed = !no_mirror;
  if (!size.empty()) {
    // The whole text must be the size ("720x576junk" is a typo, not a size),
    // and each side a real image's (a camera of 10^5 pixels across is one).
    constexpr int kMaxSide = 100000;
    char rest = 0;
    if (std::sscanf(size.c_str(), "%dx%d%c", &options.width, &options.height, &rest) !=
            2 ||
        options.width <= 0 || options.height <= 0 || options.width > kMaxSide ||
        options.height > kMaxSide) {
      ThrowInputError("--size must be WxH with sides in 1..{} (e.g. 720x576), got '{}'",
                      kMaxSide, size);
    }
  }
  if (names.size() == 2) {
    options.stereo_names[0] = names[0];
    options.stereo_names[1] = names[1];
  }
  core::Rig rig;
  if (!inputs.empty()) {
    const std::vector<std::filesystem::path> paths(inputs.begin(), inputs.end());
    const core::CalibImport imported = core::ImportCalibration(paths, options);
    if (imported.mirrored_x) {
      spdlog::warn("{}: left-handed P matrices; world mirrored in x (X' = (-x, y, z))",
                   inputs[0]);
    }
    spdlog::info("{}: {} format, {} cameras", inputs[0],
                 core::CalibFormatName(imported.format), imported.rig.size());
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
    core::ValidateImportedRig("--opencv-yaml", &rig);
  }
  core::WriteCalibJson(rig, out);
  spdlog::info("wrote {} ({} cameras)", out, rig.size());
  return 0;
}

}  // namespace studio4d::cli
