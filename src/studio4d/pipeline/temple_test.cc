// The worked example of docs/real-data.md as a test: Middlebury's
// templeSparseRing (16 real views, K R t per image, black cloth background)
// from its own files to a watertight mesh, by the same library calls as the
// commands: import the par file, make a capture, segment with the dark
// method, reconstruct with the defaults chosen from the rig. The mesh's box
// must contain the data set's published tight box and lie within 1.5 cm of
// it on every side (the cloth folds must not enter the hull); and the masks'
// edges at the temple's top must lie where the images' edges are, which is
// why the hull may stop short of the published top.
#include <algorithm>
#include <chrono>
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"
#include "studio4d/mesh/ply.h"
#include "studio4d/pipeline/temple_test_util.h"

namespace fs = std::filesystem;

namespace studio4d::pipeline {
namespace {

// Where, along the image direction of world +y (the temple's top), the
// image's edge ramp crosses half way between the object's level and the
// cloth's, in pixels beyond the mask's edge (the outer side of its last
// pixel), averaged over the rows where the mask reaches furthest. The image's
// edge is blurred over about 4 pixels; its half-level crossing is where the
// object ends, to a fraction of a pixel. NaN without such rows.
double TopEdgeOffsetPx(const core::Camera& camera, cv::Mat image, cv::Mat mask) {
  // World +y runs along image +x or -x in every view of this ring (R's
  // second column); turn the images so that it is +x.
  EXPECT_GT(std::abs(camera.R(0, 1)), 0.9) << camera.name;
  if (camera.R(0, 1) < 0) {
    cv::flip(image, image, 1);
    cv::flip(mask, mask, 1);
  }
  std::vector<int> reach(mask.rows, -1);
  int furthest = -1;
  for (int y = 0; y < mask.rows; ++y) {
    for (int x = mask.cols - 1; x >= 0; --x) {
      if (mask.at<uint8_t>(y, x)) {
        reach[y] = x;
        furthest = std::max(furthest, x);
        break;
      }
    }
  }
  double sum = 0;
  int rows = 0;
  for (int y = 0; y < mask.rows; ++y) {
    const int e = reach[y];
    if (e < furthest - 1 || e < 4 || e + 9 >= mask.cols) continue;
    const auto level = [&](int x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      return static_cast<double>(std::max({p[0], p[1], p[2]}));
    };
    double object = 0, cloth = 255;
    for (int x = e - 4; x <= e; ++x) object = std::max(object, level(x));
    for (int x = e + 3; x <= e + 8; ++x) cloth = std::min(cloth, level(x));
    const double half = 0.5 * (object + cloth);
    for (int x = e - 4; x < e + 8; ++x) {
      if (level(x) >= half && level(x + 1) < half) {
        const double crossing = x + (level(x) - half) / (level(x) - level(x + 1));
        sum += crossing - (e + 0.5);
        ++rows;
        break;
      }
    }
  }
  return rows > 0 ? sum / rows : std::nan("");
}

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
  // The dark method's masks end where the images' edges are, at the top:
  // measured, within 0.64 px in every view and -0.02 px on average, where the
  // published top lies about 3.5 px beyond the masks (docs/real-data.md).
  double offsets = 0;
  for (const core::Camera& camera : run.rig.cameras) {
    const double offset = TopEdgeOffsetPx(
        camera, core::ReadColorImage(temple / (camera.name + ".png")),
        core::ReadGrayImage(run.out_dir / "masks" / camera.name / "000000.png"));
    ASSERT_FALSE(std::isnan(offset)) << camera.name;
    EXPECT_LE(std::abs(offset), 1.0) << camera.name;
    offsets += offset;
  }
  const double mean_offset = offsets / run.rig.size();
  std::printf("temple: the images' top edges lie %+.2f px beyond the masks' on average\n",
              mean_offset);
  EXPECT_LE(std::abs(mean_offset), 0.5);

  for (int a = 0; a < 3; ++a) {
    // Contains the published box, to within 1.5 mm (4 pixels at the temple):
    // measured, the hull stops 1.2 mm short of it at +y and 0.8 mm at -z, the
    // same with 0.5 mm voxels, with up to two cameras allowed to disagree, and
    // with thresholds down to where the cloth enters, while the masks' top
    // edges are the images' (above), so that is how far the calibration and
    // the published box agree.
    EXPECT_GE(below[a], -1.5e-3) << "axis " << a;
    EXPECT_GE(above[a], -1.5e-3) << "axis " << a;
    // ...and the sparse ring leaves it at most 1.5 cm larger.
    EXPECT_LE(below[a], 0.015) << "axis " << a;
    EXPECT_LE(above[a], 0.015) << "axis " << a;
  }
}

}  // namespace
}  // namespace studio4d::pipeline
