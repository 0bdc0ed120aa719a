// `studio4d calibrate`: calibrates the rig from chessboard images (a capture
// folder, or one glob per camera) and writes calib.json, optionally OpenCV
// YAML and a COLMAP text model. Zhang 2000 intrinsics and a Ceres bundle
// adjustment (Triggs et al. 2000) live in studio4d::calib; this is the thin
// command-line wrapper.
#include <cstdio>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/calib/calibrate.h"
#include "studio4d/calib/export.h"
#include "studio4d/capture/capture.h"
#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/rig.h"

namespace studio4d::cli {

int RunCalibrate(int argc, char** argv) {
  CLI::App app(
      "Calibrate the cameras from chessboard images: intrinsics, distortion and poses.\n"
      "  studio4d calibrate --capture DIR --out calib.json\n"
      "  studio4d calibrate --board 9x6 --square 0.025 --camera NAME=GLOB [...] --out "
      "calib.json\n"
      "Images with the same rank in each sorted glob were taken at the same instant.",
      "calibrate");
  std::string capture_dir, board_text, out, yaml_dir, colmap_dir, world_camera, report;
  std::vector<std::string> camera_globs;
  double square = 0;
  int floor_view = -1, threads = 0;
  double board_height = 0;
  app.add_option("--capture", capture_dir,
                 "capture folder (board from capture.json, images from calibration/)");
  app.add_option("--board", board_text,
                 "inner corners COLSxROWS, e.g. 9x6 (with --camera)");
  app.add_option("--square", square, "square side in metres (with --camera)");
  app.add_option("--camera", camera_globs, "NAME=GLOB: one camera's images (repeatable)");
  app.add_option("--out", out, "calib.json to write")->required();
  app.add_option(
      "--floor-view", floor_view,
      "view with the board lying on the floor (frame index for --capture, rank for "
      "--camera); default: found automatically");
  app.add_option(
      "--board-height", board_height,
      "height of the floor board's printed face above the floor, metres (default 0)");
  app.add_option("--world-camera", world_camera,
                 "use this camera's frame as the world instead");
  app.add_option("--opencv-yaml", yaml_dir,
                 "also write OpenCV YAML, one file per camera, here");
  app.add_option("--colmap", colmap_dir,
                 "also write a COLMAP text model (cameras.txt, images.txt) here");
  app.add_option("--report", report,
                 "write the full report (camera graph, Ceres summary) here");
  app.add_option("--threads", threads, "worker threads (default: all cores)");
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;

  if (threads < 0)
    ThrowInputError("--threads must be >= 0 (0: all cores), got {}", threads);
  calib::CalibrationImages images;
  if (!capture_dir.empty()) {
    if (!camera_globs.empty() || !board_text.empty()) {
      ThrowInputError("give either --capture or --board/--square/--camera, not both");
    }
    // Image sizes are checked by the detection, per camera, on the images it
    // reads; checking every frame of the take here too would double the reads.
    capture::OpenCaptureOptions open;
    open.check_all_sizes = false;
    const capture::CaptureInfo capture = capture::OpenCapture(capture_dir, open);
    images = calib::ImagesFromCapture(capture);
    if (floor_view >= 0) {
      const auto& idx = capture.calibration_indices;
      const auto it = std::find(idx.begin(), idx.end(), floor_view);
      if (it == idx.end())
        ThrowInputError("--floor-view {}: no such calibration frame", floor_view);
      floor_view = static_cast<int>(it - idx.begin());
    }
  } else {
    calib::Board board;
    if (std::sscanf(board_text.c_str(), "%dx%d", &board.cols, &board.rows) != 2 ||
        board.cols < 2 || board.rows < 2) {
      ThrowInputError("--board must be COLSxROWS inner corners (e.g. 9x6), got '{}'",
                      board_text);
    }
    if (!(square > 0))
      ThrowInputError("--square must be the square side in metres (e.g. 0.025)");
    if (camera_globs.empty())
      ThrowInputError("give --capture, or at least one --camera NAME=GLOB");
    std::vector<std::pair<std::string, std::string>> globs;
    for (const auto& entry : camera_globs) {
      const auto eq = entry.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == entry.size()) {
        ThrowInputError("--camera must be NAME=GLOB, got '{}'", entry);
      }
      for (const auto& [name, glob] : globs) {
        if (name == entry.substr(0, eq)) {
          ThrowInputError(
              "--camera {} is given twice ('{}' and '{}'); one --camera per camera", name,
              glob, entry.substr(eq + 1));
        }
      }
      globs.emplace_back(entry.substr(0, eq), entry.substr(eq + 1));
    }
    board.square = square;
    images = calib::ImagesFromGlobs(board, globs);
  }

  calib::CalibrateOptions options;
  options.num_threads = threads;
  options.world.floor_view = floor_view;
  options.world.board_height_m = board_height;
  if (!world_camera.empty()) {
    options.world.kind = calib::WorldFrameOptions::Kind::kCamera;
    options.world.camera = world_camera;
  }
  CheckUserOptions(options);
  const calib::CalibrationResult result = calib::Calibrate(images, options);
  core::WriteCalibJson(result.rig, out);
  std::printf("%s", result.summary.Table().c_str());
  spdlog::info("world frame: {}", result.summary.world_frame);
  spdlog::info("wrote {} ({} cameras, RMS {:.4f} px)", out, result.rig.size(),
               result.rig.rms_px);
  if (!report.empty()) {
    core::WriteFileAtomic(report, result.summary.FullReport());
    spdlog::info("wrote {}", report);
  }
  if (!yaml_dir.empty()) {
    calib::WriteOpenCvYaml(result.rig, yaml_dir);
    spdlog::info("wrote OpenCV YAML to {}", yaml_dir);
  }
  if (!colmap_dir.empty()) {
    calib::WriteColmapText(result.rig, colmap_dir);
    spdlog::info("wrote COLMAP model to {}", colmap_dir);
  }
  return 0;
}

}  // namespace studio4d::cli
