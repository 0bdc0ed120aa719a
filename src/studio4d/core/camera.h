// The camera model of studio4d: OpenCV's pinhole camera with Brown–Conrady
// distortion [k1 k2 p1 p2 k3] and an optional skew term.
//
// Frames (DESIGN.md): x_cam = R * X_world + t  (cam_from_world), then
//   x' = x_cam / z,  x'' = distort(x'),
//   u = fx * x''_x + skew * x''_y + cx,   v = fy * x''_y + cy.
// Pixel centres sit at integer coordinates, as in OpenCV. Cameras we calibrate
// have zero skew; imported P-matrix datasets may carry one.
//
// Distortion follows OpenCV's calib3d documentation ("Camera Calibration and 3D
// Reconstruction"), so Project() agrees with cv::projectPoints and
// Undistort() with cv::undistortPoints (tests check both to 1e-6 px).
#pragma once

#include <array>
#include <optional>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace studio4d::core {

// A ray in the world frame: points origin + s * direction, s >= 0.
struct Ray {
  Eigen::Vector3d origin;
  Eigen::Vector3d direction;  // unit length
};

// Options of the iterative inverse of the distortion.
struct UndistortOptions {
  // Iterations of Gauss–Newton on distort(x) = x_d before giving up.
  int max_iterations = 30;
  // Converged when the residual |distort(x) - x_d| in normalised image
  // coordinates drops below this (1e-12 is ~1e-9 px for a 1000 px focal length).
  double tolerance = 1e-12;
  void Check() const;
};

// One calibrated camera: intrinsics, distortion, pose, image size.
struct Camera {
  std::string name;
  int width = 0;   // pixels
  int height = 0;  // pixels
  // K = [fx skew cx; 0 fy cy; 0 0 1].
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  // [k1 k2 p1 p2 k3], OpenCV order.
  std::array<double, 5> dist = {0, 0, 0, 0, 0};
  // cam_from_world rotation (proper: det = +1) and translation.
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  // RMS reprojection error of the calibration that produced it (0 if unknown).
  double rms_px = 0.0;

  double fx() const { return K(0, 0); }
  double fy() const { return K(1, 1); }
  double cx() const { return K(0, 2); }
  double cy() const { return K(1, 2); }
  double skew() const { return K(0, 1); }
  bool HasDistortion() const;

  // Throws studio4d::Error naming the bad field (non-positive size or focal
  // length, K not upper triangular with K(2,2)=1, R not a rotation, NaNs).
  void Check() const;

  // Camera centre in the world frame: -R^T t.
  Eigen::Vector3d CentreInWorld() const;
  Eigen::Vector3d CamFromWorld(const Eigen::Vector3d& point_in_world) const {
    return R * point_in_world + t;
  }
  // The 3x4 projection matrix K [R | t] (ignores distortion).
  Eigen::Matrix<double, 3, 4> ProjectionMatrix() const;

  // Normalised, undistorted image coordinates -> distorted ones. Inline: the
  // rasterizer and the texturer call it for every vertex of every camera.
  Eigen::Vector2d Distort(const Eigen::Vector2d& undistorted) const {
    const double k1 = dist[0], k2 = dist[1], p1 = dist[2], p2 = dist[3], k3 = dist[4];
    const double x = undistorted.x(), y = undistorted.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
  }
  // Inverse of Distort() by Gauss–Newton from x_d. Returns std::nullopt when it
  // does not converge (far outside the calibrated field of view).
  std::optional<Eigen::Vector2d> Undistort(const Eigen::Vector2d& distorted,
                                           const UndistortOptions& options = {}) const;

  // Distorted normalised coordinates <-> pixels (the affine part of K).
  Eigen::Vector2d NormalizedToPixel(const Eigen::Vector2d& distorted) const {
    return {fx() * distorted.x() + skew() * distorted.y() + cx(),
            fy() * distorted.y() + cy()};
  }
  Eigen::Vector2d PixelToNormalized(const Eigen::Vector2d& pixel) const;

  // Projects a world point to pixels with distortion. Returns false (and
  // leaves *pixel unchanged) for points with z_cam <= 0.
  bool Project(const Eigen::Vector3d& point_in_world, Eigen::Vector2d* pixel) const;
  // Projects a point already in the camera frame; same contract as Project().
  bool ProjectFromCam(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* pixel) const;

  // Undistorted normalised coordinates of a pixel (z = 1 plane), or nullopt if
  // the undistortion does not converge.
  std::optional<Eigen::Vector2d> PixelToUndistorted(
      const Eigen::Vector2d& pixel, const UndistortOptions& options = {}) const;
  // The world ray through a pixel, or nullopt as above.
  std::optional<Ray> BackProject(const Eigen::Vector2d& pixel,
                                 const UndistortOptions& options = {}) const;

  // True when the pixel lies inside the image, pixel centres at integers:
  // [-0.5, width-0.5) x [-0.5, height-0.5).
  bool InImage(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() < width - 0.5 &&
           pixel.y() < height - 0.5;
  }
  // True when the world point is in front of the camera and projects inside
  // the image.
  bool Sees(const Eigen::Vector3d& point_in_world) const;
};

// The camera of the same lens whose images are `camera`'s shrunk to
// (width / factor) x (height / factor) pixels, as cv::resize with that size
// does it: pixel edges scale by new/old per axis, so centres map as
// u' = s (u + 0.5) - 0.5. `factor` 1 returns the camera itself.
Camera DownscaledCamera(const Camera& camera, int factor);

// The viewing frustum of a camera as inward-facing planes in the world frame
// (n . X + d >= 0 inside): four side planes through the camera centre and the
// undistorted image border (sampled along each edge, so that barrel distortion
// cannot push the true border outside), plus near and far planes.
struct Frustum {
  std::array<Eigen::Vector4d, 6> planes;
  bool Contains(const Eigen::Vector3d& point_in_world) const;
};
Frustum ComputeFrustum(const Camera& camera, double near_m, double far_m);

// Rotation helpers: axis-angle (Rodrigues) vector <-> rotation matrix.
Eigen::Matrix3d RotationFromAngleAxis(const Eigen::Vector3d& angle_axis);
Eigen::Vector3d AngleAxisFromRotation(const Eigen::Matrix3d& rotation);
// Angle in degrees of the rotation taking a to b.
double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

// A camera at `centre_in_world` looking at `target_in_world`, image y axis as
// close as possible to -up (so that "up" in the world is up in the image).
Eigen::Matrix3d LookAtRotation(const Eigen::Vector3d& centre_in_world,
                               const Eigen::Vector3d& target_in_world,
                               const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

}  // namespace studio4d::core
