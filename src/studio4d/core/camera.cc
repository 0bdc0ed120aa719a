// Camera model: projection, distortion and its iterative inverse, frustum.
#include "studio4d/core/camera.h"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "studio4d/core/error.h"

namespace studio4d::core {

void UndistortOptions::Check() const {
  S4D_CHECK(max_iterations > 0, "UndistortOptions::max_iterations must be > 0, got {}",
            max_iterations);
  S4D_CHECK(tolerance > 0, "UndistortOptions::tolerance must be > 0, got {}", tolerance);
}

bool Camera::HasDistortion() const {
  for (double d : dist) {
    if (d != 0.0) return true;
  }
  return false;
}

void Camera::Check() const {
  S4D_CHECK(width > 0 && height > 0,
            "camera '{}': width and height must be > 0, got {}x{}", name, width, height);
  S4D_CHECK(K.allFinite() && R.allFinite() && t.allFinite(),
            "camera '{}': K, R and t must be finite", name);
  for (double d : dist)
    S4D_CHECK(std::isfinite(d), "camera '{}': dist must be finite", name);
  S4D_CHECK(fx() > 0 && fy() > 0,
            "camera '{}': K focal lengths must be > 0, got fx={} fy={}", name, fx(),
            fy());
  S4D_CHECK(K(1, 0) == 0 && K(2, 0) == 0 && K(2, 1) == 0 && K(2, 2) == 1,
            "camera '{}': K must be upper triangular with K(2,2)=1", name);
  const double orthogonality = (R * R.transpose() - Eigen::Matrix3d::Identity()).norm();
  S4D_CHECK(orthogonality < 1e-6 && R.determinant() > 0,
            "camera '{}': R must be a proper rotation (|R R^T - I| = {}, det = {})", name,
            orthogonality, R.determinant());
}

Eigen::Vector3d Camera::CentreInWorld() const { return -R.transpose() * t; }

Eigen::Matrix<double, 3, 4> Camera::ProjectionMatrix() const {
  Eigen::Matrix<double, 3, 4> rt;
  rt.leftCols<3>() = R;
  rt.col(3) = t;
  return K * rt;
}

namespace {

// Jacobian of Camera::Distort at p.
Eigen::Matrix2d DistortJacobian(const std::array<double, 5>& dist,
                                const Eigen::Vector2d& p) {
  const double k1 = dist[0], k2 = dist[1], p1 = dist[2], p2 = dist[3], k3 = dist[4];
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double dradial_dr2 = k1 + r2 * (2.0 * k2 + 3.0 * r2 * k3);
  Eigen::Matrix2d j;
  j(0, 0) = radial + 2.0 * x * x * dradial_dr2 + 2.0 * p1 * y + 6.0 * p2 * x;
  j(0, 1) = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
  j(1, 0) = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
  j(1, 1) = radial + 2.0 * y * y * dradial_dr2 + 6.0 * p1 * y + 2.0 * p2 * x;
  return j;
}

}  // namespace

std::optional<Eigen::Vector2d> Camera::Undistort(const Eigen::Vector2d& distorted,
                                                 const UndistortOptions& options) const {
  if (!HasDistortion()) return distorted;
  // Damped Newton from x_d. Strong barrel lenses have a fold not far beyond
  // the image corners; a full Newton step from x_d can jump past it and then
  // oscillate, so a step is halved until the residual decreases.
  Eigen::Vector2d x = distorted;
  Eigen::Vector2d residual = Distort(x) - distorted;
  double error = residual.squaredNorm();
  const double tolerance2 = options.tolerance * options.tolerance;
  for (int i = 0; i < options.max_iterations && error >= tolerance2; ++i) {
    const Eigen::Matrix2d j = DistortJacobian(dist, x);
    const double det = j.determinant();
    if (!(std::abs(det) > 1e-12)) return std::nullopt;
    const Eigen::Vector2d step = j.inverse() * residual;
    double scale = 1.0;
    Eigen::Vector2d candidate = x - step;
    Eigen::Vector2d candidate_residual = Distort(candidate) - distorted;
    while (!(candidate_residual.squaredNorm() < error) && scale > 1e-6) {
      scale *= 0.5;
      candidate = x - scale * step;
      candidate_residual = Distort(candidate) - distorted;
    }
    if (!(candidate_residual.squaredNorm() < error)) return std::nullopt;  // stuck
    x = candidate;
    residual = candidate_residual;
    error = residual.squaredNorm();
  }
  if (!(error < tolerance2)) return std::nullopt;
  // A root beyond the fold of the polynomial (Jacobian not positive in the
  // radial sense, or mirrored through the centre) is not the point the lens
  // imaged there: no physical preimage.
  const Eigen::Matrix2d j = DistortJacobian(dist, x);
  const double radial_slope = x.squaredNorm() > 0 ? x.dot(j * x) / x.squaredNorm() : 1.0;
  if (j.determinant() > 0 && radial_slope > 0 && x.dot(distorted) >= 0) return x;
  return std::nullopt;
}

Eigen::Vector2d Camera::PixelToNormalized(const Eigen::Vector2d& pixel) const {
  const double y = (pixel.y() - cy()) / fy();
  const double x = (pixel.x() - cx() - skew() * y) / fx();
  return {x, y};
}

bool Camera::ProjectFromCam(const Eigen::Vector3d& point_in_cam,
                            Eigen::Vector2d* pixel) const {
  if (!(point_in_cam.z() > 0)) return false;
  const Eigen::Vector2d normalized = point_in_cam.head<2>() / point_in_cam.z();
  *pixel = NormalizedToPixel(Distort(normalized));
  return true;
}

bool Camera::Project(const Eigen::Vector3d& point_in_world,
                     Eigen::Vector2d* pixel) const {
  return ProjectFromCam(CamFromWorld(point_in_world), pixel);
}

std::optional<Eigen::Vector2d> Camera::PixelToUndistorted(
    const Eigen::Vector2d& pixel, const UndistortOptions& options) const {
  return Undistort(PixelToNormalized(pixel), options);
}

std::optional<Ray> Camera::BackProject(const Eigen::Vector2d& pixel,
                                       const UndistortOptions& options) const {
  const auto undistorted = PixelToUndistorted(pixel, options);
  if (!undistorted) return std::nullopt;
  const Eigen::Vector3d direction_in_cam(undistorted->x(), undistorted->y(), 1.0);
  return Ray{CentreInWorld(), (R.transpose() * direction_in_cam).normalized()};
}

bool Camera::Sees(const Eigen::Vector3d& point_in_world) const {
  Eigen::Vector2d pixel;
  return Project(point_in_world, &pixel) && InImage(pixel);
}

bool Frustum::Contains(const Eigen::Vector3d& p) const {
  for (const auto& plane : planes) {
    if (plane.head<3>().dot(p) + plane.w() < 0) return false;
  }
  return true;
}

Frustum ComputeFrustum(const Camera& camera, double near_m, double far_m) {
  S4D_CHECK(near_m > 0 && far_m > near_m, "frustum needs 0 < near < far, got {} and {}",
            near_m, far_m);
  const double w = camera.width - 0.5, h = camera.height - 0.5;
  // Border corners in image order: top-left, top-right, bottom-right, bottom-left.
  const std::array<Eigen::Vector2d, 4> corners = {
      Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(w, -0.5), Eigen::Vector2d(w, h),
      Eigen::Vector2d(-0.5, h)};
  const Eigen::Vector3d centre = camera.CentreInWorld();
  const Eigen::Vector3d optical_axis = camera.R.row(2).transpose();
  Frustum frustum;
  constexpr int kSamples = 32;
  for (int e = 0; e < 4; ++e) {
    // Rays along this edge, in camera coordinates (undistorted, z = 1).
    std::array<Eigen::Vector3d, kSamples + 1> rays;
    for (int s = 0; s <= kSamples; ++s) {
      const Eigen::Vector2d pixel =
          corners[e] + (corners[(e + 1) % 4] - corners[e]) * (double(s) / kSamples);
      const auto u = camera.PixelToUndistorted(pixel);
      S4D_CHECK(u.has_value(), "camera '{}': image border does not undistort",
                camera.name);
      rays[s] = Eigen::Vector3d(u->x(), u->y(), 1.0);
    }
    // A supporting plane through the centre: among the planes through two
    // sampled edge rays, the one that keeps every sampled ray inside and is
    // closest to the plane through the two corner rays. With barrel
    // distortion that is the corner plane itself; with pincushion it is
    // tilted outward to the bulge.
    const Eigen::Vector3d corner_normal = rays[0].cross(rays[kSamples]).normalized();
    Eigen::Vector3d normal = corner_normal;
    double best = -2.0;
    for (int i = 0; i <= kSamples; ++i) {
      for (int j = i + 1; j <= kSamples; ++j) {
        const Eigen::Vector3d n = rays[i].cross(rays[j]).normalized();
        if (n.dot(corner_normal) <= best) continue;
        bool inside = true;
        for (const auto& ray : rays) {
          if (n.dot(ray.normalized()) < -1e-12) {
            inside = false;
            break;
          }
        }
        if (inside) {
          best = n.dot(corner_normal);
          normal = n;
        }
      }
    }
    const Eigen::Vector3d normal_in_world = camera.R.transpose() * normal;
    frustum.planes[e] << normal_in_world, -normal_in_world.dot(centre);
  }
  frustum.planes[4] << optical_axis, -optical_axis.dot(centre) - near_m;
  frustum.planes[5] << -optical_axis, optical_axis.dot(centre) + far_m;
  return frustum;
}

Eigen::Matrix3d RotationFromAngleAxis(const Eigen::Vector3d& angle_axis) {
  const double angle = angle_axis.norm();
  if (angle < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, angle_axis / angle).toRotationMatrix();
}

Eigen::Vector3d AngleAxisFromRotation(const Eigen::Matrix3d& rotation) {
  const Eigen::AngleAxisd aa(rotation);
  return aa.axis() * aa.angle();
}

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a.transpose() * b).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

