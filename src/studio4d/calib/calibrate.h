// Calibration of a rig of synchronised cameras from chessboard images: board
// detection in every image (chessboard.h), Zhang 2000 intrinsics per camera
// (intrinsics.h), relative poses from simultaneous detections chained over a
// camera graph, then one bundle adjustment (Triggs et al. 2000; bundle.h) of
// all intrinsics, distortions, camera poses and board poses with a robust loss.
//
// World frame (DESIGN.md: Z up, origin on the floor at the centre):
//  - kFloorBoard (default): one view shows the board lying flat on the floor,
//    printed face up. Origin at the centre of its corner grid (lowered by
//    board_height_m to the floor), X along its rows of `cols` corners, from
//    corner 0 (the corner next to a dark outer square, chessboard.h) towards
//    corner 1, Z up (towards the cameras), Y = Z x X. That board's pose
//    is held fixed in the bundle adjustment, which fixes the gauge. The view
//    is found automatically (the one board plane that has every camera and
//    every other board on its front side) or given by index.
//  - kCamera: the frame of a named camera is the world (its pose held fixed).
// A single camera is calibrated in its own frame unless a floor view is given.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "studio4d/calib/bundle.h"
#include "studio4d/calib/chessboard.h"
#include "studio4d/calib/intrinsics.h"
#include "studio4d/capture/capture.h"
#include "studio4d/core/rig.h"

namespace studio4d::calib {

// The images of one camera, one per view (instant); an empty path means the
// camera has no image for that view.
struct CameraImages {
  std::string name;
  std::vector<std::filesystem::path> images;
};
struct CalibrationImages {
  Board board;
  std::vector<std::string> view_names;  // one per view ("000012", a file stem)
  std::vector<CameraImages> cameras;
  // How to decode view v of camera c (BGR or grey 8-bit; InputError naming
  // the file if bad). Unset (default): cameras[c].images[v] is read as grey.
  // A capture of raw Bayer mosaics sets it with read_gives_rggb_mosaics, so
  // that the corners are not searched in the mosaic as if it were grey.
  std::function<cv::Mat(int camera, int view)> read;
  // `read` gives raw RGGB mosaics (8-bit, one channel): the corners are
  // searched in the debayered image and refined in the mosaic
  // (DetectChessboardInMosaic).
  bool read_gives_rggb_mosaics = false;
};

// Board corners found in each image (an empty list: no board accepted).
struct CameraDetections {
  std::string name;
  int width = 0, height = 0;
  std::vector<std::vector<Eigen::Vector2d>> views;
  std::vector<std::string> rejections;  // why a view has no board ("" if found)
};
struct RigDetections {
  Board board;
  std::vector<std::string> view_names;
  std::vector<CameraDetections> cameras;
};

struct WorldFrameOptions {
  enum class Kind { kFloorBoard, kCamera };
  Kind kind = Kind::kFloorBoard;
  // kFloorBoard: index of the floor view in view_names; -1 finds it.
  int floor_view = -1;
  // kFloorBoard: height of the printed face above the floor (the thickness of
  // the plate it is printed on), so that Z = 0 is the floor itself.
  double board_height_m = 0.0;
  // kCamera: the camera whose frame becomes the world.
  std::string camera;
  void Check() const;
};

struct CalibrateOptions {
  DetectorOptions detector;
  IntrinsicsOptions intrinsics;
  // The rig bundle adjustment (Huber loss at 1 px by default).
  BundleOptions bundle;
  WorldFrameOptions world;
  // Two cameras are linked in the camera graph when they saw at least this
  // many of the same board views (one shared view gives a pose, two or more
  // let a bad one be outvoted).
  int min_shared_views = 1;
  // After the bundle adjustment an observation (one camera, one view) whose
  // RMS exceeds max(outlier_factor * median, outlier_floor_px) is dropped and
  // the rig adjusted again.
  double outlier_factor = 3.0;
  double outlier_floor_px = 0.5;
  // Worker threads for detection, per-camera calibration and Ceres (0: all
  // cores TBB sees).
  int num_threads = 0;
  void Check() const;
};

struct CameraSummary {
  std::string name;
  int views_detected = 0;
  int views_used = 0;            // in the final bundle adjustment
  double rms_px = 0;             // after the bundle adjustment, over its used views
  double intrinsics_rms_px = 0;  // alone, before the rig adjustment
  double fx = 0, fy = 0, k1 = 0;
  std::vector<std::string> dropped;  // outlier views, by name
  std::string parent;                // camera it was reached from ("" = root)
  int shared_with_parent = 0;
};

struct CalibrationSummary {
  std::vector<CameraSummary> cameras;
  int num_views = 0;
  double rms_px = 0;
  std::string world_frame;  // how the world frame was fixed, for a person
  double detect_seconds = 0, intrinsics_seconds = 0, bundle_seconds = 0;
  int bundle_iterations = 0;
  // False when the last adjustment stopped at BundleOptions::max_iterations
  // (or another limit) before Ceres' tolerances were met: the rig may still
  // be usable (see rms_px), and CalibrateRig warns.
  bool converged = true;
  double bundle_initial_rms_px = 0;
  std::string bundle_report;  // Ceres' full report of the last adjustment
  // One row per camera: name, views used/detected, RMS, fx, fy, k1.
  std::string Table() const;
  // The table plus camera graph, world frame, timings and Ceres' report.
  std::string FullReport() const;
};

struct CalibrationResult {
  core::Rig rig;
  CalibrationSummary summary;
};

// Reads and detects every image (in parallel). InputError for an unreadable
// image, or images of different sizes within one camera.
RigDetections DetectRig(const CalibrationImages& images, const DetectorOptions& options,
                        int num_threads = 0);

// Calibrates from detections. InputError (and nothing half-done) when a
// camera has too few or degenerate views, a camera is not connected to the
// others, the world-frame view is not seen, or the board is ambiguous for a rig.
CalibrationResult CalibrateRig(const RigDetections& detections,
                               const CalibrateOptions& options);

// Indices of the cameras whose distortion model has no inverse somewhere on
// the image border (sampled every ~8 px): the polynomial folds inside the
// image. CalibrateRig refits such cameras with k3 = 0.
std::vector<int> FoldedCameras(const std::vector<core::Camera>& cameras);

// DetectRig then CalibrateRig (detect_seconds filled in).
CalibrationResult Calibrate(const CalibrationImages& images,
                            const CalibrateOptions& options);

// The calibration images of a capture folder (capture.json's board, the
// calibration/ folders; view names are the frame indices, "000012").
CalibrationImages ImagesFromCapture(const capture::CaptureInfo& capture);

// Views of `images` from sorted globs: the k-th file of every camera's glob
// is view k. InputError if a glob matches nothing or the counts differ.
CalibrationImages ImagesFromGlobs(
    const Board& board, const std::vector<std::pair<std::string, std::string>>& globs);

}  // namespace studio4d::calib
