// The synthetic actor: skeleton, motions, signed distance field, surface.
#include "studio4d/synth/actor.h"

#include <algorithm>
#include <cmath>

#include "studio4d/core/error.h"
#include "studio4d/mesh/marching_cubes.h"

namespace studio4d::synth {

namespace {

using Eigen::Isometry3d;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
double Deg(double degrees) { return degrees * kPi / 180.0; }

// Joint angles of one part relative to its parent (radians): twist about the
// bone (z), flexion about y (forward swing for limbs pointing down), and
// abduction about x (outward for the left side).
struct JointAngles {
  double twist = 0, flex = 0, abduct = 0;
};

struct Pose {
  Vector3d root = Vector3d::Zero();  // on the floor
  double yaw = 0;                    // facing direction (radians from +x)
  double pelvis_drop = 0;            // knee-bend lowering of the pelvis (m)
  std::array<JointAngles, kNumParts> joints{};
};

JointAngles& J(Pose& pose, Part part) { return pose.joints[static_cast<int>(part)]; }

Pose WalkPose(double t) {
  Pose pose;
  const double period = 1.1, phase = 2 * kPi * t / period;
  const double radius = 0.8, speed = 0.9;
  const double alpha = speed * t / radius;
  pose.root = Vector3d(radius * std::cos(alpha), radius * std::sin(alpha), 0);
  pose.yaw = alpha + kPi / 2;  // tangent, walking counter-clockwise
  pose.pelvis_drop = 0.015 * (1 - std::cos(2 * phase));
  const double s = std::sin(phase);
  J(pose, Part::kThighL).flex = Deg(25) * s;
  J(pose, Part::kThighR).flex = -Deg(25) * s;
  // The knee bends most while its leg swings forward.
  J(pose, Part::kShinL).flex = -Deg(8) - Deg(40) * std::max(0.0, std::cos(phase - 0.6));
  J(pose, Part::kShinR).flex = -Deg(8) - Deg(40) * std::max(0.0, -std::cos(phase - 0.6));
  // Feet stay near level: the ankle undoes the hip and knee.
  for (Part side : {Part::kThighL, Part::kThighR}) {
    const Part shin = side == Part::kThighL ? Part::kShinL : Part::kShinR;
    const Part foot = side == Part::kThighL ? Part::kFootL : Part::kFootR;
    J(pose, foot).flex = -(J(pose, side).flex + J(pose, shin).flex) + Deg(6) * s;
  }
  J(pose, Part::kUpperArmL).flex = -Deg(22) * s;
  J(pose, Part::kUpperArmR).flex = Deg(22) * s;
  J(pose, Part::kUpperArmL).abduct = Deg(9);
  J(pose, Part::kUpperArmR).abduct = Deg(9);
  J(pose, Part::kForearmL).flex = Deg(20) + Deg(12) * std::max(0.0, -s);
  J(pose, Part::kForearmR).flex = Deg(20) + Deg(12) * std::max(0.0, s);
  J(pose, Part::kChest).twist = Deg(6) * s;
  J(pose, Part::kAbdomen).flex = Deg(3);
  return pose;
}

Pose DancePose(double t) {
  Pose pose;
  const double period = 2.4, phase = 2 * kPi * t / period;
  pose.root = Vector3d(0.15 * std::sin(0.5 * phase), 0.1 * std::cos(0.5 * phase), 0);
  pose.yaw = 0.9 * t;                                   // turning
  const double bend = 0.5 - 0.5 * std::cos(2 * phase);  // 0..1, twice a period
  pose.pelvis_drop = 0.07 * bend;
  for (Part thigh : {Part::kThighL, Part::kThighR}) J(pose, thigh).flex = Deg(22) * bend;
  for (Part shin : {Part::kShinL, Part::kShinR}) J(pose, shin).flex = -Deg(42) * bend;
  for (Part foot : {Part::kFootL, Part::kFootR}) J(pose, foot).flex = Deg(20) * bend;
  J(pose, Part::kThighL).abduct = Deg(6);
  J(pose, Part::kThighR).abduct = Deg(6);
  // Arms sweep from shoulder height to over the head, where the hands meet
  // (abduction past 180 degrees crosses the arms inwards; ~193 closes them).
  const double raise = 0.5 - 0.5 * std::cos(phase);  // 0..1
  const double abduct = Deg(80) + Deg(118) * raise;
  J(pose, Part::kUpperArmL).abduct = abduct;
  J(pose, Part::kUpperArmR).abduct = abduct;
  J(pose, Part::kForearmL).abduct = Deg(10) * raise;
  J(pose, Part::kForearmR).abduct = Deg(10) * raise;
  J(pose, Part::kForearmL).flex = Deg(12);
  J(pose, Part::kForearmR).flex = Deg(12);
  J(pose, Part::kHead).flex = -Deg(10) * raise;
  J(pose, Part::kChest).twist = Deg(10) * std::sin(phase);
  return pose;
}

Pose TouchPose(double t) {
  Pose pose;
  const double period = 3.0, phase = 2 * kPi * t / period;
  pose.root = Vector3d(-0.3, 0.2, 0);
  pose.yaw = 0.3 * std::sin(0.5 * phase);
  // Alternates between hands on the hips (forearms touch the pelvis) and
  // hands clasped in front of the belly (the arms close a loop: genus 1).
  const double w = 0.5 - 0.5 * std::cos(phase);  // 0: on hips, 1: clasped
  for (Part upper : {Part::kUpperArmL, Part::kUpperArmR}) {
    J(pose, upper).abduct = Deg(40) * (1 - w) + Deg(-8) * w;
    J(pose, upper).flex = Deg(35) * w;
  }
  for (Part fore : {Part::kForearmL, Part::kForearmR}) {
    // On the hips the forearm folds inwards in the body's frontal plane; in
    // front it folds forwards and inwards until the hands meet.
    J(pose, fore).abduct = Deg(-95) * (1 - w) + Deg(-35) * w;
    J(pose, fore).flex = Deg(70) * w;
  }
  J(pose, Part::kAbdomen).flex = Deg(5) * w;
  J(pose, Part::kHead).twist = Deg(20) * std::sin(phase);
  J(pose, Part::kThighL).flex = Deg(5);
  J(pose, Part::kShinL).flex = -Deg(10);
  return pose;
}

double Smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

Pose Blend(const Pose& a, const Pose& b, double w) {
  Pose p;
  p.root = a.root + w * (b.root - a.root);
  const double dyaw = std::remainder(b.yaw - a.yaw, 2 * kPi);
  p.yaw = a.yaw + w * dyaw;
  p.pelvis_drop = a.pelvis_drop + w * (b.pelvis_drop - a.pelvis_drop);
  for (int i = 0; i < kNumParts; ++i) {
    p.joints[i].twist = a.joints[i].twist + w * (b.joints[i].twist - a.joints[i].twist);
    p.joints[i].flex = a.joints[i].flex + w * (b.joints[i].flex - a.joints[i].flex);
    p.joints[i].abduct =
        a.joints[i].abduct + w * (b.joints[i].abduct - a.joints[i].abduct);
  }
  return p;
}

Pose MotionPose(Motion motion, double t) {
  switch (motion) {
    case Motion::kWalk:
      return WalkPose(t);
    case Motion::kDance:
      return DancePose(t);
    case Motion::kTouch:
      return TouchPose(t);
    case Motion::kMixed: {
      // 10 s cycle: walk 0-4 s, dance 4-7.5 s, touch 7.5-10 s; 0.8 s blends.
      const double cycle = std::fmod(t, 10.0);
      const double blend = 0.8;
      if (cycle < 4.0) {
        return Blend(TouchPose(t), WalkPose(t), Smoothstep((cycle + blend) / blend));
      }
      if (cycle < 7.5)
        return Blend(WalkPose(t), DancePose(t), Smoothstep((cycle - 4.0) / blend));
      return Blend(DancePose(t), TouchPose(t), Smoothstep((cycle - 7.5) / blend));
    }
  }
  return WalkPose(t);
}

Eigen::Matrix3d JointRotation(const JointAngles& a) {
  return (Eigen::AngleAxisd(a.twist, Vector3d::UnitZ()) *
          Eigen::AngleAxisd(a.flex, Vector3d::UnitY()) *
          Eigen::AngleAxisd(a.abduct, Vector3d::UnitX()))
      .toRotationMatrix();
}

// Rest skeleton: parent, joint offset in the parent frame, rest rotation, and
// the part's shape. Bones point along their frame's z axis.
struct BoneSpec {
  Part part;
  int parent;  // index into the spec table, -1 for the root
  Vector3d offset;
  Eigen::Matrix3d rest;
  double length, radius;
  Vector3d box_half;  // zero for capsules
  Vector3d shape_offset;
  bool mirror;  // right side: abduction and twist mirrored
};

const std::vector<BoneSpec>& Skeleton() {
  static const std::vector<BoneSpec> bones = [] {
    const Eigen::Matrix3d up = Eigen::Matrix3d::Identity();
    // Pointing down, x still forward: a half turn about x.
    const Eigen::Matrix3d down =
        Eigen::AngleAxisd(kPi, Vector3d::UnitX()).toRotationMatrix();
    // From a downward shin to a forward foot: a quarter turn about y.
    const Eigen::Matrix3d forward =
        Eigen::AngleAxisd(kPi / 2, Vector3d::UnitY()).toRotationMatrix();
    const Vector3d zero = Vector3d::Zero();
    std::vector<BoneSpec> b;
    auto add = [&](Part part, int parent, Vector3d offset, Eigen::Matrix3d rest,
                   double length, double radius, Vector3d box_half, Vector3d shape_offset,
                   bool mirror) {
      b.push_back(
          {part, parent, offset, rest, length, radius, box_half, shape_offset, mirror});
      return static_cast<int>(b.size()) - 1;
    };
    const int pelvis = add(Part::kPelvis, -1, Vector3d(0, 0, 0.86), up, 0.20, 0.06,
                           Vector3d(0.05, 0.11, 0.04), zero, false);
    const int abdomen = add(Part::kAbdomen, pelvis, Vector3d(0, 0, 0.17), up, 0.20, 0.07,
                            Vector3d(0.03, 0.075, 0.03), zero, false);
    const int chest = add(Part::kChest, abdomen, Vector3d(0, 0, 0.18), up, 0.28, 0.08,
                          Vector3d(0.035, 0.095, 0.06), zero, false);
    const int neck =
        add(Part::kNeck, chest, Vector3d(0, 0, 0.27), up, 0.08, 0.055, zero, zero, false);
    add(Part::kHead, neck, Vector3d(0, 0, 0.07), up, 0.23, 0.075,
        Vector3d(0.025, 0.01, 0.04), Vector3d(0.01, 0, 0), false);
    for (int side = 0; side < 2; ++side) {
      const double y = side == 0 ? 1 : -1;
      const bool mirror = side == 1;
      const int upper =
          add(side == 0 ? Part::kUpperArmL : Part::kUpperArmR, chest,
              Vector3d(0, 0.2 * y, 0.22), down, 0.28, 0.048, zero, zero, mirror);
      const int fore =
          add(side == 0 ? Part::kForearmL : Part::kForearmR, upper, Vector3d(0, 0, 0.28),
              Eigen::Matrix3d::Identity(), 0.25, 0.04, zero, zero, mirror);
      add(side == 0 ? Part::kHandL : Part::kHandR, fore, Vector3d(0, 0, 0.25),
          Eigen::Matrix3d::Identity(), 0.17, 0.02, Vector3d(0.025, 0.0, 0.065), zero,
          mirror);
    }
    for (int side = 0; side < 2; ++side) {
      const double y = side == 0 ? 1 : -1;
      const bool mirror = side == 1;
      const int thigh =
          add(side == 0 ? Part::kThighL : Part::kThighR, pelvis,
              Vector3d(0, 0.095 * y, 0.07), down, 0.42, 0.075, zero, zero, mirror);
      const int shin =
          add(side == 0 ? Part::kShinL : Part::kShinR, thigh, Vector3d(0, 0, 0.42),
              Eigen::Matrix3d::Identity(), 0.41, 0.055, zero, zero, mirror);
      add(side == 0 ? Part::kFootL : Part::kFootR, shin, Vector3d(0, 0, 0.41), forward,
          0.26, 0.035, Vector3d(0.015, 0.01, 0.095), Vector3d(-0.045, 0, -0.04), mirror);
    }
    return b;
  }();
  return bones;
}

double SmoothMin(double a, double b, double k) {
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}

Eigen::Vector3f Rgb(double r, double g, double b) {
  return Eigen::Vector3f(float(r), float(g), float(b));
}

}  // namespace

Motion ParseMotion(const std::string& name) {
  if (name == "walk") return Motion::kWalk;
  if (name == "dance") return Motion::kDance;
  if (name == "touch") return Motion::kTouch;
  if (name == "mixed") return Motion::kMixed;
  ThrowInputError("unknown motion '{}'; use walk, dance, touch or mixed", name);
}

const char* MotionName(Motion motion) {
  switch (motion) {
    case Motion::kWalk:
      return "walk";
    case Motion::kDance:
      return "dance";
    case Motion::kTouch:
      return "touch";
    case Motion::kMixed:
      return "mixed";
  }
  return "?";
}

void ActorOptions::Check() const {
  S4D_CHECK(blend_m > 0 && blend_m < 0.2, "ActorOptions::blend_m must be in (0, 0.2) m");
  S4D_CHECK(mesh_voxel_m >= 0.002 && mesh_voxel_m <= 0.05,
            "ActorOptions::mesh_voxel_m must be in [0.002, 0.05] m, got {}",
            mesh_voxel_m);
}

double PosedPart::Sdf(const Vector3d& point_in_world) const {
  const Vector3d p = world_from_part.inverse() * point_in_world;
  if (box_half.isZero()) {
    const double z = std::clamp(p.z(), 0.0, length);
    return (p - Vector3d(0, 0, z)).norm() - radius;
  }
  const Vector3d q = (p - Vector3d(0, 0, length / 2)).cwiseAbs() - box_half;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0) - radius;
}

