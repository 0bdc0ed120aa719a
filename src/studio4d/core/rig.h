// A rig: the named, calibrated cameras of one capture session, and its file
// formats: calib.json (DESIGN.md), OpenCV FileStorage YAML intrinsics, and
// P-matrix lists (one 3x4 projection matrix per camera, as in the Oxford VGG
// multi-view datasets).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "studio4d/core/camera.h"

namespace studio4d::core {

struct Rig {
  std::vector<Camera> cameras;
  // Overall RMS reprojection error of the calibration (0 if unknown).
  double rms_px = 0.0;
  // The world is the source data set's mirrored in x, X' = (-x, y, z): set by
  // the import of left-handed P matrices (no proper rotations exist in their
  // own frame). calib.json "world_mirrored_x"; reconstruct can write meshes
  // back in the data set's frame.
  bool mirrored_x = false;

  int size() const { return static_cast<int>(cameras.size()); }
  // Index of the camera with this name, or -1.
  int Find(const std::string& name) const;
  // The camera with this name; throws InputError listing the known names.
  const Camera& Get(const std::string& name) const;
  // Checks every camera and that names are unique and non-empty.
  void Check() const;
};

// The calibration formats studio4d reads, for error messages that must say
// which exist (see rig_formats.h for the readers and their --format names).
inline constexpr const char* kCalibFormatList =
    "calib-json (calib.json), pmatrices (count, then 'NAME p11..p34'), middlebury "
    "(*_par.txt: count, then 'NAME k11..k33 r11..r33 t1 t2 t3'), colmap (cameras.txt + "
    "images.txt), opencv-yaml (camera_matrix, distortion_coefficients), opencv-stereo "
    "(M1 D1 M2 D2 R T or K1 D1 K2 D2 R T)";

// Largest |R R^T - I| (Frobenius) accepted in a rotation read from a user's
// file. Real tools print rotations to 6-8 digits (about 1e-6); 1e-3 is still
// a rotation to 0.03 degrees, while anything beyond it is a different matrix
// (a transposed, scaled or mistyped one), not rounding.
inline constexpr double kRotationTolerance = 1e-3;

// What ValidateImportedCamera repaired.
struct CameraRepair {
  double rotation_deviation = 0;  // |R R^T - I| before re-orthonormalising
  bool rotation_repaired = false;
  bool k_rescaled = false;  // K divided by its K(2,2)
};

// Checks a camera read from a user's file, field by field, and repairs what
// real files get slightly wrong: a rotation orthogonal only within
// kRotationTolerance becomes the nearest rotation (SVD), a K with K(2,2) != 1
// is rescaled. Anything else wrong (non-positive size or focal length, NaN or
// Inf, a reflection, K not upper triangular) is an InputError naming
// `source`, the camera and the field. After it, camera->Check() holds.
CameraRepair ValidateImportedCamera(const std::string& source, Camera* camera);
// ValidateImportedCamera on every camera, plus unique non-empty names; logs one
// warning per file that names the worst repaired camera and its deviation.
void ValidateImportedRig(const std::string& source, Rig* rig);

// calib.json: {"cameras": [{"name", "width", "height", "K", "dist", "R", "t",
// "rms_px"}], "rms_px"}. Matrices are row-major nested arrays.
Rig ReadCalibJson(const std::filesystem::path& path);
void WriteCalibJson(const Rig& rig, const std::filesystem::path& path);  // atomic
std::string CalibToJsonString(const Rig& rig);
Rig CalibFromJsonString(const std::string& text, const std::string& source_name);

// OpenCV FileStorage YAML/XML with the keys OpenCV's calibration sample
// writes: image_width, image_height, camera_matrix, distortion_coefficients
// (4, 5, 8 or more coefficients; only the first five are kept and the rest must
// be zero). Optional extrinsics: "R" (3x3) or "rvec" (3x1), and "t"/"tvec".
Camera ReadOpenCvYaml(const std::filesystem::path& path, const std::string& camera_name);

// Decomposes P = K [R | t] (RQ decomposition) with K(2,2) = 1, positive
// focal lengths, det(R) = +1 and positive depth (P X has w > 0 for points in
// front). Skew is kept. If the matrix implies a left-handed world
// (det(P[:, :3]) < 0) there is no such split: with `mirror_x` the world is
// mirrored first (X' = diag(-1, 1, 1) X, i.e. the first column of P negated);
// otherwise InputError.
Camera CameraFromProjectionMatrix(const Eigen::Matrix<double, 3, 4>& P, int width,
                                  int height, const std::string& name,
                                  bool mirror_x = false);

struct PMatrixImportOptions {
  // Mirror the world in x when the P matrices are left-handed (see above).
  bool mirror_left_handed = true;
  // Image size of every camera (P matrices do not carry it). Required.
  int width = 0;
  int height = 0;
  void Check() const;
};
struct PMatrixImport {
  Rig rig;
  bool mirrored_x = false;  // true when the world was mirrored
};
// P-matrix list text: first line the count N, then N lines
// "NAME p11 p12 ... p34" (row-major). Camera names are NAME without extension.
PMatrixImport ReadPMatrixList(const std::filesystem::path& path,
                              const PMatrixImportOptions& options);

}  // namespace studio4d::core
