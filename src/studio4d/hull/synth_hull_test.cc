// The visual hull on the synthetic studio (synth/studio.h), small preset: 13
// cameras at 406x309 with real lens distortion, the articulated actor's truth
// masks. Bars of the issue: every frame's mesh is watertight, and the mean
// Chamfer distance to the exact visual hull of the truth masks is below 0.25
// voxel. The distance to the true actor surface is reported (the hull is
// larger where the actor is concave) and bounded loosely.
#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

#include "studio4d/hull/hull_test_util.h"
#include "studio4d/hull/visual_hull.h"
#include "studio4d/mesh/topology.h"
#include "studio4d/synth/studio.h"

namespace studio4d::hull {
namespace {

TEST(SynthHullTest, SmallPresetMeetsTheBars) {
  synth::SynthOptions so;
  so.preset = synth::Preset::kSmall;
  so.frames = 3;
  so.calibration_frames = 1;
  so.background_frames = 1;
  const synth::SyntheticStudio studio(so);
  for (int frame = 0; frame < so.frames; ++frame) {
    const synth::FrameImages images = studio.RenderFrame(frame);
    for (double voxel : {0.02, 0.01}) {
      HullOptions options;
      options.voxel_size = voxel;
      VisualHull hull(studio.rig(), options);
      const HullResult r = hull.Compute(images.masks);
      const mesh::TopologyReport topo = mesh::AnalyzeTopology(r.mesh);
      ASSERT_TRUE(topo.IsClosedManifold())
          << "frame " << frame << ": " << topo.ToString();
      ASSERT_GT(mesh::SignedVolume(r.mesh), 0);
      ASSERT_FALSE(r.summary.empty);
      // The measurements are slow; two frames are enough for them.
      if (frame == 2) continue;

      // Chamfer against the exact hull of the same masks.
      const auto samples = testing::SampleSurface(r.mesh, 3000, 7 + frame);
      double to_hull = 0;
      for (const auto& s : samples) {
        to_hull += testing::DistanceToHullAlongLine(hull, s.point, s.normal, 2 * voxel,
                                                    voxel / 512);
      }
      to_hull /= samples.size() * voxel;
      const auto boundary = testing::SampleHullBoundary(
          hull, r.summary.bbox, 600, voxel / 8, voxel / 512, 11 + frame);
      const testing::MeshDistance to_mesh(r.mesh, 2 * voxel);
      double from_hull = 0;
      for (const auto& p : boundary) from_hull += to_mesh(p);
      from_hull /= boundary.size() * voxel;

      // Distance to the true surface, both ways, in metres.
      const testing::MeshDistance to_truth(images.mesh, 0.25);
      double hull_to_truth = 0;
      for (const auto& s : samples) hull_to_truth += to_truth(s.point);
      hull_to_truth /= samples.size();
      const auto truth_samples = testing::SampleSurface(images.mesh, 3000, 5);
      const testing::MeshDistance to_hull_mesh(r.mesh, 0.25);
      double truth_to_hull = 0;
      for (const auto& s : truth_samples) truth_to_hull += to_hull_mesh(s.point);
      truth_to_hull /= truth_samples.size();
      spdlog::info(
          "small preset frame {} @ {} m: Chamfer to exact hull {:.3f} vox (mesh->hull "
          "{:.3f}, "
          "hull->mesh {:.3f}); true surface: hull->truth {:.1f} mm, truth->hull {:.1f} "
          "mm; "
          "genus {}; {}",
          frame, voxel, 0.5 * (to_hull + from_hull), to_hull, from_hull,
          1000 * hull_to_truth, 1000 * truth_to_hull, topo.genus, r.summary.ToString());
      EXPECT_LT(0.5 * (to_hull + from_hull), 0.25);
      // A 13-camera hull of a person: centimetres larger where concave, and
      // the truth never far outside it (the masks are the truth's own).
      EXPECT_LT(hull_to_truth, 0.04);
      EXPECT_LT(truth_to_hull, 0.04);
    }
  }
}

}  // namespace
}  // namespace studio4d::hull
