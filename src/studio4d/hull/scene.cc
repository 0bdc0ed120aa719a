// Analytic capsule scenes, ring rigs and their rendered silhouettes.
#include "studio4d/hull/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <Eigen/Geometry>

#include "studio4d/core/camera.h"

namespace studio4d::hull {
namespace {

double SegmentDistance(const Eigen::Vector3d& p, const Capsule& c) {
  const Eigen::Vector3d d = c.b - c.a;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - c.a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (p - (c.a + t * d)).norm();
}

// Smallest distance between the ray o + s u (s >= 0, |u| = 1) and the segment
// a + t d (t in [0, 1]): the convex problem clamped one variable at a time,
// as in Ericson, "Real-Time Collision Detection", 5.1.9.
double RaySegmentDistance(const Eigen::Vector3d& o, const Eigen::Vector3d& u,
                          const Capsule& c) {
  const Eigen::Vector3d d = c.b - c.a, r = o - c.a;
  const double a12 = u.dot(d), a22 = d.squaredNorm(), b1 = u.dot(r), b2 = d.dot(r);
  double t = 0;
  const double denom = a22 - a12 * a12;
  if (a22 > 0 && denom > 1e-12) t = std::clamp((b2 - b1 * a12) / denom, 0.0, 1.0);
  double s = std::max(0.0, t * a12 - b1);
  if (a22 > 0) t = std::clamp((b2 + s * a12) / a22, 0.0, 1.0);
  s = std::max(0.0, t * a12 - b1);
  return (r + s * u - t * d).norm();
}

}  // namespace

double CapsuleScene::SignedDistance(const Eigen::Vector3d& p) const {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& c : capsules) best = std::min(best, SegmentDistance(p, c) - c.radius);
  return best;
}

Box CapsuleScene::Bounds() const {
  Box box{Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()),
          Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity())};
  for (const auto& c : capsules) {
    const Eigen::Vector3d r = Eigen::Vector3d::Constant(c.radius);
    box.min = box.min.cwiseMin(c.a.cwiseMin(c.b) - r);
    box.max = box.max.cwiseMax(c.a.cwiseMax(c.b) + r);
  }
  return box;
}

bool CapsuleScene::HitByRay(const Eigen::Vector3d& origin,
                            const Eigen::Vector3d& direction) const {
  for (const auto& c : capsules) {
    if (RaySegmentDistance(origin, direction, c) <= c.radius) return true;
  }
  return false;
}

CapsuleScene HumanLikeScene() {
  CapsuleScene s;
  const auto add = [&](Eigen::Vector3d a, Eigen::Vector3d b, double r) {
    s.capsules.push_back({a, b, r});
  };
  using V = Eigen::Vector3d;
  add(V(0, 0, 1.63), V(0, 0.01, 1.63), 0.10);      // head
  add(V(0, 0, 1.45), V(0, 0, 1.55), 0.05);         // neck
  add(V(0, 0, 1.05), V(0, 0, 1.35), 0.15);         // torso
  add(V(-0.08, 0, 0.95), V(0.08, 0, 0.95), 0.12);  // pelvis
  add(V(-0.19, 0, 1.38), V(0.19, 0, 1.38), 0.06);  // shoulders
  for (double side : {-1.0, 1.0}) {
    add(V(side * 0.22, 0, 1.38), V(side * 0.30, 0.02, 1.10), 0.045);      // upper arm
    add(V(side * 0.30, 0.02, 1.10), V(side * 0.36, 0.10, 0.86), 0.04);    // forearm
    add(V(side * 0.36, 0.10, 0.86), V(side * 0.37, 0.12, 0.80), 0.045);   // hand
    add(V(side * 0.10, 0, 0.88), V(side * 0.11, 0.01, 0.48), 0.07);       // thigh
    add(V(side * 0.11, 0.01, 0.48), V(side * 0.12, -0.02, 0.08), 0.055);  // shin
    add(V(side * 0.12, -0.03, 0.04), V(side * 0.13, 0.12, 0.04), 0.04);   // foot
  }
  return s;
}

