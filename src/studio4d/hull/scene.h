// Analytic scenes for the visual-hull tests and benchmarks, with exact
// answers: unions of capsules (spheres are capsules of zero length) whose
// silhouettes are rendered by casting each pixel's ray through the lens model,
// and studio-like camera rings made with core::LookAtRotation.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "studio4d/core/rig.h"
#include "studio4d/hull/visual_hull.h"

namespace studio4d::hull {

// The points within `radius` of the segment [a, b].
struct Capsule {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double radius = 0.1;
};

struct CapsuleScene {
  std::vector<Capsule> capsules;
  // Signed distance to the union's surface (negative inside).
  double SignedDistance(const Eigen::Vector3d& p) const;
  bool Contains(const Eigen::Vector3d& p) const { return SignedDistance(p) < 0; }
  Box Bounds() const;
  // Whether the ray origin + s * direction (s > 0) meets the union.
  bool HitByRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const;
};

// A person-sized union of capsules standing on the floor at the origin (about
// 1.75 m tall, arms slightly away from the body): head, neck, torso, pelvis,
// upper and lower arms and legs, feet.
CapsuleScene HumanLikeScene();

struct RingRigOptions {
  int ring_cameras = 12;    // on a horizontal circle around the target
  bool top_camera = true;   // one more above the target looking down
  double radius = 2.5;      // metres (the reference studio: ~5 m diameter)
  double height = 2.0;      // ring height (metres)
  double top_height = 3.2;  // top camera height (metres)
  Eigen::Vector3d target = Eigen::Vector3d(0, 0, 0.9);
  int width = 1624;
  int height_px = 1236;
  double focal_px = 1050;        // about 75 degrees horizontally at 1624 px
  double k1 = -0.12, k2 = 0.03;  // a mild wide-angle barrel
};
core::Rig MakeRingRig(const RingRigOptions& options);

// The silhouette of `scene` in `camera` (CV_8U, 255 inside): each pixel's ray,
// undistorted through the lens model, tested against every capsule. Only the
// pixels inside the projected bounds of the scene are cast.
cv::Mat RenderMask(const core::Camera& camera, const CapsuleScene& scene);
std::vector<cv::Mat> RenderMasks(const core::Rig& rig, const CapsuleScene& scene);

}  // namespace studio4d::hull
