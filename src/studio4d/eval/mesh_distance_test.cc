// Tests of the surface distances on shapes with known answers.
#include "studio4d/eval/mesh_distance.h"

#include <gtest/gtest.h>

namespace studio4d::eval {
namespace {

// A UV sphere of radius r centred at c (closed, outward).
mesh::Mesh Sphere(double r, const Eigen::Vector3d& c, int rings = 48, int segments = 96) {
  mesh::Mesh m;
  m.positions.push_back((c + Eigen::Vector3d(0, 0, r)).cast<float>());
  for (int i = 1; i < rings; ++i) {
    const double theta = M_PI * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double phi = 2 * M_PI * j / segments;
      m.positions.push_back(
          (c + r * Eigen::Vector3d(std::sin(theta) * std::cos(phi),
                                   std::sin(theta) * std::sin(phi), std::cos(theta)))
              .cast<float>());
    }
  }
  m.positions.push_back((c - Eigen::Vector3d(0, 0, r)).cast<float>());
  auto v = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  const int last = m.num_vertices() - 1;
  for (int j = 0; j < segments; ++j) m.triangles.emplace_back(0, v(1, j), v(1, j + 1));
  for (int i = 1; i < rings - 1; ++i) {
    for (int j = 0; j < segments; ++j) {
      m.triangles.emplace_back(v(i, j), v(i + 1, j), v(i + 1, j + 1));
      m.triangles.emplace_back(v(i, j), v(i + 1, j + 1), v(i, j + 1));
    }
  }
  for (int j = 0; j < segments; ++j)
    m.triangles.emplace_back(last, v(rings - 1, j + 1), v(rings - 1, j));
  return m;
}

TEST(MeshDistance, PointTriangleDistanceInEveryRegion) {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  EXPECT_NEAR(PointTriangleDistance({0.2, 0.2, 0.5}, a, b, c), 0.5, 1e-12);  // face
  EXPECT_NEAR(PointTriangleDistance({-1, -1, 0}, a, b, c), std::sqrt(2.0),
              1e-12);                                                     // vertex a
  EXPECT_NEAR(PointTriangleDistance({2, 0, 0}, a, b, c), 1.0, 1e-12);     // vertex b
  EXPECT_NEAR(PointTriangleDistance({0.5, -2, 0}, a, b, c), 2.0, 1e-12);  // edge ab
  EXPECT_NEAR(PointTriangleDistance({1, 1, 0}, a, b, c), std::sqrt(0.5),
              1e-12);  // edge bc
}

TEST(MeshDistance, ConcentricSpheresAreTheirRadiiApart) {
  const mesh::Mesh inner = Sphere(0.3, {0.1, 0.2, 1.0});
  const mesh::Mesh outer = Sphere(0.32, {0.1, 0.2, 1.0});
  const ChamferReport r = Chamfer(inner, outer);
  // 2 cm apart, less the polygon sag (r (1 - cos(pi/96)) ~ 0.17 mm).
  EXPECT_NEAR(r.a_to_b_mean, 0.02, 4e-4);
  EXPECT_NEAR(r.b_to_a_mean, 0.02, 4e-4);
  EXPECT_LT(r.a_to_b_max, 0.0205);
  const ChamferReport same = Chamfer(inner, inner);
  EXPECT_LT(same.mean(), 1e-6);
  // Beyond the reach distances saturate at it.
  ChamferOptions options;
  options.reach_m = 0.01;
  EXPECT_NEAR(Chamfer(inner, outer, options).a_to_b_max, 0.01, 1e-12);
}

TEST(MeshDistance, SamplesAreOnTheSurfaceAndSpreadByArea) {
  const mesh::Mesh sphere = Sphere(0.5, {0, 0, 0});
  const auto samples = SampleSurface(sphere, 4000, 3);
  int upper = 0;
  for (const auto& p : samples) {
    EXPECT_NEAR(p.norm(), 0.5, 2e-3);
    upper += p.z() > 0;
  }
  EXPECT_NEAR(upper / 4000.0, 0.5, 0.04);
}

}  // namespace
}  // namespace studio4d::eval

namespace studio4d::eval {
namespace {

TEST(NormalErrorTest, FacetsOfACoarseSphereShowAndAFineOneHardly) {
  // The truth: a fine sphere with its exact radial normals.
  const Eigen::Vector3d centre(0.1, 0.2, 1.0);
  mesh::Mesh truth = Sphere(0.3, centre, 96, 192);
  for (const auto& p : truth.positions) {
    truth.normals.push_back((p.cast<double>() - centre).normalized().cast<float>());
  }
  const NormalErrorReport fine = NormalError(Sphere(0.3, centre), truth);
  const NormalErrorReport coarse = NormalError(Sphere(0.3, centre, 8, 16), truth);
  // A 48x96 sphere's facets span 3.75 degrees: a face normal is at most
  // about 2.7 degrees (half the diagonal) from the radius under it.
  EXPECT_LT(fine.median_deg, 2.0);
  EXPECT_LT(fine.p90_deg, 3.0);
  // 8x16: facets of 22.5 degrees, up to about 16 off.
  EXPECT_GT(coarse.median_deg, 4.0);
  EXPECT_LT(coarse.p90_deg, 17.0);
  EXPECT_GT(coarse.samples, 19000);  // all within reach
  // Inside out: everything about 180 degrees off.
  mesh::Mesh flipped = Sphere(0.3, centre);
  for (auto& t : flipped.triangles) std::swap(t[1], t[2]);
  EXPECT_GT(NormalError(flipped, truth).median_deg, 177.0);
}

}  // namespace
}  // namespace studio4d::eval
