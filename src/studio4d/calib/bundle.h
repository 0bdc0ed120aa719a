// Bundle adjustment of chessboard observations (Triggs, McLauchlan, Hartley
// and Fitzgibbon 2000, "Bundle adjustment — a modern synthesis"): cameras with
// intrinsics K (zero skew), distortion [k1 k2 p1 p2 k3] and cam_from_world
// poses, boards with world_from_board poses, one residual per observed corner,
// a robust loss, solved with Ceres (the only file that includes Ceres is
// bundle.cc). The same solver refines one camera's intrinsics (Zhang 2000's
// nonlinear step: its pose held at the identity, boards free) and the whole
// rig (boards and cameras free, the world-frame board or camera held).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "studio4d/calib/chessboard.h"
#include "studio4d/core/camera.h"

namespace studio4d::calib {

// A rigid transform x_a = R * x_b + t ("a_from_b").
struct Pose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return R * x + t; }
  Pose operator*(const Pose& other) const { return {R * other.R, R * other.t + t}; }
  Pose Inverse() const { return {R.transpose(), -(R.transpose() * t)}; }
};

// The board corners seen by one camera in one view (canonical order).
struct BoardObservation {
  int camera = 0;
  int view = 0;
  std::vector<Eigen::Vector2d> corners;
};

struct BundleProblem {
  Board board;
  // Initial values in, refined values out. R, t are cam_from_world.
  std::vector<core::Camera> cameras;
  // world_from_board of each view.
  std::vector<Pose> boards;
  std::vector<BoardObservation> observations;
  // Held constant (empty vector: none). Holding one board or one camera pose
  // fixes the gauge (the board's known square size fixes the scale).
  std::vector<char> camera_pose_fixed;
  std::vector<char> board_fixed;
  bool intrinsics_fixed = false;
  // Holds k3 at its current value: with narrow fields of view it is poorly
  // constrained and absorbs noise.
  bool fix_k3 = false;
};

struct BundleOptions {
  // Huber loss scale in pixels: residuals beyond it count linearly, so one bad
  // corner cannot drag the rig. 0 = plain least squares.
  double robust_loss_px = 1.0;
  int max_iterations = 200;
  // Ceres stops when the relative cost decrease falls below this.
  double function_tolerance = 1e-12;
  double parameter_tolerance = 1e-12;
  // Threads for Jacobian evaluation and the linear solver.
  int num_threads = 1;
  void Check() const;
};

struct BundleSummary {
  bool converged = false;
  int iterations = 0;
  double initial_rms_px = 0;
  double final_rms_px = 0;
  std::string report;  // Ceres' full report
};

// Refines `problem` in place. S4D_CHECK on inconsistent indices.
BundleSummary SolveBundle(const BundleOptions& options, BundleProblem* problem);

// RMS reprojection error of each observation (pixels), and of all corners.
std::vector<double> ObservationRms(const BundleProblem& problem);
double OverallRms(const BundleProblem& problem);

}  // namespace studio4d::calib
