// Tests of mesh cleanup: component filtering, Taubin smoothing on a noisy
// sphere, decimation accuracy, welding.
#include "studio4d/mesh/cleanup.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "studio4d/core/error.h"
#include "studio4d/mesh/mesh_test_util.h"

namespace studio4d::mesh {
namespace {

using testing::MakeCube;
using testing::MakeUvSphere;
using testing::SphereOptions;
using testing::Volume;

// Appends `b` to `a` (vertex indices shifted).
void Append(Mesh* a, const Mesh& b) {
  const int offset = a->num_vertices();
  a->positions.insert(a->positions.end(), b.positions.begin(), b.positions.end());
  a->normals.insert(a->normals.end(), b.normals.begin(), b.normals.end());
  a->colors.insert(a->colors.end(), b.colors.begin(), b.colors.end());
  a->corner_uvs.insert(a->corner_uvs.end(), b.corner_uvs.begin(), b.corner_uvs.end());
  for (const Eigen::Vector3i& t : b.triangles) {
    a->triangles.push_back(t + Eigen::Vector3i::Constant(offset));
  }
}

Mesh Sphere(int rings, int segments, float radius, const Eigen::Vector3f& center) {
  SphereOptions o;
  o.rings = rings;
  o.segments = segments;
  o.radius = radius;
  o.center = center;
  o.colors = true;
  return MakeUvSphere(o);
}

// RMS of |p - center| - radius over the vertices.
double RadiusRms(const Mesh& m, double radius) {
  double sum = 0;
  for (const Eigen::Vector3f& p : m.positions) {
    const double e = p.cast<double>().norm() - radius;
    sum += e * e;
  }
  return std::sqrt(sum / m.positions.size());
}

TEST(CleanupTest, RemovesSmallComponentsByTriangleCount) {
  const Mesh big = Sphere(16, 32, 1.0f, Eigen::Vector3f::Zero());  // 960 triangles
  Mesh mesh;
  Append(&mesh, Sphere(4, 8, 0.1f, Eigen::Vector3f(3, 0, 0)));  // 48
  Append(&mesh, big);
  Append(&mesh, Sphere(3, 6, 0.05f, Eigen::Vector3f(0, 3, 0)));  // 24
  ComponentFilterOptions options;
  options.min_triangles = 100;
  options.min_area_fraction = 0;
  const ComponentFilterStats stats = RemoveSmallComponents(&mesh, options);
  EXPECT_EQ(stats.components, 3);
  EXPECT_EQ(stats.components_removed, 2);
  EXPECT_EQ(stats.triangles_removed, 48 + 24);
  EXPECT_EQ(stats.vertices_removed, (2 + 3 * 8) + (2 + 2 * 6));
  // What is left is the big sphere, in its order, attributes in step.
  testing::ExpectMeshesNear(big, mesh, 0, 0, 0);
}

TEST(CleanupTest, RemovesSmallComponentsByAreaAndKeepsLargest) {
  Mesh mesh = Sphere(16, 32, 1.0f, Eigen::Vector3f::Zero());
  Append(&mesh, Sphere(16, 32, 0.5f, Eigen::Vector3f(3, 0, 0)));  // 1/4 of its area
  Append(&mesh, Sphere(16, 32, 0.1f, Eigen::Vector3f(0, 3, 0)));  // 1/100: 0.8% of all
  Mesh by_area = mesh;
  ComponentFilterStats stats = RemoveSmallComponents(&by_area);  // default 1%
  EXPECT_EQ(stats.components_removed, 1);
  EXPECT_EQ(by_area.num_triangles(), 2 * 960);
  EXPECT_NEAR(by_area.positions.back().x(), 3.0f, 1e-6);

  ComponentFilterOptions largest;
  largest.keep_largest_only = true;
  stats = RemoveSmallComponents(&mesh, largest);
  EXPECT_EQ(stats.components_removed, 2);
  EXPECT_EQ(mesh.num_triangles(), 960);
  for (const Eigen::Vector3f& p : mesh.positions) EXPECT_NEAR(p.norm(), 1.0f, 1e-5);
}

TEST(CleanupTest, ComponentsJoinThroughASingleSharedVertexAndKeepUvs) {
  Mesh mesh;
  mesh.positions = {{0, 0, 0},  {1, 0, 0}, {0, 1, 0}, {-1, 0, 0},
                    {0, -1, 0}, {5, 5, 5}, {6, 5, 5}, {5, 6, 5}};
  mesh.triangles = {{0, 1, 2}, {5, 6, 7}, {0, 3, 4}};  // 0 joins the first and last
  for (int c = 0; c < 9; ++c) mesh.corner_uvs.emplace_back(c * 0.1f, 0);
  ComponentFilterOptions options;
  options.min_triangles = 2;
  options.min_area_fraction = 0;
  const ComponentFilterStats stats = RemoveSmallComponents(&mesh, options);
  EXPECT_EQ(stats.components, 2);
  EXPECT_EQ(stats.triangles_removed, 1);
  ASSERT_EQ(mesh.num_triangles(), 2);
  EXPECT_EQ(mesh.num_vertices(), 5);
  EXPECT_EQ(mesh.triangles[1], Eigen::Vector3i(0, 3, 4));
  ASSERT_EQ(mesh.corner_uvs.size(), 6u);
  EXPECT_FLOAT_EQ(mesh.corner_uvs[3].x(), 0.6f);
}

TEST(CleanupTest, TaubinReducesNoiseAndKeepsVolume) {
  Mesh mesh = MakeUvSphere(48, 96);
  const double clean_volume = Volume(mesh);
  std::mt19937 rng(11);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  for (Eigen::Vector3f& p : mesh.positions) p += p.normalized() * noise(rng);
  const double noisy_rms = RadiusRms(mesh, 1.0);
  const double noisy_volume = Volume(mesh);
  ASSERT_GT(noisy_rms, 0.009);

  Mesh smoothed = mesh;
  TaubinSmooth(&smoothed);
  const double smoothed_rms = RadiusRms(smoothed, 1.0);
  EXPECT_LT(smoothed_rms, 0.5 * noisy_rms) << noisy_rms << " -> " << smoothed_rms;
  // Measured: RMS 0.0100 -> 0.0038, volume +0.2%.
  EXPECT_NEAR(Volume(smoothed) / noisy_volume, 1.0, 0.01);
  EXPECT_NEAR(Volume(smoothed) / clean_volume, 1.0, 0.01);
  // Normals follow the new surface: close to radial again on average (the
  // slivers at the poles stay rough).
  double mean_cosine = 0;
  for (int v = 0; v < smoothed.num_vertices(); ++v) {
    mean_cosine += smoothed.normals[v].dot(smoothed.positions[v].normalized());
  }
  EXPECT_GT(mean_cosine / smoothed.num_vertices(), 0.99);

  // Four times the iterations: the volume grows slowly (measured +0.8%; the
  // pass band amplifies the lowest frequencies a little) but stays close.
  Mesh more = mesh;
  TaubinOptions options;
  options.iterations = 40;
  TaubinSmooth(&more, options);
  EXPECT_NEAR(Volume(more) / noisy_volume, 1.0, 0.015);
}

// Taubin's steps written plainly: each vertex's distinct edge neighbours in
// ascending order, summed in double.
std::vector<Eigen::Vector3d> PlainTaubin(const Mesh& mesh, const TaubinOptions& options) {
  const int n = mesh.num_vertices();
  std::vector<std::vector<int>> neighbours(n);
  for (const Eigen::Vector3i& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      neighbours[t[k]].push_back(t[(k + 1) % 3]);
      neighbours[t[(k + 1) % 3]].push_back(t[k]);
    }
  }
  for (std::vector<int>& row : neighbours) {
    std::sort(row.begin(), row.end());
    row.erase(std::unique(row.begin(), row.end()), row.end());
  }
  std::vector<Eigen::Vector3d> p(n), next(n);
  for (int v = 0; v < n; ++v) p[v] = mesh.positions[v].cast<double>();
  for (int i = 0; i < options.iterations; ++i) {
    for (const double factor : {options.lambda, options.mu}) {
      for (int v = 0; v < n; ++v) {
        if (neighbours[v].empty()) {  // an isolated vertex stays
          next[v] = p[v];
          continue;
        }
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (int u : neighbours[v]) mean += p[u];
        mean /= static_cast<double>(neighbours[v].size());
        next[v] = p[v] + factor * (mean - p[v]);
      }
      p.swap(next);
    }
  }
  return p;
}

TEST(CleanupTest, TaubinIsThePlainStepsBitForBitWithHighValencePoles) {
  // The poles of a UV sphere have as many neighbours as it has segments: 12
  // take the wide rows, 24 the full ones, the rest of the vertices the
  // 8-slot rows; and an isolated vertex stays where it is.
  Mesh mesh = MakeUvSphere(12, 24);
  Mesh twelve = MakeUvSphere(6, 12);
  for (Eigen::Vector3f& p : twelve.positions) p += Eigen::Vector3f(3, 0, 0);
  Append(&mesh, twelve);
  mesh.positions.emplace_back(0, 5, 0);
  if (mesh.has_normals()) mesh.normals.emplace_back(0, 1, 0);
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0.0f, 0.02f);
  for (Eigen::Vector3f& p : mesh.positions) p += p.normalized() * noise(rng);
  TaubinOptions options;
  options.iterations = 7;
  options.update_normals = false;
  const std::vector<Eigen::Vector3d> plain = PlainTaubin(mesh, options);

