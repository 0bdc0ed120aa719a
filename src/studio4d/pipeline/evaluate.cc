// Result folder against ground truth (see evaluate.h).
#include "studio4d/pipeline/evaluate.h"

#include <algorithm>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/capture/frame_source.h"
#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/eval/image_metrics.h"
#include "studio4d/eval/mesh_distance.h"
#include "studio4d/eval/silhouette_iou.h"
#include "studio4d/mesh/cleanup.h"
#include "studio4d/mesh/gltf.h"
#include "studio4d/mesh/ply.h"
#include "studio4d/mesh/topology.h"
#include "studio4d/pipeline/workspace.h"
#include "studio4d/segment/mask_metrics.h"
#include "studio4d/texture/texturer.h"

namespace fs = std::filesystem;

namespace studio4d::pipeline {

void EvaluateOptions::Check() const {
  if (capture_dir.empty()) ThrowInputError("--capture is required");
  if (result_dir.empty()) ThrowInputError("--result is required");
  if (texture_frames < 0 || texture_cameras < 0) {
    ThrowInputError("texture_frames and texture_cameras must be >= 0");
  }
  if (chamfer_samples < 100) ThrowInputError("chamfer_samples must be >= 100");
}

EvaluateReport EvaluateResult(const EvaluateOptions& options) {
  options.Check();
  capture::OpenCaptureOptions open;
  open.check_all_sizes = false;
  const capture::CaptureInfo capture = capture::OpenCapture(options.capture_dir, open);
  if (!capture.has_truth) {
    ThrowInputError(
        "{}: no truth/ folder; eval needs a synthetic capture (studio4d synth)",
        capture.root.string());
  }
  const Workspace ws(options.result_dir);
  const std::vector<int> meshes = ws.MeshIndices();
  if (meshes.empty()) {
    ThrowInputError("{}: no meshes/NNNNNN.glb; run `studio4d run` first",
                    options.result_dir.string());
  }
  EvaluateReport report;
  const core::Rig truth_rig = core::ReadCalibJson(capture.TruthCalibPath());
  core::Rig rig = truth_rig;
  if (fs::exists(ws.CalibPath())) {
    const core::Rig calib = core::ReadCalibJson(ws.CalibPath());
    report.has_calibration = true;
    report.calibration = eval::CompareRigs(calib, truth_rig);
    rig.cameras.clear();
    for (const std::string& name : capture.cameras)
      rig.cameras.push_back(calib.Get(name));
  }
  // Masks, when the run saved them.
  if (fs::is_directory(ws.MasksDir())) {
    double sum = 0;
    int count = 0;
    report.mask_min_f1 = 1;
    for (int index : meshes) {
      for (int c = 0; c < capture.num_cameras(); ++c) {
        const fs::path path = ws.MaskPath(capture.cameras[c], index);
        if (!fs::exists(path)) continue;
        cv::Mat ours = core::ReadGrayImage(path);
        const cv::Mat truth = core::ReadGrayImage(capture.TruthMaskPath(c, index));
        if (ours.size() != truth.size()) {
          // A run at --downscale N saved its masks at 1/N size: judged at the
          // truth's size, as the silhouette the hull was carved from.
          cv::resize(ours, ours, truth.size(), 0, 0, cv::INTER_LINEAR);
          cv::threshold(ours, ours, 127, 255, cv::THRESH_BINARY);
        }
        const double f1 = segment::CompareMasks(ours, truth).f1;
        sum += f1;
        report.mask_min_f1 = std::min(report.mask_min_f1, f1);
        ++count;
      }
    }
    if (count > 0) {
      report.has_masks = true;
      report.mask_mean_f1 = sum / count;
    }
  }
  // Surfaces.
  eval::ChamferOptions chamfer;
  chamfer.samples = options.chamfer_samples;
  eval::NormalErrorOptions normal_options;
  normal_options.samples = options.chamfer_samples;
  const eval::SilhouetteScorer silhouettes(truth_rig);
  for (int index : meshes) {
    mesh::Mesh ours = mesh::ReadGltf(ws.MeshPath(index));
    mesh::WeldVertices(&ours);  // the GLB splits vertices along UV seams
    const mesh::Mesh truth = mesh::ReadPly(capture.TruthMeshPath(index));
    const eval::ChamferReport d = eval::Chamfer(ours, truth, chamfer);
    report.chamfer_mm += 1e3 * d.mean();
    report.hull_to_truth_mm += 1e3 * d.a_to_b_mean;
    report.truth_to_hull_mm += 1e3 * d.b_to_a_mean;
    report.watertight += mesh::AnalyzeTopology(ours).IsClosedManifold();
    const eval::NormalErrorReport normals =
        eval::NormalError(ours, truth, normal_options);
    report.normal_median_deg += normals.median_deg;
    report.normal_mean_deg += normals.mean_deg;
    report.normal_p90_deg += normals.p90_deg;
    std::vector<cv::Mat> truth_masks;
    for (int c = 0; c < truth_rig.size(); ++c) {
      truth_masks.push_back(core::ReadGrayImage(capture.TruthMaskPath(c, index)));
    }
    report.silhouette_iou += eval::MeanIoU(silhouettes.Score(ours, truth_masks));
    ++report.frames;
  }
  report.normal_median_deg /= report.frames;
  report.normal_mean_deg /= report.frames;
  report.normal_p90_deg /= report.frames;
  report.silhouette_iou /= report.frames;
  report.chamfer_mm /= report.frames;
  report.hull_to_truth_mm /= report.frames;
  report.truth_to_hull_mm /= report.frames;

  // Texture: leave one camera out, on a few frames spread over the take.
  if (options.texture_frames > 0 && options.texture_cameras > 0) {
    const texture::Texturer texturer(rig, texture::TextureOptions());
    const capture::ImageFolderSource source(capture, capture::FrameKind::kTake);
    const int frames = std::min<int>(options.texture_frames, meshes.size());
    const int cameras = std::min(options.texture_cameras, rig.size());
    double psnr = 0, ssim = 0;
    for (int k = 0; k < frames; ++k) {
      const int index = meshes[k * meshes.size() / frames];
      mesh::Mesh ours = mesh::ReadGltf(ws.MeshPath(index));
      ours.corner_uvs.clear();
      ours.texture.release();
      mesh::WeldVertices(&ours);
      const capture::FrameSet set = source.Read(index);
      if (set.num_missing() > 0) continue;
      std::vector<cv::Mat> truth_masks;
      for (int c = 0; c < rig.size(); ++c) {
        truth_masks.push_back(core::ReadGrayImage(capture.TruthMaskPath(c, index)));
      }
      for (int j = 0; j < cameras; ++j) {
        const int held = (j * rig.size()) / cameras;
        const eval::LeaveOneOutResult r =
            eval::LeaveOneOut(texturer, ours, set.images, {}, held, truth_masks[held]);
        psnr += r.psnr_db;
        ssim += r.ssim;
        ++report.texture_samples;
      }
    }
    if (report.texture_samples > 0) {
      report.has_texture = true;
      report.texture_psnr_db = psnr / report.texture_samples;
      report.texture_ssim = ssim / report.texture_samples;
    }
  }
  return report;
}

std::string EvaluateReport::ToString() const {
  std::string s;
  if (has_calibration) {
    s += fmt::format(
        "calibration   worst camera: focal {:.3f}%, principal point {:.2f} px, centre "
        "{:.1f} "
        "mm, rotation {:.3f} deg\n",
        100 * calibration.worst.focal_rel, calibration.worst.principal_px,
        1e3 * calibration.worst.centre_m, calibration.worst.rotation_deg);
  }
  if (has_masks) {
    s += fmt::format("segmentation  mask F1 vs truth: mean {:.4f}, worst {:.4f}\n",
                     mask_mean_f1, mask_min_f1);
  }
  s += fmt::format(
      "surface       {} frames, {} watertight; vs true surface: mean {:.1f} mm "
      "(mesh->truth "
      "{:.1f}, truth->mesh {:.1f})\n",
      frames, watertight, chamfer_mm, hull_to_truth_mm, truth_to_hull_mm);
  s += fmt::format(
      "              normals vs true surface: median {:.1f} deg (mean {:.1f}, p90 "
      "{:.1f}); "
      "silhouettes vs true masks: IoU {:.4f}\n",
      normal_median_deg, normal_mean_deg, normal_p90_deg, silhouette_iou);
  if (has_texture) {
    s += fmt::format(
        "texture       leave-one-out PSNR {:.2f} dB, SSIM {:.4f} ({} held-out views)\n",
        texture_psnr_db, texture_ssim, texture_samples);
  }
  return s;
}

std::string EvaluateReport::ToJson() const {
  nlohmann::json j = {{"frames", frames},
                      {"watertight", watertight},
                      {"chamfer_mm", chamfer_mm},
                      {"mesh_to_truth_mm", hull_to_truth_mm},
                      {"truth_to_mesh_mm", truth_to_hull_mm},
                      {"normal_median_deg", normal_median_deg},
                      {"normal_mean_deg", normal_mean_deg},
                      {"normal_p90_deg", normal_p90_deg},
                      {"silhouette_iou", silhouette_iou}};
  if (has_calibration) {
    j["calibration"] = {{"worst_focal_rel", calibration.worst.focal_rel},
                        {"worst_principal_px", calibration.worst.principal_px},
                        {"worst_centre_m", calibration.worst.centre_m},
                        {"worst_rotation_deg", calibration.worst.rotation_deg}};
  }
  if (has_masks) j["masks"] = {{"mean_f1", mask_mean_f1}, {"min_f1", mask_min_f1}};
  if (has_texture) {
    j["texture"] = {{"psnr_db", texture_psnr_db},
                    {"ssim", texture_ssim},
                    {"held_out_views", texture_samples}};
  }
  return j.dump();
}

}  // namespace studio4d::pipeline