Actor::Actor(Motion motion, double time_s, const ActorOptions& options)
    : options_(options) {
  options.Check();
  const Pose pose = MotionPose(motion, time_s);
  const auto& bones = Skeleton();
  std::vector<Isometry3d> world_from_bone(bones.size());
  Isometry3d world_from_root = Isometry3d::Identity();
  world_from_root.translate(pose.root - Vector3d(0, 0, pose.pelvis_drop));
  world_from_root.rotate(Eigen::AngleAxisd(pose.yaw, Vector3d::UnitZ()));
  for (size_t i = 0; i < bones.size(); ++i) {
    const BoneSpec& bone = bones[i];
    JointAngles angles = pose.joints[static_cast<int>(bone.part)];
    if (bone.mirror) {
      // Right limbs point down with y flipped: mirror abduction and twist so
      // that the same angles mean the same movement on both sides.
      angles.abduct = -angles.abduct;
      angles.twist = -angles.twist;
    }
    Isometry3d local = Isometry3d::Identity();
    local.translate(bone.offset);
    local.rotate(bone.rest * JointRotation(angles));
    world_from_bone[i] =
        (bone.parent < 0 ? world_from_root : world_from_bone[bone.parent]) * local;
    PosedPart part;
    part.part = bone.part;
    part.world_from_part = world_from_bone[i];
    part.world_from_part.translate(bone.shape_offset);
    part.length = bone.length;
    part.radius = bone.radius;
    part.box_half = bone.box_half;
    parts_.push_back(part);
  }
  // Ground contact: lower (or raise) the whole body so that the lower foot
  // rests on the floor, whatever the legs do.
  double lowest = 1e30;
  for (const PosedPart& part : parts_) {
    if (part.part != Part::kFootL && part.part != Part::kFootR) continue;
    // A rounded box is its inner box grown by a sphere: its lowest point is
    // the lowest inner corner minus the radius.
    const Vector3d& b = part.box_half;
    for (int k = 0; k < 8; ++k) {
      const Vector3d corner(k & 1 ? b.x() : -b.x(), k & 2 ? b.y() : -b.y(),
                            part.length / 2 + (k & 4 ? b.z() : -b.z()));
      lowest = std::min(lowest, (part.world_from_part * corner).z() - part.radius);
    }
  }
  const Vector3d lift(0, 0, 0.004 - lowest);
  for (PosedPart& part : parts_) part.world_from_part.pretranslate(lift);
}

