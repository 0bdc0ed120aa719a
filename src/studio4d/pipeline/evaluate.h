// Every quality figure of a result folder against a synthetic capture's
// ground truth (truth/): calibration error, mask F1, surface distance, and
// leave-one-out texture PSNR/SSIM. What `studio4d eval` prints and the demo
// reports; tests assert on the same numbers.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "studio4d/eval/rig_error.h"

namespace studio4d::pipeline {

struct EvaluateOptions {
  std::filesystem::path capture_dir;  // with truth/
  std::filesystem::path result_dir;   // as `run` writes it
  // Frames scored for the surface distance (all meshes) and the texture:
  // leave-one-out over `texture_cameras` held-out cameras on up to
  // `texture_frames` frames (each one re-textures the frame). Defaults 2, 3.
  int texture_frames = 2;
  int texture_cameras = 3;
  int chamfer_samples = 20000;
  void Check() const;
};

struct EvaluateReport {
  bool has_calibration = false;
  eval::RigError calibration;
  bool has_masks = false;
  double mask_mean_f1 = 0, mask_min_f1 = 0;
  int frames = 0, watertight = 0;
  double chamfer_mm = 0, hull_to_truth_mm = 0, truth_to_hull_mm = 0;  // means over frames
  // Face normals against the true surface's (eval::NormalError), degrees,
  // and the meshes' silhouettes in the true cameras against the true masks
  // (eval::SilhouetteScorer): means over frames.
  double normal_median_deg = 0, normal_mean_deg = 0, normal_p90_deg = 0;
  double silhouette_iou = 0;
  bool has_texture = false;
  double texture_psnr_db = 0, texture_ssim = 0;  // leave-one-out means
  int texture_samples = 0;
  std::string ToString() const;  // a table for a person
  std::string ToJson() const;    // the same as a JSON object
};

// InputError when the capture has no truth/ or the result no meshes.
EvaluateReport EvaluateResult(const EvaluateOptions& options);

}  // namespace studio4d::pipeline
