// The demo chain and its report.
#include "studio4d/pipeline/demo.h"

#include <chrono>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "studio4d/calib/calibrate.h"
#include "studio4d/capture/capture.h"
#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/eval/mesh_distance.h"
#include "studio4d/hull/reconstruct.h"
#include "studio4d/mesh/ply.h"
#include "studio4d/mesh/topology.h"
#include "studio4d/segment/segment_capture.h"

namespace fs = std::filesystem;

namespace studio4d::pipeline {

namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

void DemoOptions::Check() const {
  S4D_CHECK(!out_dir.empty(), "DemoOptions::out_dir must be set");
  S4D_CHECK(frames >= 1, "DemoOptions::frames must be >= 1, got {}", frames);
  S4D_CHECK(voxel_m >= 0.002 && voxel_m <= 0.1,
            "DemoOptions::voxel_m must be in [2 mm, 10 cm]");
}

DemoReport RunDemo(const DemoOptions& options) {
  options.Check();
  DemoReport report;
  const fs::path capture_dir = options.out_dir / "capture";
  if (fs::exists(options.out_dir) && !fs::is_directory(options.out_dir)) {
    ThrowInputError("{}: exists and is not a folder; choose another --out",
                    options.out_dir.string());
  }

  // 1. The synthetic capture (the folder is replaced only if it is a capture).
  auto start = std::chrono::steady_clock::now();
  synth::SynthOptions synth_options;
  synth_options.preset = options.preset;
  synth_options.motion = options.motion;
  synth_options.frames = options.frames;
  synth_options.seed = options.seed;
  const synth::SyntheticStudio studio(synth_options);
  spdlog::info("demo 1/4: rendering the synthetic studio ({} cameras, {} frames) into {}",
               studio.num_cameras(), options.frames, capture_dir.string());
  studio.WriteCapture(capture_dir);
  report.synth_s = SecondsSince(start);
  report.num_cameras = studio.num_cameras();
  const capture::CaptureInfo capture = capture::OpenCapture(capture_dir);

  // 2. Calibration from the chessboard sequence, compared with the true rig.
  start = std::chrono::steady_clock::now();
  spdlog::info("demo 2/4: calibrating {} cameras from {} board views",
               capture.num_cameras(), capture.calibration_indices.size());
  calib::CalibrateOptions calib_options;
  // The synthetic board is printed on a 2 mm plate lying on the floor.
  calib_options.world.board_height_m = 0.002;
  const calib::CalibrationResult calibration =
      calib::Calibrate(calib::ImagesFromCapture(capture), calib_options);
  const fs::path calib_path = options.out_dir / "calib.json";
  core::WriteCalibJson(calibration.rig, calib_path);
  report.calibrate_s = SecondsSince(start);
  report.calib_rms_px = calibration.summary.rms_px;
  report.calib_error =
      eval::CompareRigs(calibration.rig, core::ReadCalibJson(capture.TruthCalibPath()));

  // 3. Segmentation by the paper's method, scored against the true masks.
  start = std::chrono::steady_clock::now();
  spdlog::info("demo 3/4: segmenting {} images",
               capture.num_cameras() * capture.frame_indices.size());
  segment::SegmentCaptureOptions segment_options;
  const segment::SegmentCaptureReport segmented =
      segment::SegmentCapture(capture, segment_options, options.out_dir);
  report.segment_s = SecondsSince(start);
  report.mask_mean_f1 = segmented.mean_f1;
  report.mask_min_f1 = segmented.min_f1;

  // 4. Visual hull and marching cubes with the calibrated rig and our masks.
  start = std::chrono::steady_clock::now();
  spdlog::info("demo 4/4: carving the visual hull at {:.0f} mm voxels",
               options.voxel_m * 1e3);
  hull::ReconstructOptions reconstruct;
  reconstruct.capture_dir = capture_dir;
  reconstruct.calib_path = calib_path;
  reconstruct.masks_dir = options.out_dir / "masks";
  reconstruct.out_dir = options.out_dir;
  reconstruct.hull.voxel_size = options.voxel_m;
  const hull::ReconstructReport reconstructed = hull::Reconstruct(reconstruct);
  report.reconstruct_s = SecondsSince(start);

  // The meshes against the actor's true surface.
  start = std::chrono::steady_clock::now();
  for (const hull::FrameReport& frame : reconstructed.frames) {
    DemoFrame f;
    f.index = frame.index;
    f.watertight = !frame.empty && frame.topology.IsClosedManifold();
    if (!frame.empty) {
      const mesh::Mesh ours = mesh::ReadPly(options.out_dir / "meshes" /
                                            fmt::format("{:06d}.ply", frame.index));
      const mesh::Mesh truth = mesh::ReadPly(capture.TruthMeshPath(frame.index));
      eval::ChamferOptions chamfer;
      chamfer.samples = 20000;
      const eval::ChamferReport distance = eval::Chamfer(ours, truth, chamfer);
      f.triangles = ours.num_triangles();
      f.chamfer_mm = 1e3 * distance.mean();
      f.hull_to_truth_mm = 1e3 * distance.a_to_b_mean;
      f.truth_to_hull_mm = 1e3 * distance.b_to_a_mean;
    }
    report.frames.push_back(f);
  }
  report.evaluate_s = SecondsSince(start);

  nlohmann::json frames = nlohmann::json::array();
  for (const DemoFrame& f : report.frames) {
    frames.push_back({{"index", f.index},
                      {"triangles", f.triangles},
                      {"watertight", f.watertight},
                      {"chamfer_mm", f.chamfer_mm},
                      {"hull_to_truth_mm", f.hull_to_truth_mm},
                      {"truth_to_hull_mm", f.truth_to_hull_mm}});
  }
  const nlohmann::json json = {
      {"cameras", report.num_cameras},
      {"seconds",
       {{"synth", report.synth_s},
        {"calibrate", report.calibrate_s},
        {"segment", report.segment_s},
        {"reconstruct", report.reconstruct_s},
        {"evaluate", report.evaluate_s}}},
      {"calibration",
       {{"rms_px", report.calib_rms_px},
        {"worst_focal_rel", report.calib_error.worst.focal_rel},
        {"worst_principal_px", report.calib_error.worst.principal_px},
        {"worst_centre_m", report.calib_error.worst.centre_m},
        {"worst_rotation_deg", report.calib_error.worst.rotation_deg}}},
      {"segmentation",
       {{"mean_f1", report.mask_mean_f1}, {"min_f1", report.mask_min_f1}}},
      {"frames", frames}};
  core::WriteFileAtomic(options.out_dir / "report.json", json.dump(2) + "\n");
  return report;
}

std::string DemoReport::ToString() const {
  std::string s;
  s += fmt::format(
      "calibration   {} cameras, RMS {:.3f} px; worst camera: focal {:.3f}%, principal "
      "point {:.2f} px, centre {:.1f} mm, rotation {:.3f} deg  ({:.1f} s)\n",
      num_cameras, calib_rms_px, 100 * calib_error.worst.focal_rel,
      calib_error.worst.principal_px, 1e3 * calib_error.worst.centre_m,
      calib_error.worst.rotation_deg, calibrate_s);
  s += fmt::format(
      "segmentation  mask F1 vs truth: mean {:.4f}, worst {:.4f}  ({:.1f} s)\n",
      mask_mean_f1, mask_min_f1, segment_s);
  int watertight = 0;
  double chamfer = 0, out = 0, in = 0;
  for (const DemoFrame& f : frames) {
    watertight += f.watertight;
    chamfer += f.chamfer_mm;
    out += f.hull_to_truth_mm;
    in += f.truth_to_hull_mm;
  }
  const double n = std::max<size_t>(frames.size(), 1);
  s += fmt::format(
      "reconstruction {} frames, {} watertight; mesh vs true surface: mean {:.1f} mm "
      "(hull->truth {:.1f} mm, truth->hull {:.1f} mm)  ({:.1f} s)\n",
      frames.size(), watertight, chamfer / n, out / n, in / n, reconstruct_s);
  s += fmt::format("synthetic capture rendered in {:.1f} s; evaluation {:.1f} s\n",
                   synth_s, evaluate_s);
  return s;
}

}  // namespace studio4d::pipeline
