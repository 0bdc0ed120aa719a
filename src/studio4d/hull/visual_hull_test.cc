// Visual hull tests on analytic scenes with exact answers: closed 2-manifold
// output, accuracy against the exact hull of the same masks (point tests at a
// much finer scale), robustness options, bounding boxes and bad input.
#include "studio4d/hull/visual_hull.h"

#include <algorithm>
#include <limits>
#include <random>
#include <unordered_map>

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/test_util.h"
#include "studio4d/hull/hull_test_util.h"
#include "studio4d/hull/scene.h"
#include "studio4d/mesh/topology.h"

namespace studio4d::hull {
namespace {

// 13 cameras as in the studio, at a lower resolution to keep tests fast
// (a 1 cm voxel at 2.5 m is about two pixels).
RingRigOptions SmallStudio() {
  RingRigOptions o;
  o.width = 800;
  o.height_px = 608;
  o.focal_px = 520;
  return o;
}

void ExpectWatertight(const mesh::Mesh& m, const std::string& what) {
  const mesh::TopologyReport r = mesh::AnalyzeTopology(m);
  EXPECT_TRUE(r.IsClosedManifold()) << what << ": " << r.ToString();
  if (m.num_triangles() > 0) {
    EXPECT_GT(mesh::SignedVolume(m), 0) << what;
  }
}

Box Around(const CapsuleScene& scene, double pad) {
  Box b = scene.Bounds();
  b.min -= Eigen::Vector3d::Constant(pad);
  b.max += Eigen::Vector3d::Constant(pad);
  return b;
}

TEST(VisualHullTest, SphereHullIsCloseToTheSphere) {
  const CapsuleScene scene{
      {{Eigen::Vector3d(0.05, -0.03, 1.0), Eigen::Vector3d(0.05, -0.03, 1.0), 0.35}}};
  const core::Rig rig = MakeRingRig(SmallStudio());
  HullOptions options;
  options.bbox = Around(scene, 0.1);
  const HullResult r = ComputeVisualHull(rig, RenderMasks(rig, scene), options);
  ExpectWatertight(r.mesh, "sphere");
  const mesh::TopologyReport topo = mesh::AnalyzeTopology(r.mesh);
  EXPECT_EQ(topo.components, 1);
  EXPECT_EQ(topo.genus, 0);
  EXPECT_FALSE(r.summary.empty);
  EXPECT_FALSE(r.summary.touches_bbox);
  double sum = 0, lowest = 1e9;
  for (const auto& p : r.mesh.positions) {
    const double d = scene.SignedDistance(p.cast<double>());
    sum += std::abs(d);
    lowest = std::min(lowest, d);
  }
  const double mean = sum / r.mesh.num_vertices();
  spdlog::info(
      "sphere r=0.35: mean |distance| to the sphere {:.4f} m, deepest {:.4f} m; {}", mean,
      lowest, r.summary.ToString());
  // The hull contains the sphere up to a pixel (~5 mm here) and 13 cones hug it.
  EXPECT_GT(lowest, -0.006);
  EXPECT_LT(mean, 0.012);
  ASSERT_TRUE(r.mesh.has_normals());
  int outward = 0;
  for (int i = 0; i < r.mesh.num_vertices(); ++i) {
    const Eigen::Vector3d radial =
        r.mesh.positions[i].cast<double>() - scene.capsules[0].a;
    outward += r.mesh.normals[i].cast<double>().dot(radial.normalized()) > 0.5;
  }
  EXPECT_GT(outward, 0.99 * r.mesh.num_vertices());
}

struct Accuracy {
  double to_hull_mean = 0;    // mesh -> exact hull, voxels
  double from_hull_mean = 0;  // exact hull -> mesh, voxels
  double to_truth_mean = 0;   // mesh vertices -> true surface, voxels (signed mean)
};

Accuracy Measure(const VisualHull& hull, const HullResult& r, const CapsuleScene& scene,
                 double voxel, const Box& box) {
  Accuracy a;
  const auto samples = testing::SampleSurface(r.mesh, 4000, 1);
  double sum = 0;
  for (const auto& s : samples) {
    sum +=
        testing::DistanceToHullAlongLine(hull, s.point, s.normal, 2 * voxel, voxel / 512);
  }
  a.to_hull_mean = sum / samples.size() / voxel;
  const auto boundary =
      testing::SampleHullBoundary(hull, box, 900, voxel / 8, voxel / 512, 2);
  const testing::MeshDistance distance(r.mesh, 2 * voxel);
  sum = 0;
  for (const auto& p : boundary) sum += distance(p);
  a.from_hull_mean = sum / boundary.size() / voxel;
  sum = 0;
  for (const auto& p : r.mesh.positions) sum += scene.SignedDistance(p.cast<double>());
  a.to_truth_mean = sum / r.mesh.num_vertices() / voxel;
  return a;
}

// The bar of the issue: mean Chamfer distance to the exact visual hull of the
// masks below 0.25 voxel; without sub-voxel crossings (midpoints) it is not.
TEST(VisualHullTest, SubVoxelSurfaceMatchesTheExactHull) {
  const CapsuleScene scene = HumanLikeScene();
  const core::Rig rig = MakeRingRig(SmallStudio());
  const std::vector<cv::Mat> masks = RenderMasks(rig, scene);
  const Box box = Around(scene, 0.05);
  for (double voxel : {0.02, 0.01}) {
    HullOptions options;
    options.voxel_size = voxel;
    options.bbox = box;
    VisualHull hull(rig, options);
    const HullResult r = hull.Compute(masks);
    ExpectWatertight(r.mesh, "human");
    const Accuracy a = Measure(hull, r, scene, voxel, box);
    spdlog::info(
        "human @ {} m: mesh->hull {:.3f} vox, hull->mesh {:.3f} vox, mesh->truth {:+.3f} "
        "vox; {}",
        voxel, a.to_hull_mean, a.from_hull_mean, a.to_truth_mean, r.summary.ToString());
    EXPECT_LT(0.5 * (a.to_hull_mean + a.from_hull_mean), 0.25);
    EXPECT_LT(a.to_hull_mean, 0.25);
    EXPECT_LT(a.from_hull_mean, 0.25);
    // The hull contains the actor: on average the mesh lies outside it.
    EXPECT_GT(a.to_truth_mean, 0);

    HullOptions midpoints = options;
    midpoints.refine_steps = 0;
    VisualHull staircase_hull(rig, midpoints);
    const HullResult s = staircase_hull.Compute(masks);
    ExpectWatertight(s.mesh, "human, midpoints");
    const Accuracy b = Measure(staircase_hull, s, scene, voxel, box);
    spdlog::info("  midpoints: mesh->hull {:.3f} vox, hull->mesh {:.3f} vox",
                 b.to_hull_mean, b.from_hull_mean);
    EXPECT_GT(b.to_hull_mean + b.from_hull_mean,
              1.5 * (a.to_hull_mean + a.from_hull_mean));
  }
}

TEST(VisualHullTest, TolerantModeSurvivesAMaskWithAHole) {
  const CapsuleScene scene = HumanLikeScene();
  const core::Rig rig = MakeRingRig(SmallStudio());
  std::vector<cv::Mat> masks = RenderMasks(rig, scene);
  HullOptions options;
  options.voxel_size = 0.02;
  options.bbox = Around(scene, 0.05);
  const double clean = mesh::SignedVolume(ComputeVisualHull(rig, masks, options).mesh);
  // A segmentation error: camera 3 loses a disk over the torso.
  Eigen::Vector2d torso;
  ASSERT_TRUE(rig.cameras[3].Project(Eigen::Vector3d(0, 0, 1.2), &torso));
  cv::circle(masks[3],
             cv::Point(static_cast<int>(torso.x()), static_cast<int>(torso.y())), 25,
             cv::Scalar(0), -1);
  const HullResult strict = ComputeVisualHull(rig, masks, options);
  options.max_missing = 1;
  const HullResult tolerant = ComputeVisualHull(rig, masks, options);
  ExpectWatertight(strict.mesh, "strict");
  ExpectWatertight(tolerant.mesh, "tolerant");
  const double v_strict = mesh::SignedVolume(strict.mesh);
  const double v_tolerant = mesh::SignedVolume(tolerant.mesh);
  spdlog::info("volume clean {:.4f}, hole strict {:.4f}, hole tolerant {:.4f} m^3", clean,
               v_strict, v_tolerant);
  EXPECT_LT(v_strict, 0.93 * clean);   // the hole carves through the body
  EXPECT_GT(v_tolerant, clean);        // m = 1 keeps more than the exact hull ...
  EXPECT_LT(v_tolerant, 1.5 * clean);  // ... but stays a body
}

TEST(VisualHullTest, ACameraDoesNotCarveWhatItDoesNotSee) {
  const CapsuleScene scene = HumanLikeScene();
  core::Rig rig = MakeRingRig(SmallStudio());
  // A zoomed camera that sees only the upper body.
  core::Camera zoom = rig.cameras[0];
  zoom.name = "zoom";
  zoom.K(0, 0) = zoom.K(1, 1) = 2000;
  const Eigen::Vector3d centre(2.5, 0.3, 1.5);
  zoom.R = core::LookAtRotation(centre, Eigen::Vector3d(0, 0, 1.45));
  zoom.t = -zoom.R * centre;
  ASSERT_FALSE(zoom.Sees(Eigen::Vector3d(0.12, 0.0, 0.1)));  // feet out of view
  core::Rig with = rig;
  with.cameras.push_back(zoom);
  HullOptions options;
  options.voxel_size = 0.02;
  options.bbox = Around(scene, 0.05);
  VisualHull a(rig, options), b(with, options);
  const HullResult ra = a.Compute(RenderMasks(rig, scene));
  const HullResult rb = b.Compute(RenderMasks(with, scene));
  ExpectWatertight(rb.mesh, "with zoom");
  // Below the zoomed view the two hulls agree point for point.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> x(-0.4f, 0.4f), z(0.0f, 0.6f);
  int inside = 0;
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3f p(x(rng), x(rng), z(rng));
    if (zoom.Sees(p.cast<double>())) continue;
    ASSERT_EQ(a.IsInside(p), b.IsInside(p)) << p.transpose();
    inside += a.IsInside(p);
  }
  EXPECT_GT(inside, 100);
  // Where it does see, it can only carve more.
  EXPECT_LE(mesh::SignedVolume(rb.mesh), mesh::SignedVolume(ra.mesh) * 1.001);
}

TEST(VisualHullTest, PointsTestedTogetherGetEachPointsVerdict) {
  // AreInside against IsInside, point by point: random points in the box
  // and points within a voxel of the hull's surface, through distorted
  // lenses and a pinhole rig, strict and tolerant.
  const CapsuleScene scene = HumanLikeScene();
  for (const bool distorted : {true, false}) {
    RingRigOptions ro = SmallStudio();
    if (!distorted) ro.k1 = ro.k2 = 0;
    const core::Rig rig = MakeRingRig(ro);
    const std::vector<cv::Mat> masks = RenderMasks(rig, scene);
    for (const int max_missing : {0, 1}) {
      SCOPED_TRACE(::testing::Message()
                   << "distorted " << distorted << " max_missing " << max_missing);
      HullOptions options;
      options.voxel_size = 0.02;
      options.bbox = Around(scene, 0.05);
      options.max_missing = max_missing;
      VisualHull hull(rig, options);
      const HullResult r = hull.Compute(masks);
      ASSERT_GT(r.mesh.num_vertices(), 100);
      std::mt19937 rng(5);
      std::uniform_real_distribution<float> unit(0.0f, 1.0f), offset(-0.02f, 0.02f);
      const Box& box = *options.bbox;
      std::vector<Eigen::Vector3f> points;
      for (int i = 0; i < 6000; ++i) {
        points.emplace_back(static_cast<float>(box.min.x() + unit(rng) * box.size().x()),
                            static_cast<float>(box.min.y() + unit(rng) * box.size().y()),
                            static_cast<float>(box.min.z() + unit(rng) * box.size().z()));
      }
      for (const Eigen::Vector3f& v : r.mesh.positions)
        points.push_back(v + Eigen::Vector3f(offset(rng), offset(rng), offset(rng)));
      points.emplace_back(0.0f, 0.0f, 50.0f);  // behind no camera, outside all images
      std::vector<uint8_t> together(points.size(), 7);
      hull.AreInside(points.data(), static_cast<int>(points.size()), together.data());
      int inside = 0;
      for (size_t i = 0; i < points.size(); ++i) {
        ASSERT_EQ(together[i], hull.IsInside(points[i]) ? 1 : 0) << points[i].transpose();
        inside += together[i];
      }
      EXPECT_GT(inside, 1000);
      EXPECT_LT(inside, static_cast<int>(points.size()) - 1000);
    }
  }
}

TEST(VisualHullTest, RingHasGenusOne) {
  CapsuleScene ring;
  constexpr int kPieces = 16;
  for (int i = 0; i < kPieces; ++i) {
    const double a0 = 2 * M_PI * i / kPieces, a1 = 2 * M_PI * (i + 1) / kPieces;
    ring.capsules.push_back({Eigen::Vector3d(0.3 * std::cos(a0), 0.3 * std::sin(a0), 1.0),
                             Eigen::Vector3d(0.3 * std::cos(a1), 0.3 * std::sin(a1), 1.0),
                             0.06});
  }
  const core::Rig rig = MakeRingRig(SmallStudio());
  HullOptions options;
  options.bbox = Around(ring, 0.05);
  const HullResult r = ComputeVisualHull(rig, RenderMasks(rig, ring), options);
  ExpectWatertight(r.mesh, "ring");
  const mesh::TopologyReport topo = mesh::AnalyzeTopology(r.mesh);
  EXPECT_EQ(topo.components, 1) << topo.ToString();
  EXPECT_EQ(topo.genus, 1) << topo.ToString();
}

// Many random scenes and random noisy masks, coarse voxels, both modes: every
// mesh must be a closed, oriented 2-manifold.
TEST(VisualHullTest, RandomScenesAreWatertight) {
  RingRigOptions ro;
  ro.width = 320;
  ro.height_px = 240;
  ro.focal_px = 210;
  ro.ring_cameras = 8;
  const core::Rig rig = MakeRingRig(ro);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> coord(-0.4, 0.4), height(0.3, 1.6),
      radius(0.02, 0.2);
  for (int trial = 0; trial < 24; ++trial) {
    std::vector<cv::Mat> masks;
    CapsuleScene scene;
    if (trial % 4 == 3) {
      // Random blobs and speckle, unrelated between cameras.
      for (const auto& cam : rig.cameras) {
        cv::Mat m(cam.height, cam.width, CV_8UC1, cv::Scalar(0));
        std::uniform_int_distribution<int> px(0, cam.width - 1), py(0, cam.height - 1);
        for (int i = 0; i < 12; ++i) {
          cv::circle(m, {px(rng), py(rng)}, 5 + px(rng) % 50, cv::Scalar(255), -1);
        }
        for (int i = 0; i < 500; ++i) m.at<uint8_t>(py(rng), px(rng)) ^= 255;
        masks.push_back(m);
      }
    } else {
      const int n = 1 + trial % 6;
      for (int i = 0; i < n; ++i) {
        scene.capsules.push_back({Eigen::Vector3d(coord(rng), coord(rng), height(rng)),
                                  Eigen::Vector3d(coord(rng), coord(rng), height(rng)),
                                  radius(rng)});
      }
      masks = RenderMasks(rig, scene);
    }
    HullOptions options;
    options.voxel_size = 0.02 + 0.01 * (trial % 3);
    options.max_missing = trial % 2;
    options.min_views = 2 + trial % 3;
    if (trial % 5 != 0 || trial % 4 == 3) {
      options.bbox =
          Box{Eigen::Vector3d(-0.7, -0.7, 0.0), Eigen::Vector3d(0.7, 0.7, 1.9)};
    }
    const HullResult r = ComputeVisualHull(rig, masks, options);
    ExpectWatertight(r.mesh, "trial " + std::to_string(trial));
    if (trial % 4 != 3) {
      EXPECT_FALSE(r.summary.empty) << trial;
    }
  }
}

// The octree may stop at blocks of 2 or of 4 voxels: the corner labels are
// the same exact point tests, so the meshes agree (vertex positions up to the
// rounding of lattices projected from different block corners).
TEST(VisualHullTest, ForegroundBoxesGiveTheSameMesh) {
  // The segmenter's boxes only spare the hull reading background: tight
  // boxes, boxes a few pixels wider (not on 64-pixel words) and an unknown
  // box (empty) give the mesh of the masks alone, vertex for vertex.
  const core::Rig rig = MakeRingRig(SmallStudio());
  const CapsuleScene scene = HumanLikeScene();
  const std::vector<cv::Mat> masks = RenderMasks(rig, scene);
  HullOptions options;
  options.voxel_size = 0.02;
  options.bbox = Around(scene, 0.1);
  VisualHull hull(rig, options);
  const HullResult plain = hull.Compute(masks);
  ASSERT_GT(plain.mesh.num_triangles(), 500);
  for (const int widen : {0, 3}) {
    std::vector<cv::Rect> boxes;
    for (size_t c = 0; c < masks.size(); ++c) {
      cv::Rect box = cv::boundingRect(masks[c]);
      ASSERT_FALSE(box.empty());
      box = cv::Rect(box.x - widen, box.y - widen, box.width + 2 * widen,
                     box.height + 2 * widen);
      boxes.push_back(c == 1 ? cv::Rect() : box);
    }
    const HullResult boxed = hull.Compute(masks, boxes);
    ASSERT_EQ(boxed.mesh.num_vertices(), plain.mesh.num_vertices()) << widen;
    ASSERT_EQ(boxed.mesh.num_triangles(), plain.mesh.num_triangles()) << widen;
    EXPECT_EQ(boxed.mesh.positions, plain.mesh.positions) << widen;
    EXPECT_EQ(boxed.mesh.triangles, plain.mesh.triangles) << widen;
  }
}

TEST(VisualHullTest, BlockSizesGiveTheSameMesh) {
  const core::Rig rig = MakeRingRig(SmallStudio());
  const CapsuleScene scene = HumanLikeScene();
  const std::vector<cv::Mat> masks = RenderMasks(rig, scene);
  for (const double voxel : {0.01, 0.03}) {
    HullOptions options;
    options.voxel_size = voxel;
    options.bbox = Around(scene, 0.1);
    options.block_size = 2;
    const HullResult two = ComputeVisualHull(rig, masks, options);
    options.block_size = 4;
    const HullResult four = ComputeVisualHull(rig, masks, options);
    ASSERT_GT(two.mesh.num_triangles(), 1000);
    EXPECT_EQ(two.mesh.num_triangles(), four.mesh.num_triangles());
    ASSERT_EQ(two.mesh.num_vertices(), four.mesh.num_vertices());
    EXPECT_LE(two.summary.corner_labels, four.summary.corner_labels);
    EXPECT_LT(four.summary.cell_tests, two.summary.cell_tests);
    // Every vertex of one mesh has a twin in the other (a hash grid of
    // half-voxel cells; distinct vertices are at least min_edge_fraction of
    // a voxel apart).
    const float cell = static_cast<float>(voxel) / 2;
    const auto key = [&](const Eigen::Vector3f& p, int dx, int dy, int dz) {
      const Eigen::Vector3i c = (p / cell).array().floor().cast<int>();
      return (static_cast<int64_t>(c.x() + dx) * 73856093) ^
             (static_cast<int64_t>(c.y() + dy) * 19349663) ^
             (static_cast<int64_t>(c.z() + dz) * 83492791);
    };
    std::unordered_multimap<int64_t, int> grid;
    for (int v = 0; v < four.mesh.num_vertices(); ++v) {
      grid.emplace(key(four.mesh.positions[v], 0, 0, 0), v);
    }
    float worst = 0;
    for (const Eigen::Vector3f& p : two.mesh.positions) {
      float best = std::numeric_limits<float>::infinity();
      for (int d = 0; d < 27; ++d) {
        const auto [lo, hi] =
            grid.equal_range(key(p, d % 3 - 1, d / 3 % 3 - 1, d / 9 - 1));
        for (auto it = lo; it != hi; ++it) {
          best = std::min(best, (four.mesh.positions[it->second] - p).norm());
        }
      }
      worst = std::max(worst, best);
    }
    EXPECT_LT(worst, 1e-3 * voxel) << voxel;
  }
  HullOptions bad;
  bad.block_size = 3;
  EXPECT_THROW(
      {
        try {
          bad.Check();
        } catch (const std::exception& e) {
          EXPECT_NE(std::string(e.what()).find("HullOptions::block_size"),
                    std::string::npos);
          throw;
        }
      },
      std::exception);
}

TEST(VisualHullTest, AutomaticBoxHoldsTheHull) {
  const CapsuleScene scene = HumanLikeScene();
  const core::Rig rig = MakeRingRig(SmallStudio());
  const std::vector<cv::Mat> masks = RenderMasks(rig, scene);
  HullOptions options;
  options.voxel_size = 0.02;
  VisualHull automatic(rig, options);
  const Box box = automatic.AutoBoundingBox(masks);
  ASSERT_TRUE(box.valid());
  const Box truth = scene.Bounds();
  EXPECT_TRUE((box.min.array() <= truth.min.array()).all()) << box.min.transpose();
  EXPECT_TRUE((box.max.array() >= truth.max.array()).all()) << box.max.transpose();
  // Tight: within a few coarse cells of the actor, not the whole studio.
  EXPECT_LT((box.size() - truth.size()).maxCoeff(), 0.6)
      << box.min.transpose() << " / " << box.max.transpose();
  const HullResult a = automatic.Compute(masks);
  options.bbox = Around(scene, 0.1);
  const HullResult b = ComputeVisualHull(rig, masks, options);
  ExpectWatertight(a.mesh, "auto box");
  EXPECT_FALSE(a.summary.touches_bbox);
  EXPECT_NEAR(mesh::SignedVolume(a.mesh), mesh::SignedVolume(b.mesh),
              0.01 * mesh::SignedVolume(b.mesh));
}

// Two cameras 1 cm apart looking the same way carve almost nothing along
// their rays: the outcome is defined (a closed hull stretched to the box,
// flagged as cut by it), not a crash or a NaN vertex.
TEST(VisualHullTest, NearlyParallelCamerasGiveAClosedHullCutByTheBox) {
  const CapsuleScene scene{
      {{Eigen::Vector3d(0.0, 0.0, 1.0), Eigen::Vector3d(0.0, 0.0, 1.0), 0.3}}};
  const core::Rig ring = MakeRingRig(SmallStudio());
  core::Rig rig;
  rig.cameras = {ring.cameras[0], ring.cameras[0]};
  rig.cameras[1].name = "twin";
  rig.cameras[1].t.x() += 0.01;  // 1 cm baseline: rays meet at ~0.003 degrees
  HullOptions options;
  options.voxel_size = 0.03;
  options.bbox = Around(scene, 0.5);
  const HullResult r = ComputeVisualHull(rig, RenderMasks(rig, scene), options);
  ASSERT_FALSE(r.summary.empty);
  ExpectWatertight(r.mesh, "parallel");
  EXPECT_TRUE(r.summary.touches_bbox);
  EXPECT_TRUE(r.summary.CutAboveTheFloor());
  for (const auto& p : r.mesh.positions) ASSERT_TRUE(p.allFinite());
}

TEST(VisualHullTest, BoxCutsTheHullAndClosesIt) {
  const CapsuleScene scene = HumanLikeScene();
  const core::Rig rig = MakeRingRig(SmallStudio());
  HullOptions options;
  options.voxel_size = 0.02;
  options.bbox = Box{Eigen::Vector3d(-0.6, -0.6, -0.05), Eigen::Vector3d(0.6, 0.6, 1.0)};
  const HullResult r = ComputeVisualHull(rig, RenderMasks(rig, scene), options);
  ExpectWatertight(r.mesh, "cut");
  EXPECT_TRUE(r.summary.touches_bbox);
  EXPECT_LE(r.mesh.Bounds().second.z(), 1.0 + 1e-4);
  EXPECT_GT(r.mesh.Bounds().second.z(), 0.97);
}

// The work follows the surface: halving the voxel multiplies the tests by
// about four (area), far from eight (volume).
TEST(VisualHullTest, WorkGrowsWithTheSurface) {
  const CapsuleScene scene = HumanLikeScene();
  const core::Rig rig = MakeRingRig(SmallStudio());
  const std::vector<cv::Mat> masks = RenderMasks(rig, scene);
  std::vector<double> work;
  for (double voxel : {0.04, 0.02, 0.01}) {
    HullOptions options;
    options.voxel_size = voxel;
    options.bbox = Around(scene, 0.05);
    const HullResult r = ComputeVisualHull(rig, masks, options);
    work.push_back(static_cast<double>(r.summary.point_tests + r.summary.cell_tests));
    if (voxel == 0.01) {
      // Blocks tested: a thin shell of the (tight) box.
      const double blocks = static_cast<double>(r.summary.grid.prod()) / 8;
      EXPECT_LT(r.summary.levels.back().visited, 0.25 * blocks);
    }
  }
  for (size_t i = 1; i < work.size(); ++i) {
    spdlog::info("work ratio per halving: {:.2f}", work[i] / work[i - 1]);
    EXPECT_LT(work[i] / work[i - 1], 5.5);
    EXPECT_GT(work[i] / work[i - 1], 2.5);
  }
}

TEST(VisualHullTest, BadInputIsAClearError) {
  RingRigOptions ro;
  ro.width = 160;
  ro.height_px = 120;
  ro.focal_px = 110;
  ro.ring_cameras = 4;
  core::Rig rig = MakeRingRig(ro);
  const CapsuleScene scene{{{Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, 1.2), 0.2}}};
  std::vector<cv::Mat> masks = RenderMasks(rig, scene);
  HullOptions options;
  options.voxel_size = 0.05;
  options.bbox = Box{Eigen::Vector3d(-0.5, -0.5, 0.5), Eigen::Vector3d(0.5, 0.5, 1.7)};
  VisualHull hull(rig, options);
  EXPECT_GT(hull.Compute(masks).mesh.num_triangles(), 0);

