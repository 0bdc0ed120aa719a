// The synthetic actor: an articulated humanoid about 1.75 m tall, built as a
// smooth union of 16 body parts (rounded boxes and capsules, exact signed
// distance fields) posed on a skeleton, so that the surface is smooth at the
// joints, crack-free, and — extracted with marching cubes — a closed
// 2-manifold by construction. Clothes are procedural colours in each part's
// own frame, so stripes move with the body.
//
// Motions (all periodic in time, deterministic):
//  - walk:  walking on a circle of 0.8 m radius with leg and arm swing;
//  - dance: arms raised over the head, hands meeting, turns, knee bends;
//  - touch: hands on the hips and clasped in front (limbs touching the body
//           and each other: the topology changes);
//  - mixed: walk, dance and touch strung together with smooth transitions.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "studio4d/mesh/mesh.h"

namespace studio4d::synth {

enum class Motion { kWalk, kDance, kTouch, kMixed };
// Parses "walk", "dance", "touch", "mixed"; InputError otherwise.
Motion ParseMotion(const std::string& name);
const char* MotionName(Motion motion);

// The body parts; their order is the part id stored with mesh vertices.
enum class Part {
  kPelvis,
  kAbdomen,
  kChest,
  kNeck,
  kHead,
  kUpperArmL,
  kForearmL,
  kHandL,
  kUpperArmR,
  kForearmR,
  kHandR,
  kThighL,
  kShinL,
  kFootL,
  kThighR,
  kShinR,
  kFootR,
  kCount
};
inline constexpr int kNumParts = static_cast<int>(Part::kCount);

// One posed part: its shape in its own frame and the frame's pose.
struct PosedPart {
  Part part;
  Eigen::Isometry3d world_from_part;
  // Shape in the part frame: a capsule along z from 0 to `length` with
  // `radius` (box_half zero), or a box of half-size box_half with rounding
  // `radius`, centred at (0, 0, length / 2).
  double length = 0;
  double radius = 0;
  Eigen::Vector3d box_half = Eigen::Vector3d::Zero();
  double Sdf(const Eigen::Vector3d& point_in_world) const;
};

struct ActorOptions {
  // Radius of the smooth union at the joints (m). Default 0.025.
  double blend_m = 0.025;
  // Marching-cubes grid step of the truth surface (m). Default 0.01.
  double mesh_voxel_m = 0.01;
  void Check() const;
};

// The actor at time `time_s` of a motion: posed parts and its surface.
class Actor {
 public:
  Actor(Motion motion, double time_s, const ActorOptions& options = {});

  const std::vector<PosedPart>& parts() const { return parts_; }
  // Smooth-union signed distance (m): negative inside.
  double Sdf(const Eigen::Vector3d& point_in_world) const;
  // Index into parts() of the part nearest to the point.
  int NearestPart(const Eigen::Vector3d& point_in_world) const;
  // Albedo (linear RGB in [0, 1]) of the clothes or skin at a surface point.
  Eigen::Vector3f Albedo(const Eigen::Vector3d& point_in_world) const;
  // Axis-aligned bounds of the actor, padded by `pad` metres.
  Eigen::AlignedBox3d Bounds(double pad = 0.0) const;

  // Closed, 2-manifold surface (world frame) with per-vertex albedo in
  // mesh.colors and normals.
  mesh::Mesh BuildMesh() const;

 private:
  ActorOptions options_;
  std::vector<PosedPart> parts_;
};

}  // namespace studio4d::synth
