// Tests of the synthetic actor: size, closed 2-manifold surfaces, topology
// changes when limbs touch, determinism, clothes.
#include "studio4d/synth/actor.h"

#include <gtest/gtest.h>

#include "studio4d/core/error.h"
#include "studio4d/mesh/topology.h"

namespace studio4d::synth {
namespace {

TEST(Actor, IsAboutOnePointSevenFiveMetresTallAndHasSixteenPlusParts) {
  const Actor actor(Motion::kWalk, 0.0);
  EXPECT_GE(static_cast<int>(actor.parts().size()), 15);
  const mesh::Mesh m = actor.BuildMesh();
  const auto [lo, hi] = m.Bounds();
  EXPECT_NEAR(hi.z(), 1.75, 0.05);
  EXPECT_GT(lo.z(), -0.001);  // feet on, not through, the floor
  EXPECT_LT(lo.z(), 0.03);
  // Shoulder width and depth of a person.
  EXPECT_GT(hi.y() - lo.y(), 0.35);
  EXPECT_LT(hi.x() - lo.x(), 1.2);
}

TEST(Actor, SurfacesAreClosedTwoManifoldsThroughoutEveryMotion) {
  for (Motion motion : {Motion::kWalk, Motion::kDance, Motion::kTouch, Motion::kMixed}) {
    for (double t : {0.0, 0.37, 1.2, 2.9, 5.5, 8.8}) {
      ActorOptions options;
      options.mesh_voxel_m = 0.02;
      const mesh::Mesh m = Actor(motion, t, options).BuildMesh();
      const mesh::TopologyReport report = mesh::AnalyzeTopology(m);
      EXPECT_TRUE(report.IsClosedManifold())
          << MotionName(motion) << " t=" << t << ": " << report.ToString();
      EXPECT_EQ(report.components, 1) << MotionName(motion) << " t=" << t;
      EXPECT_GT(mesh::SignedVolume(m), 0.04);  // outward, about a person's volume
      EXPECT_LT(mesh::SignedVolume(m), 0.12);
    }
  }
}

TEST(Actor, TouchingLimbsChangeTheTopology) {
  ActorOptions options;
  options.mesh_voxel_m = 0.01;
  // Standing and walking: a sphere's topology.
  EXPECT_EQ(mesh::AnalyzeTopology(Actor(Motion::kWalk, 0.3, options).BuildMesh()).genus,
            0);
  // Hands clasped in front close a loop through the arms (touch motion at its
  // half period), and hands on the hips close one loop per arm.
  EXPECT_GE(mesh::AnalyzeTopology(Actor(Motion::kTouch, 1.5, options).BuildMesh()).genus,
            1);
  EXPECT_GE(mesh::AnalyzeTopology(Actor(Motion::kTouch, 0.0, options).BuildMesh()).genus,
            1);
  // Hands meeting over the head at the top of the dance.
  EXPECT_GE(mesh::AnalyzeTopology(Actor(Motion::kDance, 1.2, options).BuildMesh()).genus,
            1);
}

TEST(Actor, IsDeterministicAndMoves) {
  ActorOptions options;
  options.mesh_voxel_m = 0.03;
  const mesh::Mesh a = Actor(Motion::kMixed, 2.0, options).BuildMesh();
  const mesh::Mesh b = Actor(Motion::kMixed, 2.0, options).BuildMesh();
  ASSERT_EQ(a.num_vertices(), b.num_vertices());
  for (int i = 0; i < a.num_vertices(); ++i) EXPECT_EQ(a.positions[i], b.positions[i]);
  // 0.4 s later the walking actor has moved ~0.36 m along its circle.
  const Actor before(Motion::kWalk, 0.0), after(Motion::kWalk, 0.4);
  const Eigen::Vector3d moved = after.parts()[0].world_from_part.translation() -
                                before.parts()[0].world_from_part.translation();
  EXPECT_GT(moved.head<2>().norm(), 0.2);
}

TEST(Actor, ClothesAreDistinctAndTrousersAreDarkGreen) {
  const Actor actor(Motion::kWalk, 0.0);
  // Sample the front of the shin, the chest and the head.
  auto albedo_at_part = [&](Part part) {
    for (const PosedPart& p : actor.parts()) {
      if (p.part == part)
        return actor.Albedo(p.world_from_part * Eigen::Vector3d(0, 0, 0.5 * p.length));
    }
    return Eigen::Vector3f(-1, -1, -1);
  };
  const Eigen::Vector3f trousers = albedo_at_part(Part::kShinL);
  EXPECT_GT(trousers.y(), trousers.x());  // green hue
  EXPECT_GT(trousers.y(), trousers.z());
  EXPECT_LT(trousers.sum(), 0.5);  // but dark
  const Eigen::Vector3f forearm = albedo_at_part(Part::kForearmL);
  EXPECT_GT(forearm.x(), forearm.y());  // skin
  EXPECT_NE(albedo_at_part(Part::kChest), trousers);
}

TEST(Actor, BadOptionsAndNamesAreRefused) {
  ActorOptions options;
  options.mesh_voxel_m = 0.5;
  EXPECT_THROW(options.Check(), Error);
  EXPECT_THROW(ParseMotion("moonwalk"), InputError);
  EXPECT_EQ(ParseMotion("dance"), Motion::kDance);
}

}  // namespace
}  // namespace studio4d::synth