  auto fewer = masks;
  fewer.pop_back();
  core::ExpectInputError([&] { hull.Compute(fewer); }, "4 masks for 5 cameras");
  auto missing = masks;
  missing[2] = cv::Mat();
  core::ExpectInputError([&] { hull.Compute(missing); }, "camera 'cam02' has no mask");
  auto small = masks;
  cv::resize(masks[1], small[1], cv::Size(80, 60));
  core::ExpectInputError([&] { hull.Compute(small); },
                         "'cam01' is 80x60 but the camera is 160x120");
  auto colour = masks;
  cv::cvtColor(masks[0], colour[0], cv::COLOR_GRAY2BGR);
  core::ExpectInputError([&] { hull.Compute(colour); },
                         "'cam00' must be 8-bit single-channel");

  // A camera looking away from the box.
  core::Rig away = rig;
  const Eigen::Vector3d c = away.cameras[1].CentreInWorld();
  away.cameras[1].R = core::LookAtRotation(c, c + (c - Eigen::Vector3d(0, 0, 1)));
  away.cameras[1].t = -away.cameras[1].R * c;
  VisualHull blind(away, options);
  core::ExpectInputError([&] { blind.Compute(masks); }, "cam01");
  options.allow_blind_cameras = true;
  VisualHull tolerant(away, options);
  EXPECT_GT(tolerant.Compute(masks).mesh.num_triangles(), 0);