  Mesh smoothed = mesh;
  int calls = 0;
  options.constrain_every = 3;
  options.constrain = [&](const std::vector<Eigen::Vector3d>& before,
                          std::vector<Eigen::Vector3d>* after) {
    // The callback sees the mesh's vertices, no padding, and may leave them.
    EXPECT_EQ(static_cast<int>(before.size()), mesh.num_vertices());
    EXPECT_EQ(static_cast<int>(after->size()), mesh.num_vertices());
    ++calls;
  };
  TaubinSmooth(&smoothed, options);
  EXPECT_EQ(calls, 3);  // after pairs 3, 6 and the last
  ASSERT_EQ(smoothed.num_vertices(), mesh.num_vertices());
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    ASSERT_EQ(smoothed.positions[v], plain[v].cast<float>()) << "vertex " << v;
  }
  EXPECT_EQ(smoothed.positions.back(), mesh.positions.back());
}

TEST(CleanupTest, TaubinOptionsCheckNamesField) {
  TaubinOptions options;
  options.mu = -0.4;  // not below -lambda: no pass band
  try {
    options.Check();
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("TaubinOptions::mu"), std::string::npos);
  }
  ComponentFilterOptions filter;
  filter.min_area_fraction = 2;
  EXPECT_THROW(filter.Check(), Error);
  DecimateOptions decimate;
  decimate.target_triangles = 0;
  EXPECT_THROW(decimate.Check(), Error);
}