Eigen::Matrix3d LookAtRotation(const Eigen::Vector3d& centre,
                               const Eigen::Vector3d& target, const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - centre).normalized();
  Eigen::Vector3d x = z.cross(up);
  if (x.norm() < 1e-9) {
    // Looking along `up` (the top camera): any image x axis will do; take world X.
    x = z.cross(Eigen::Vector3d::UnitY());
  }
  x.normalize();
  // Image y points down: y = z cross x.
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.row(0) = x.transpose();
  r.row(1) = y.transpose();
  r.row(2) = z.transpose();
  return r;
}

Camera DownscaledCamera(const Camera& camera, int factor) {
  S4D_CHECK(factor >= 1, "DownscaledCamera: factor must be >= 1, got {}", factor);
  if (factor == 1) return camera;
  Camera scaled = camera;
  scaled.width = std::max(1, camera.width / factor);
  scaled.height = std::max(1, camera.height / factor);
  const double sx = static_cast<double>(scaled.width) / camera.width;
  const double sy = static_cast<double>(scaled.height) / camera.height;
  scaled.K(0, 0) *= sx;
  scaled.K(0, 1) *= sx;
  scaled.K(1, 1) *= sy;
  scaled.K(0, 2) = sx * (camera.K(0, 2) + 0.5) - 0.5;
  scaled.K(1, 2) = sy * (camera.K(1, 2) + 0.5) - 0.5;
  return scaled;
}

}  // namespace studio4d::core
