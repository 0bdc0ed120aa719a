// Intrinsic calibration of one camera from chessboard views (Zhang 2000, "A
// flexible new technique for camera calibration"): a homography per view, the
// closed-form solution for K from the image of the absolute conic (zero skew
// imposed), board poses from the homographies, then nonlinear refinement of K,
// [k1 k2 p1 p2 k3] and all board poses (bundle.h), with outlier views dropped.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "studio4d/calib/bundle.h"
#include "studio4d/calib/chessboard.h"
#include "studio4d/core/camera.h"

namespace studio4d::calib {

struct IntrinsicsOptions {
  // Fewer views than this cannot separate focal length, principal point and
  // distortion reliably (Zhang needs 2 for K alone).
  int min_views = 3;
  // A view whose RMS exceeds max(outlier_factor * median view RMS,
  // outlier_floor_px) is dropped (a mis-detected or motion-blurred board)
  // and the camera refined again without it.
  double outlier_factor = 3.0;
  double outlier_floor_px = 0.5;
  // Focal length is only observable from boards tilted against the image
  // plane: at least min_tilted_views views must be tilted by min_tilt_deg.
  double min_tilt_deg = 8.0;
  int min_tilted_views = 2;
  // The refinement; plain least squares by default because outlier views are
  // removed explicitly and the residuals of one camera are well behaved.
  BundleOptions refine = {.robust_loss_px = 0.0};
  void Check() const;
};

struct IntrinsicsInput {
  std::string camera;  // for messages
  int width = 0, height = 0;
  // One entry per view; an empty corner list means no board in that view.
  std::vector<std::string> view_names;
  std::vector<std::vector<Eigen::Vector2d>> views;
};

struct IntrinsicsResult {
  core::Camera camera;  // K, dist, size, name, rms_px; R = I, t = 0
  // Per input view: used in the final fit, its cam_from_board and RMS (0 when
  // not used).
  std::vector<char> used;
  std::vector<Pose> cam_from_board;
  std::vector<double> view_rms_px;
  std::vector<std::string> dropped;  // outlier views, by name
  int views_detected = 0;
  int views_used = 0;
  double rms_px = 0;
  bool principal_point_fallback = false;  // Zhang's full solution was unusable
  std::string report;
};

// InputError (naming the camera) when there are too few views, the views are
// degenerate (all nearly parallel to the image) or the solution fails.
IntrinsicsResult CalibrateIntrinsics(const Board& board, const IntrinsicsInput& input,
                                     const IntrinsicsOptions& options = {});

// Building blocks, exposed for tests.
// Homography from board-plane coordinates (metres) to pixels, normalised DLT.
Eigen::Matrix3d BoardHomography(const Board& board,
                                const std::vector<Eigen::Vector2d>& corners);
// Zhang's closed form with zero skew. Returns false if the conic is not
// positive definite (noise, degenerate views).
bool ZhangClosedForm(const std::vector<Eigen::Matrix3d>& homographies,
                     Eigen::Matrix3d* K);
// fx and fy with the principal point held at (cx, cy): the fallback for few or
// weakly tilted views (OpenCV's initCameraMatrix2D makes the same assumption).
bool FocalWithPrincipalPoint(const std::vector<Eigen::Matrix3d>& homographies, double cx,
                             double cy, Eigen::Matrix3d* K);
// cam_from_board from K and the view's homography.
Pose PoseFromHomography(const Eigen::Matrix3d& K, const Eigen::Matrix3d& H);

}  // namespace studio4d::calib