double Actor::Sdf(const Vector3d& p) const {
  double d = parts_[0].Sdf(p);
  for (size_t i = 1; i < parts_.size(); ++i)
    d = SmoothMin(d, parts_[i].Sdf(p), options_.blend_m);
  return d;
}

int Actor::NearestPart(const Vector3d& p) const {
  int best = 0;
  double best_d = parts_[0].Sdf(p);
  for (size_t i = 1; i < parts_.size(); ++i) {
    const double d = parts_[i].Sdf(p);
    if (d < best_d) {
      best_d = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

Eigen::Vector3f Actor::Albedo(const Vector3d& point_in_world) const {
  const PosedPart& part = parts_[NearestPart(point_in_world)];
  const Vector3d p = part.world_from_part.inverse() * point_in_world;
  const Eigen::Vector3f skin = Rgb(0.80, 0.57, 0.45);
  const Eigen::Vector3f shirt = Rgb(0.86, 0.42, 0.10);
  const Eigen::Vector3f stripe = Rgb(0.10, 0.16, 0.48);
  // Dark green: the hue of the studio's background, far darker.
  const Eigen::Vector3f trousers = Rgb(0.05, 0.17, 0.07);
  auto striped = [&](double along) {
    return std::fmod(along + 10.0, 0.07) < 0.03 ? stripe : shirt;
  };
  switch (part.part) {
    case Part::kHead:
      // Hair on the top and the back of the head.
      if (p.z() > 0.16 || (p.x() < -0.03 && p.z() > 0.07)) return Rgb(0.14, 0.08, 0.05);
      return skin;
    case Part::kNeck:
    case Part::kForearmL:
    case Part::kForearmR:
    case Part::kHandL:
    case Part::kHandR:
      return skin;
    case Part::kChest:
      // A round white print on the chest front.
      if (p.x() > 0.06 && Eigen::Vector2d(p.y(), p.z() - 0.16).norm() < 0.06) {
        return Rgb(0.93, 0.92, 0.88);
      }
      return striped(0.20 + p.z());
    case Part::kAbdomen:
      return striped(p.z());
    case Part::kUpperArmL:
    case Part::kUpperArmR:
      return p.z() < 0.16 ? striped(-p.z()) : skin;  // short sleeves
    case Part::kPelvis:
      if (p.z() > 0.15) return Rgb(0.25, 0.13, 0.06);  // belt
      return trousers;
    case Part::kThighL:
    case Part::kThighR:
    case Part::kShinL:
    case Part::kShinR:
      return trousers;
    case Part::kFootL:
    case Part::kFootR:
      return p.x() < -0.02 ? Rgb(0.85, 0.85, 0.82)
                           : Rgb(0.07, 0.07, 0.08);  // sole / shoe
    case Part::kCount:
      break;
  }
  return skin;
}

Eigen::AlignedBox3d Actor::Bounds(double pad) const {
  Vector3d lo = Vector3d::Constant(1e30), hi = Vector3d::Constant(-1e30);
  for (const PosedPart& part : parts_) {
    const double r = part.radius + part.box_half.norm();
    for (double z : {0.0, part.length}) {
      const Vector3d c = part.world_from_part * Vector3d(0, 0, z);
      lo = lo.cwiseMin(c - Vector3d::Constant(r));
      hi = hi.cwiseMax(c + Vector3d::Constant(r));
    }
  }
  const Vector3d margin = Vector3d::Constant(pad + options_.blend_m);
  return Eigen::AlignedBox3d(lo - margin, hi + margin);
}

mesh::Mesh Actor::BuildMesh() const {
  const double h = options_.mesh_voxel_m;
  const Eigen::AlignedBox3d box = Bounds(2 * h);
  mesh::ScalarVolume volume;
  volume.origin = box.min();
  volume.voxel = h;
  for (int k = 0; k < 3; ++k) volume.dims[k] = int(std::ceil(box.sizes()[k] / h)) + 1;
  volume.values.assign(size_t(volume.dims.prod()), 0.0f);
  // Narrow band: the field is 1-Lipschitz (exact part SDFs, min and the
  // polynomial smooth min keep that), so a block whose centre is farther from
  // the surface than its half diagonal has no crossing and takes one value.
  constexpr int kBlock = 8;
  const double half_diagonal = std::sqrt(3.0) * 0.5 * kBlock * h;
  const Eigen::Vector3i dims = volume.dims;
  std::vector<double> part_distance(parts_.size());
  std::vector<int> relevant;
  relevant.reserve(parts_.size());
  for (int bk = 0; bk < dims.z(); bk += kBlock) {
    for (int bj = 0; bj < dims.y(); bj += kBlock) {
      for (int bi = 0; bi < dims.x(); bi += kBlock) {
        const Eigen::Vector3i hi(std::min(bi + kBlock, dims.x()),
                                 std::min(bj + kBlock, dims.y()),
                                 std::min(bk + kBlock, dims.z()));
        const Vector3d centre =
            volume.origin +
            h * 0.5 *
                (Vector3d(bi, bj, bk) + (hi - Eigen::Vector3i::Ones()).cast<double>());
        // Per-part distances at the centre; within the block each changes by
        // at most the half diagonal, and the smooth union only blends parts
        // within blend_m of each other (a blend lowers by at most blend_m / 4),
        // so parts beyond the margin below leave the field unchanged here.
        double nearest = 1e30;
        for (size_t p = 0; p < parts_.size(); ++p) {
          part_distance[p] = parts_[p].Sdf(centre);
          nearest = std::min(nearest, part_distance[p]);
        }
        relevant.clear();
        for (size_t p = 0; p < parts_.size(); ++p) {
          if (part_distance[p] <= nearest + 2 * half_diagonal + 2 * options_.blend_m) {
            relevant.push_back(static_cast<int>(p));
          }
        }
        auto field = [&](const Vector3d& q) {
          double d = parts_[relevant[0]].Sdf(q);
          for (size_t r = 1; r < relevant.size(); ++r) {
            d = SmoothMin(d, parts_[relevant[r]].Sdf(q), options_.blend_m);
          }
          return d;
        };
        const double d = field(centre);
        const bool far = std::abs(d) > half_diagonal + h;
        for (int k = bk; k < hi.z(); ++k) {
          for (int j = bj; j < hi.y(); ++j) {
            for (int i = bi; i < hi.x(); ++i) {
              const size_t index = (size_t(k) * dims.y() + j) * dims.x() + i;
              volume.values[index] =
                  far ? float(d) : float(field(volume.origin + h * Vector3d(i, j, k)));
            }
          }
        }
      }
    }
  }
  mesh::MarchingCubesOptions mc;
  mc.compute_normals = false;
  mesh::Mesh surface = mesh::MarchingCubes(volume, mc);
  // Normals from the field's gradient (smoother than face normals), albedo
  // from the clothes.
  surface.normals.resize(surface.positions.size());
  surface.colors.resize(surface.positions.size());
  const double e = 0.25 * h;
  for (int v = 0; v < surface.num_vertices(); ++v) {
    const Vector3d p = surface.positions[v].cast<double>();
    Vector3d g(Sdf(p + Vector3d(e, 0, 0)) - Sdf(p - Vector3d(e, 0, 0)),
               Sdf(p + Vector3d(0, e, 0)) - Sdf(p - Vector3d(0, e, 0)),
               Sdf(p + Vector3d(0, 0, e)) - Sdf(p - Vector3d(0, 0, e)));
    if (g.norm() < 1e-12) g = Vector3d::UnitZ();
    surface.normals[v] = g.normalized().cast<float>();
    surface.colors[v] = Albedo(p);
  }
  return surface;
}

}  // namespace studio4d::synth
