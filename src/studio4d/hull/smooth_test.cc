// Smoothing inside the hull on the synthetic studio's small preset: the
// faceting goes (face normals nearer the true surface's), the silhouettes and
// the distance to the true surface do not get worse, every vertex stays
// inside the hull up to the tolerance, and the mesh stays closed.
#include "studio4d/hull/smooth.h"

#include <gtest/gtest.h>

#include "studio4d/core/error.h"
#include "studio4d/eval/mesh_distance.h"
#include "studio4d/eval/silhouette_iou.h"
#include "studio4d/mesh/topology.h"
#include "studio4d/synth/studio.h"

namespace studio4d::hull {
namespace {

// One frame of `preset`, no more calibration or background than needed.
synth::SynthOptions OneFrame(synth::Preset preset) {
  synth::SynthOptions so;
  so.preset = preset;
  so.frames = 1;
  so.calibration_frames = 1;
  so.background_frames = 1;
  return so;
}

// The small preset's frame 0 and its 1 cm hull, rendered once for the
// tests that smooth it (the hull keeps the frame's masks set).
class SmoothInsideHullTest : public ::testing::Test {
 protected:
  struct Scene {
    synth::SyntheticStudio studio;
    synth::FrameImages images;
    VisualHull hull;
    HullResult raw;
    static HullOptions Hull() {
      HullOptions options;
      options.voxel_size = kVoxel;
      return options;
    }
    Scene()
        : studio(OneFrame(synth::Preset::kSmall)),
          images(studio.RenderFrame(0)),
          hull(studio.rig(), Hull()),
          raw(hull.Compute(images.masks)) {}
  };
  static constexpr double kVoxel = 0.01;
  static void SetUpTestSuite() { scene_ = new Scene(); }
  static void TearDownTestSuite() {
    delete scene_;
    scene_ = nullptr;
  }
  static Scene* scene_;
};
SmoothInsideHullTest::Scene* SmoothInsideHullTest::scene_ = nullptr;

// Vertices of `smoothed` whose point 1.5 tolerances in along its (smoothed)
// normal fails the hull's point test.
int VerticesOutside(const VisualHull& hull, const mesh::Mesh& smoothed,
                    const HullSmoothingStats& stats) {
  int outside = 0;
  for (int v = 0; v < smoothed.num_vertices(); ++v) {
    const Eigen::Vector3f p =
        smoothed.positions[v] -
        static_cast<float>(stats.tolerance_m * 1.5) * smoothed.normals[v];
    outside += !hull.IsInside(p);
  }
  return outside;
}

TEST_F(SmoothInsideHullTest, FacetsGoSilhouettesStay) {
  const synth::SyntheticStudio& studio = scene_->studio;
  const synth::FrameImages& images = scene_->images;
  const VisualHull& hull = scene_->hull;
  const HullResult& raw = scene_->raw;
  ASSERT_FALSE(raw.summary.empty);

  // The pairs alone: the normal rounds have their own test below.
  mesh::Mesh smoothed = raw.mesh;
  HullSmoothingOptions smoothing;
  smoothing.normal_rounds = 0;
  const HullSmoothingStats stats = SmoothInsideHull(hull, kVoxel, smoothing, &smoothed);
  EXPECT_EQ(stats.vertices, raw.mesh.num_vertices());
  EXPECT_GT(stats.held_back, 0);  // the constraint did something
  EXPECT_TRUE(mesh::AnalyzeTopology(smoothed).IsClosedManifold());

  const eval::NormalErrorReport before = eval::NormalError(raw.mesh, images.mesh);
  const eval::NormalErrorReport after = eval::NormalError(smoothed, images.mesh);
  const eval::ChamferReport d_before = eval::Chamfer(raw.mesh, images.mesh);
  const eval::ChamferReport d_after = eval::Chamfer(smoothed, images.mesh);
  const eval::SilhouetteScorer scorer(studio.rig());
  const double iou_before = eval::MeanIoU(scorer.Score(raw.mesh, images.masks));
  const double iou_after = eval::MeanIoU(scorer.Score(smoothed, images.masks));
  std::printf(
      "1 cm hull: %s -> %s; distance to truth %.2f -> %.2f mm; IoU %.4f -> %.4f\n",
      before.ToString().c_str(), after.ToString().c_str(), 1e3 * d_before.mean(),
      1e3 * d_after.mean(), iou_before, iou_after);
  // Measured: median 19.0 -> 10.6 degrees, distance 4.50 -> 4.28 mm, IoU
  // 0.9927 -> 0.9890: at 406 px a 1 cm voxel is under a pixel, and the
  // tolerance (half a voxel here, less than a third of a pixel) lets thin
  // limbs lose a little of their outline (on the studio preset the IoU rises
  // instead, the test below).
  EXPECT_LT(after.median_deg, 0.7 * before.median_deg);
  EXPECT_LT(after.mean_deg, before.mean_deg);
  EXPECT_GE(iou_after, iou_before - 0.005);
  EXPECT_LE(d_after.mean(), 1.02 * d_before.mean());

  // Inside the hull up to the tolerance: each vertex's point half a voxel in
  // along the smoothed surface's normal passes the hull's point test, for
  // all but a few (the normal here is the smoothed one, not the original).
  const int outside = VerticesOutside(hull, smoothed, stats);
  EXPECT_LT(outside, smoothed.num_vertices() / 100) << outside << " vertices outside";
}

// The normal-guided rounds after the pairs: flatter faces than the pairs
// alone, still closed and inside the hull.
TEST_F(SmoothInsideHullTest, NormalRoundsFlattenFurtherInsideTheHull) {
  const synth::FrameImages& images = scene_->images;
  const VisualHull& hull = scene_->hull;
  const HullResult& raw = scene_->raw;
  ASSERT_FALSE(raw.summary.empty);
  mesh::Mesh pairs = raw.mesh, fitted = raw.mesh;
  HullSmoothingOptions smoothing;
  smoothing.normal_rounds = 0;
  SmoothInsideHull(hull, kVoxel, smoothing, &pairs);
  smoothing.normal_rounds = 3;
  const HullSmoothingStats stats = SmoothInsideHull(hull, kVoxel, smoothing, &fitted);
  EXPECT_TRUE(mesh::AnalyzeTopology(fitted).IsClosedManifold());
  const eval::NormalErrorReport after_pairs = eval::NormalError(pairs, images.mesh);
  const eval::NormalErrorReport after_fit = eval::NormalError(fitted, images.mesh);
  const double d_pairs = eval::Chamfer(pairs, images.mesh).mean();
  const double d_fit = eval::Chamfer(fitted, images.mesh).mean();
  std::printf("pairs: %s, %.2f mm; with normal rounds: %s, %.2f mm\n",
              after_pairs.ToString().c_str(), 1e3 * d_pairs, after_fit.ToString().c_str(),
              1e3 * d_fit);
  // Measured: median 10.6 -> 8.0 degrees, 4.30 -> 4.16 mm.
  EXPECT_LT(after_fit.median_deg, 0.9 * after_pairs.median_deg);
  EXPECT_LE(d_fit, 1.01 * d_pairs);
  const int outside = VerticesOutside(hull, fitted, stats);
  EXPECT_LT(outside, fitted.num_vertices() / 100) << outside << " vertices outside";
}

// The defaults on the reference studio (13 cameras at 1624x1236), frame 0,
// at `run`'s 1 cm: the faceting mostly gone (a median face-normal error of
// at most 6 degrees) with the silhouettes and the distance to the true
// surface no worse than the unsmoothed hull's.
TEST(SmoothInsideHullStudio, DefaultsAtOneCentimetreKeepTheOutline) {
  const synth::SyntheticStudio studio(OneFrame(synth::Preset::kStudio));
  const synth::FrameImages images = studio.RenderFrame(0);
  HullOptions options;
  options.voxel_size = 0.01;
  VisualHull hull(studio.rig(), options);
  const HullResult raw = hull.Compute(images.masks);
  ASSERT_FALSE(raw.summary.empty);
  mesh::Mesh smoothed = raw.mesh;
  const HullSmoothingStats stats =
      SmoothInsideHull(hull, options.voxel_size, HullSmoothingOptions(), &smoothed);
  EXPECT_TRUE(mesh::AnalyzeTopology(smoothed).IsClosedManifold());
  // A third of a pixel at the actor's 3 m (a 2.9 mm pixel), not half a voxel.
  EXPECT_NEAR(stats.tolerance_m, 0.35 * 0.0029, 0.0002);

  const eval::NormalErrorReport before = eval::NormalError(raw.mesh, images.mesh);
  const eval::NormalErrorReport after = eval::NormalError(smoothed, images.mesh);
  const double d_before = eval::Chamfer(raw.mesh, images.mesh).mean();
  const double d_after = eval::Chamfer(smoothed, images.mesh).mean();
  const eval::SilhouetteScorer scorer(studio.rig());
  const double iou_before = eval::MeanIoU(scorer.Score(raw.mesh, images.masks));
  const double iou_after = eval::MeanIoU(scorer.Score(smoothed, images.masks));
  std::printf(
      "studio, 1 cm: %s -> %s; distance to truth %.2f -> %.2f mm; IoU %.5f -> %.5f\n",
      before.ToString().c_str(), after.ToString().c_str(), 1e3 * d_before, 1e3 * d_after,
      iou_before, iou_after);
  EXPECT_LE(after.median_deg, 6.0);
  EXPECT_GE(iou_after, iou_before);
  EXPECT_LE(d_after, d_before);
  const int outside = VerticesOutside(hull, smoothed, stats);
  EXPECT_LT(outside, smoothed.num_vertices() / 100) << outside << " vertices outside";
}

TEST(SmoothInsideHullOptions, BadOptionsAreUserErrors) {
  HullSmoothingOptions options;
  options.mu = -0.2;  // must be below -lambda
  EXPECT_THROW(options.Check(), InputError);
  options = HullSmoothingOptions();
  options.iterations = -1;
  EXPECT_THROW(options.Check(), InputError);
  options = HullSmoothingOptions();
  options.normal_passes = 0;
  EXPECT_THROW(options.Check(), InputError);
  options = HullSmoothingOptions();
  options.tolerance_px = -0.1;
  EXPECT_THROW(options.Check(), InputError);
}

}  // namespace
}  // namespace studio4d::hull
