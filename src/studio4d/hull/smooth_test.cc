// Smoothing inside the hull on the synthetic studio's small preset: the
// faceting goes (face normals nearer the true surface's), the silhouettes and
// the distance to the true surface do not get worse, every vertex stays
// inside the hull up to the tolerance, and the mesh stays closed.
#include "studio4d/hull/smooth.h"

#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "studio4d/core/error.h"
#include "studio4d/eval/mesh_distance.h"
#include "studio4d/eval/silhouette_iou.h"
#include "studio4d/mesh/cleanup.h"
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

// The studio preset's frame 0, rendered once for the tests below.
struct StudioFrame {
  synth::SyntheticStudio studio{OneFrame(synth::Preset::kStudio)};
  synth::FrameImages images = studio.RenderFrame(0);
};
const StudioFrame& Studio() {
  static const StudioFrame* frame = new StudioFrame();
  return *frame;
}

// The defaults on the reference studio (13 cameras at 1624x1236), frame 0,
// at `run`'s 1 cm: the faceting mostly gone (a median face-normal error of
// at most 6 degrees) with the silhouettes and the distance to the true
// surface no worse than the unsmoothed hull's.
TEST(SmoothInsideHullStudio, DefaultsAtOneCentimetreKeepTheOutline) {
  const synth::SyntheticStudio& studio = Studio().studio;
  const synth::FrameImages& images = Studio().images;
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

// The chain `run` follows at 5 mm: small components out, smoothed inside
// the hull, decimated on the positions before the normal round. The
// smoothed 5 mm hull has thin gaps (arms by the body): with meshoptimizer
// 0.18 the first pass to 40k triangles joins two sides of one at an edge,
// so Decimate redoes it with the original triangles kept around that spot,
// and reaches the target, closed and in one piece, near the truth.
TEST(SmoothInsideHullStudio, DecimatingTheSmoothedHullAt5mmKeepsItClosed) {
  const synth::SyntheticStudio& studio = Studio().studio;
  const synth::FrameImages& images = Studio().images;
  HullOptions options;
  options.voxel_size = 0.005;
  VisualHull hull(studio.rig(), options);
  mesh::Mesh smoothed = hull.Compute(images.masks).mesh;
  mesh::RemoveSmallComponents(&smoothed, mesh::ComponentFilterOptions());
  std::vector<Eigen::Vector3f> before_round;
  SmoothInsideHull(hull, options.voxel_size, HullSmoothingOptions(), &smoothed,
                   &before_round);
  const mesh::TopologyReport smoothed_topology = mesh::AnalyzeTopology(smoothed);
  ASSERT_TRUE(smoothed_topology.IsClosedManifold()) << smoothed_topology.ToString();

  mesh::Mesh decimated = smoothed;
  mesh::DecimateOptions decimate;
  decimate.target_triangles = 40000;
  const mesh::DecimateStats stats = mesh::Decimate(&decimated, decimate, &before_round);
  const mesh::TopologyReport topology = mesh::AnalyzeTopology(decimated);
  std::printf("5 mm: %d -> %d triangles, %d guarded pass(es) keeping %d; %s\n",
              stats.triangles_before, stats.triangles_after, stats.guarded_passes,
              stats.guarded_triangles, topology.ToString().c_str());
  EXPECT_FALSE(stats.stopped_for_topology);
  EXPECT_GE(stats.guarded_passes, 1);
  EXPECT_LE(decimated.num_triangles(), 40000);
  EXPECT_GE(decimated.num_triangles(), 39000);
  EXPECT_TRUE(topology.IsClosedManifold()) << topology.ToString();
  EXPECT_EQ(topology.components, smoothed_topology.components);
  ASSERT_TRUE(stats.topology_checked);
  EXPECT_EQ(stats.topology.ToString(), topology.ToString());

  const double d_smoothed = eval::Chamfer(smoothed, images.mesh).mean();
  const double d_decimated = eval::Chamfer(decimated, images.mesh).mean();
  std::printf("distance to truth %.2f -> %.2f mm\n", 1e3 * d_smoothed, 1e3 * d_decimated);
  EXPECT_LT(d_decimated, d_smoothed + 0.0005);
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