  // A voxel far too small for the box.
  HullOptions tiny_voxel = options;
  tiny_voxel.voxel_size = 1e-4;
  VisualHull huge(rig, tiny_voxel);
  core::ExpectInputError([&] { huge.Compute(masks); }, "use a larger voxel");

  // One camera sees nothing: the hull is empty, flagged, not an error.
  auto black = masks;
  black[3].setTo(0);
  const HullResult empty = hull.Compute(black);
  EXPECT_TRUE(empty.summary.empty);
  EXPECT_EQ(empty.mesh.num_triangles(), 0);
  // Also with the automatic box.
  HullOptions auto_options;
  auto_options.voxel_size = 0.05;
  VisualHull automatic(rig, auto_options);
  const HullResult empty_auto = automatic.Compute(black);
  EXPECT_TRUE(empty_auto.summary.empty);
  EXPECT_EQ(empty_auto.mesh.num_triangles(), 0);
}

TEST(ParseBoxTest, GoodAndBad) {
  const Box b = ParseBox("-1,-1.5,0,1,1.5,2.2");
  EXPECT_DOUBLE_EQ(b.min.y(), -1.5);
  EXPECT_DOUBLE_EQ(b.max.z(), 2.2);
  core::ExpectInputError([] { ParseBox("1,2,3"); }, "x0,y0,z0,x1,y1,z1");
  core::ExpectInputError([] { ParseBox("0,0,0,1,1,x"); }, "x0,y0,z0,x1,y1,z1");
  core::ExpectInputError([] { ParseBox("0,0,0,1,-1,1"); }, "y0 < y1");
}

}  // namespace
}  // namespace studio4d::hull