TEST(CleanupTest, DecimateHitsTargetAndStaysNearSurface) {
  Mesh mesh = MakeUvSphere(100, 200, /*colors=*/true);
  const int before = mesh.num_triangles();  // 39800
  DecimateOptions options;
  options.target_triangles = 4000;
  const DecimateStats stats = Decimate(&mesh, options);
  EXPECT_EQ(stats.triangles_before, before);
  EXPECT_EQ(stats.triangles_after, mesh.num_triangles());
  EXPECT_EQ(stats.vertices_after, mesh.num_vertices());
  EXPECT_NEAR(mesh.num_triangles(), 4000, 0.05 * 4000);
  EXPECT_LT(mesh.num_vertices(), stats.vertices_before / 5);
  EXPECT_EQ(mesh.colors.size(), mesh.positions.size());
  mesh.Check();
  // The surviving vertices are original ones, on the sphere; the surface
  // between them sags inwards. Measured with meshoptimizer 0.18: 0.0039 at
  // the worst centroid, 0.0022 m reported by the simplifier, volume -0.4%.
  // The bounds leave room for other versions; a broken collapse (wrong
  // vertex order, say) is off by order 1.
  double worst = 0;
  for (const Eigen::Vector3f& p : mesh.positions) {
    worst = std::max<double>(worst, std::abs(p.norm() - 1.0));
  }
  EXPECT_LT(worst, 1e-5);
  double worst_centroid = 0;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3f c =
        (mesh.positions[t[0]] + mesh.positions[t[1]] + mesh.positions[t[2]]) / 3;
    worst_centroid = std::max<double>(worst_centroid, 1.0 - c.norm());
  }
  EXPECT_LT(worst_centroid, 0.006);
  EXPECT_GT(stats.error, 0.0);
  EXPECT_LT(stats.error, 0.02);  // metres, the default limit on a 2 m extent
  // Still closed and outward: the volume is near the sphere's.
  EXPECT_NEAR(Volume(mesh) / (4.0 / 3.0 * std::numbers::pi), 1.0, 0.01);
}

