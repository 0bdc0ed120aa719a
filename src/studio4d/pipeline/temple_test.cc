// The worked example of docs/real-data.md as a test: Middlebury's
// templeSparseRing (16 real views, K R t per image, black cloth background)
// from its own files to a watertight mesh, by the same library calls as the
// commands: import the par file, make a capture, segment with the dark
// method, reconstruct with the defaults chosen from the rig. The mesh's box
// must contain the data set's published tight box and lie within 1.5 cm of
// it on every side (the cloth folds must not enter the hull).
#include <chrono>

#include <gtest/gtest.h>

#include "studio4d/core/test_util.h"
#include "studio4d/mesh/ply.h"
#include "studio4d/pipeline/temple_test_util.h"

namespace fs = std::filesystem;

namespace studio4d::pipeline {
namespace {

TEST(Temple, RealViewsGiveAWatertightHullWithinOneAndAHalfCentimetresOfThePublishedBox) {
  const fs::path data = core::SharedDataDir();
  if (data.empty()) GTEST_SKIP() << "../shared/data not present";
  const fs::path temple = data / "middlebury_temple";
  const auto start = std::chrono::steady_clock::now();
  const core::TempDir dir;

  const testing::TempleRun run = testing::ReconstructTemple(temple, dir.path());
  ASSERT_EQ(run.rig.size(), 16);
  EXPECT_EQ(run.segmentation.num_warnings, 0);
  const ReconstructReport& report = run.reconstruction;
  ASSERT_EQ(report.frames.size(), 1u);
  EXPECT_EQ(report.non_watertight_frames, 0);
  EXPECT_FALSE(report.frames[0].hull.touches_bbox);
  const mesh::Mesh mesh = mesh::ReadPly(run.out_dir / "meshes" / "000000.ply");
  ASSERT_GT(mesh.num_triangles(), 50000);

  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (const auto& p : mesh.positions) {
    lo = lo.cwiseMin(p.cast<double>());
    hi = hi.cwiseMax(p.cast<double>());
  }
  // README.txt of the data set.
  const Eigen::Vector3d published_lo(-0.073568, 0.021728, -0.012445);
  const Eigen::Vector3d published_hi(0.028855, 0.181892, 0.062736);
  const Eigen::Vector3d below = published_lo - lo, above = hi - published_hi;
  std::printf(
      "temple: mesh box [%.4f %.4f %.4f]..[%.4f %.4f %.4f]; beyond the "
      "published box by min %.1f %.1f %.1f mm, max %.1f %.1f %.1f mm; %d "
      "triangles, voxel %.2f mm, %.1f s in all\n",
      lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z(), 1e3 * below.x(), 1e3 * below.y(),
      1e3 * below.z(), 1e3 * above.x(), 1e3 * above.y(), 1e3 * above.z(),
      mesh.num_triangles(), 1e3 * report.frames[0].hull.voxel_size,
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  for (int a = 0; a < 3; ++a) {
    // Contains the published box, to within 1.5 mm (4 pixels at the temple):
    // measured, the hull stops 1.2 mm short of it at +y and 0.8 mm at -z, the
    // same with 0.5 mm voxels, with up to two cameras allowed to disagree, and
    // with thresholds down to where the cloth enters, so that is how far the
    // calibration and the published box agree.
    EXPECT_GE(below[a], -1.5e-3) << "axis " << a;
    EXPECT_GE(above[a], -1.5e-3) << "axis " << a;
    // ...and the sparse ring leaves it at most 1.5 cm larger.
    EXPECT_LE(below[a], 0.015) << "axis " << a;
    EXPECT_LE(above[a], 0.015) << "axis " << a;
  }
}

}  // namespace
}  // namespace studio4d::pipeline
