// Marching cubes tests: the generated table is consistent, and every output on
// exhaustive small configurations, random volumes and analytic shapes is a
// closed, oriented 2-manifold with the expected genus and accuracy.
#include "studio4d/mesh/marching_cubes.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "studio4d/core/error.h"
#include "studio4d/mesh/topology.h"

namespace studio4d::mesh {
namespace {

ScalarVolume MakeVolume(int nx, int ny, int nz) {
  ScalarVolume v;
  v.dims = {nx, ny, nz};
  v.values.assign(static_cast<size_t>(nx) * ny * nz, 1.0f);
  return v;
}

template <typename F>
ScalarVolume SampleField(int n, double voxel, const Eigen::Vector3d& origin, F f) {
  ScalarVolume v = MakeVolume(n, n, n);
  v.voxel = voxel;
  v.origin = origin;
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        v.values[(static_cast<size_t>(k) * n + j) * n + i] =
            static_cast<float>(f(origin + voxel * Eigen::Vector3d(i, j, k)));
      }
    }
  }
  return v;
}

void ExpectWatertight(const Mesh& mesh, const std::string& what) {
  const TopologyReport r = AnalyzeTopology(mesh);
  ASSERT_TRUE(r.IsClosedManifold()) << what << ": " << r.ToString();
  if (mesh.num_triangles() > 0) {
    ASSERT_GT(SignedVolume(mesh), 0) << what << ": inward orientation";
  }
}

TEST(MarchingCubesTest, TableCoversCrossedEdgesOnce) {
  const auto& table = McCaseTable();
  EXPECT_TRUE(table[0].triangles.empty());
  EXPECT_TRUE(table[255].triangles.empty());
  int centroid_cases = 0;
  for (int index = 0; index < 256; ++index) {
    std::array<int, 12> seen{};
    for (const auto& cycle : table[index].cycles) {
      for (uint8_t e : cycle) ++seen[e];
    }
    for (int e = 0; e < 12; ++e) {
      const bool crossed =
          ((index >> kMcEdgeCorners[e][0]) & 1) != ((index >> kMcEdgeCorners[e][1]) & 1);
      EXPECT_EQ(seen[e], crossed ? 1 : 0) << "case " << index << " edge " << e;
    }
    centroid_cases += table[index].uses_centroids;
  }
  // Only configurations with an ambiguous face can need a centroid.
  EXPECT_LT(centroid_cases, 128);
}

// Every configuration of two neighbouring cubes along each axis (4096 each):
// the shared face must close the surface.
TEST(MarchingCubesTest, ExhaustiveTwoCellConfigurations) {
  for (int axis = 0; axis < 3; ++axis) {
    Eigen::Vector3i dims(2, 2, 2);
    dims[axis] = 3;
    for (int bits = 0; bits < 4096; ++bits) {
      ScalarVolume v = MakeVolume(dims.x(), dims.y(), dims.z());
      for (int c = 0; c < 12; ++c) v.values[c] = (bits >> c) & 1 ? -1.0f : 1.0f;
      ExpectWatertight(MarchingCubes(v),
                       "axis " + std::to_string(axis) + " bits " + std::to_string(bits));
      if (HasFatalFailure()) return;
    }
  }
}

TEST(MarchingCubesTest, RandomVolumesAreClosedManifolds) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 3 + trial % 6;
    const double p_inside = 0.15 + 0.7 * (trial % 11) / 10.0;
    std::bernoulli_distribution coin(p_inside);
    std::uniform_real_distribution<float> value(0.05f, 1.0f);
    ScalarVolume v = MakeVolume(n, n + 1, n + 2);
    // Mix binary and graded values so crossings are not all at midpoints.
    for (auto& x : v.values) x = (coin(rng) ? -1.0f : 1.0f) * value(rng);
    ExpectWatertight(MarchingCubes(v), "trial " + std::to_string(trial));
    if (HasFatalFailure()) return;
  }
}

TEST(MarchingCubesTest, SphereIsAccurateWithOutwardNormals) {
  const Eigen::Vector3d centre(0.3, -0.2, 0.1);
  const double radius = 10.0;
  const ScalarVolume v =
      SampleField(28, 1.0, Eigen::Vector3d(-13.5, -13.5, -13.5),
                  [&](const Eigen::Vector3d& p) { return (p - centre).norm() - radius; });
  const Mesh mesh = MarchingCubes(v);
  ExpectWatertight(mesh, "sphere");
  const TopologyReport r = AnalyzeTopology(mesh);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.genus, 0);
  ASSERT_TRUE(mesh.has_normals());
  double max_error = 0;
  for (int i = 0; i < mesh.num_vertices(); ++i) {
    const Eigen::Vector3d p = mesh.positions[i].cast<double>();
    max_error = std::max(max_error, std::abs((p - centre).norm() - radius));
    EXPECT_GT(mesh.normals[i].cast<double>().dot((p - centre).normalized()), 0.9);
  }
  // Linear interpolation of an exact distance: a small fraction of a voxel.
  EXPECT_LT(max_error, 0.02);
  EXPECT_NEAR(SignedVolume(mesh), 4.0 / 3.0 * M_PI * radius * radius * radius,
              0.01 * 4.0 / 3.0 * M_PI * radius * radius * radius);
}

TEST(MarchingCubesTest, TorusHasGenusOne) {
  const double big = 8.0, small = 3.0;
  const ScalarVolume v = SampleField(26, 1.0, Eigen::Vector3d(-12.5, -12.5, -12.5),
                                     [&](const Eigen::Vector3d& p) {
                                       const double q = std::hypot(p.x(), p.y()) - big;
                                       return std::hypot(q, p.z()) - small;
                                     });
  const Mesh mesh = MarchingCubes(v);
  ExpectWatertight(mesh, "torus");
  const TopologyReport r = AnalyzeTopology(mesh);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.genus, 1);
  EXPECT_EQ(r.euler_characteristic, 0);
}

TEST(MarchingCubesTest, InsideTouchingTheBorderIsClosedByPadding) {
  ScalarVolume v = MakeVolume(4, 5, 6);
  for (auto& x : v.values) x = -1.0f;
  const Mesh mesh = MarchingCubes(v);
  ExpectWatertight(mesh, "full");
  EXPECT_EQ(AnalyzeTopology(mesh).components, 1);
  // The box [0,3]x[0,4]x[0,5] up to the edge fraction.
  EXPECT_NEAR(SignedVolume(mesh), 3.0 * 4.0 * 5.0, 0.1);
}

TEST(MarchingCubesTest, EmptyAndBadInput) {
  const ScalarVolume empty = MakeVolume(3, 3, 3);
  EXPECT_EQ(MarchingCubes(empty).num_triangles(), 0);
  ScalarVolume bad = MakeVolume(3, 3, 3);
  bad.values.pop_back();
  EXPECT_THROW(MarchingCubes(bad), Error);
  MarchingCubesOptions options;
  options.min_edge_fraction = 0.6f;
  EXPECT_THROW(MarchingCubes(empty, options), Error);
}

}  // namespace
}  // namespace studio4d::mesh