// Collapses chosen on other positions: the same triangles as decimating a
// mesh at those positions, but on the mesh's own vertices, unmoved.
TEST(CleanupTest, DecimateChoosesCollapsesOnGivenPositionsAndKeepsItsOwn) {
  const Mesh sphere = MakeUvSphere(40, 80);
  // A squashed copy: another quadric error, so other collapses.
  std::vector<Eigen::Vector3f> squashed = sphere.positions;
  for (Eigen::Vector3f& p : squashed) p.z() *= 0.3f;
  Mesh at_squashed = sphere;
  at_squashed.positions = squashed;
  DecimateOptions options;
  options.target_triangles = 800;
  Decimate(&at_squashed, options);
  Mesh guided = sphere;
  Decimate(&guided, options, &squashed);
  ASSERT_EQ(guided.triangles, at_squashed.triangles);
  ASSERT_EQ(guided.num_vertices(), at_squashed.num_vertices());
  for (int v = 0; v < guided.num_vertices(); ++v) {
    // On the unit sphere, where the squashed copy's vertices are not.
    EXPECT_NEAR(guided.positions[v].norm(), 1.0f, 1e-5f);
    EXPECT_FLOAT_EQ(guided.positions[v].x(), at_squashed.positions[v].x());
  }
  Mesh plain = sphere;
  Decimate(&plain, options);
  EXPECT_NE(plain.triangles, guided.triangles);
  std::vector<Eigen::Vector3f> too_few(10);
  Mesh bad = sphere;
  EXPECT_THROW(Decimate(&bad, options, &too_few), Error);
}

TEST(CleanupTest, DecimateLeavesSmallMeshesAndRejectsTexturedOnes) {
  Mesh cube = MakeCube();
  const DecimateStats stats = Decimate(&cube);
  EXPECT_EQ(stats.triangles_after, 12);
  EXPECT_EQ(cube.num_triangles(), 12);
  Mesh textured = MakeUvSphere(8, 16, false, true);
  DecimateOptions options;
  options.target_triangles = 10;
  EXPECT_THROW(Decimate(&textured, options), Error);
}

TEST(CleanupTest, WeldMergesEqualPositionsAndDropsDegenerateTriangles) {
  const Mesh cube = MakeCube();
  // Every triangle with its own three vertices, as a triangle soup.
  Mesh soup;
  for (const Eigen::Vector3i& t : cube.triangles) {
    const int base = soup.num_vertices();
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3f p = cube.positions[t[k]];
      if (p.x() == 0) p.x() = -0.0f;  // signed zeros still weld
      soup.positions.push_back(p);
      soup.colors.push_back(Eigen::Vector3f::Constant(k == 0 ? 1.0f : 0.0f));
    }
    soup.triangles.emplace_back(base, base + 1, base + 2);
  }
  // A sliver whose two corners are the same point.
  const int base = soup.num_vertices();
  soup.positions.insert(soup.positions.end(), {{0, 0, 0}, {1, 1, 1}, {1, 1, 1}});
  soup.colors.insert(soup.colors.end(), 3, Eigen::Vector3f::Zero());
  soup.triangles.emplace_back(base, base + 1, base + 2);
  soup.ComputeNormals();

  const WeldStats stats = WeldVertices(&soup);
  EXPECT_EQ(stats.vertices_merged, 36 + 3 - 8);
  EXPECT_EQ(stats.triangles_removed, 1);
  ASSERT_EQ(soup.num_vertices(), 8);
  ASSERT_EQ(soup.num_triangles(), 12);
  soup.Check();
  // Same surface: the volume of the unit cube, and unit normals that point
  // out of it.
  EXPECT_NEAR(Volume(soup), 1.0, 1e-6);
  for (int v = 0; v < 8; ++v) {
    EXPECT_NEAR(soup.normals[v].norm(), 1.0f, 1e-6);
    EXPECT_GT(soup.normals[v].dot(soup.positions[v] - Eigen::Vector3f::Constant(0.5f)),
              0);
    EXPECT_GE(soup.colors[v].x(), 0.0f);
    EXPECT_LE(soup.colors[v].x(), 1.0f);  // an average of 1s and 0s
  }
  Mesh welded_again = soup;
  EXPECT_EQ(WeldVertices(&welded_again).vertices_merged, 0);
}

}  // namespace
}  // namespace studio4d::mesh