core::Rig MakeRingRig(const RingRigOptions& o) {
  core::Rig rig;
  const auto add = [&](const std::string& name, const Eigen::Vector3d& centre) {
    core::Camera cam;
    cam.name = name;
    cam.width = o.width;
    cam.height = o.height_px;
    cam.K << o.focal_px, 0, (o.width - 1) / 2.0, 0, o.focal_px, (o.height_px - 1) / 2.0,
        0, 0, 1;
    cam.dist = {o.k1, o.k2, 0, 0, 0};
    cam.R = core::LookAtRotation(centre, o.target);
    cam.t = -cam.R * centre;
    rig.cameras.push_back(cam);
  };
  for (int i = 0; i < o.ring_cameras; ++i) {
    const double angle = 2 * M_PI * i / o.ring_cameras;
    add(fmt::format("cam{:02d}", i),
        Eigen::Vector3d(o.radius * std::cos(angle), o.radius * std::sin(angle),
                        o.height));
  }
  if (o.top_camera) {
    // Slightly off the vertical so that LookAtRotation's up vector is defined.
    add(fmt::format("cam{:02d}", o.ring_cameras),
        o.target + Eigen::Vector3d(0.01, 0.0, o.top_height - o.target.z()));
  }
  return rig;
}

cv::Mat RenderMask(const core::Camera& camera, const CapsuleScene& scene) {
  cv::Mat mask(camera.height, camera.width, CV_8UC1, cv::Scalar(0));
  // Pixel bounds of the scene: project points on the edges of each capsule's
  // box; a generous pad covers the bending of the edges between samples.
  double u0 = 1e30, v0 = 1e30, u1 = -1e30, v1 = -1e30;
  bool behind = false;
  for (const auto& c : scene.capsules) {
    const Eigen::Vector3d r = Eigen::Vector3d::Constant(c.radius);
    const Eigen::Vector3d lo = c.a.cwiseMin(c.b) - r, hi = c.a.cwiseMax(c.b) + r;
    constexpr int kSteps = 4;
    for (int i = 0; i <= kSteps; ++i) {
      for (int j = 0; j <= kSteps; ++j) {
        for (int k = 0; k <= kSteps; ++k) {
          const Eigen::Vector3d f(double(i) / kSteps, double(j) / kSteps,
                                  double(k) / kSteps);
          const Eigen::Vector3d p = lo + f.cwiseProduct(hi - lo);
          Eigen::Vector2d px;
          if (!camera.Project(p, &px)) {
            behind = true;
            continue;
          }
          u0 = std::min(u0, px.x());
          v0 = std::min(v0, px.y());
          u1 = std::max(u1, px.x());
          v1 = std::max(v1, px.y());
        }
      }
    }
  }
  int x0 = 0, y0 = 0, x1 = camera.width - 1, y1 = camera.height - 1;
  if (!behind) {
    const double pad = 4 + 0.05 * std::max(u1 - u0, v1 - v0);
    x0 = std::max(x0, static_cast<int>(std::floor(u0 - pad)));
    y0 = std::max(y0, static_cast<int>(std::floor(v0 - pad)));
    x1 = std::min(x1, static_cast<int>(std::ceil(u1 + pad)));
    y1 = std::min(y1, static_cast<int>(std::ceil(v1 + pad)));
  }
  const Eigen::Vector3d centre = camera.CentreInWorld();
  for (int y = y0; y <= y1; ++y) {
    uint8_t* row = mask.ptr<uint8_t>(y);
    for (int x = x0; x <= x1; ++x) {
      const auto ray = camera.BackProject(Eigen::Vector2d(x, y));
      if (ray && scene.HitByRay(centre, ray->direction)) row[x] = 255;
    }
  }
  return mask;
}

std::vector<cv::Mat> RenderMasks(const core::Rig& rig, const CapsuleScene& scene) {
  std::vector<cv::Mat> masks;
  for (const auto& camera : rig.cameras) masks.push_back(RenderMask(camera, scene));
  return masks;
}

}  // namespace studio4d::hull
