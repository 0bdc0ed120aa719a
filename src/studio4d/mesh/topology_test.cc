// Tests of the topology report and of Mesh::Check on hand-made meshes whose
// answers are known.
#include "studio4d/mesh/topology.h"

#include <algorithm>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "studio4d/core/error.h"

namespace studio4d::mesh {
namespace {

// A unit cube [0,1]^3, 8 vertices, 12 triangles counter-clockwise from outside.
Mesh UnitCube() {
  Mesh m;
  for (int c = 0; c < 8; ++c) m.positions.emplace_back(c & 1, (c >> 1) & 1, (c >> 2) & 1);
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.triangles.emplace_back(q[0], q[1], q[2]);
    m.triangles.emplace_back(q[0], q[2], q[3]);
  }
  return m;
}

Mesh Tetrahedron(const Eigen::Vector3f& offset = Eigen::Vector3f::Zero(), int base = 0) {
  Mesh m;
  m.positions = {offset + Eigen::Vector3f(0, 0, 0), offset + Eigen::Vector3f(1, 0, 0),
                 offset + Eigen::Vector3f(0, 1, 0), offset + Eigen::Vector3f(0, 0, 1)};
  m.triangles = {{base + 0, base + 2, base + 1},
                 {base + 0, base + 1, base + 3},
                 {base + 0, base + 3, base + 2},
                 {base + 1, base + 2, base + 3}};
  return m;
}

TEST(MeshTest, CheckNamesTheFirstTriangleWithAnIndexOutOfRange) {
  Mesh cube = UnitCube();
  EXPECT_NO_THROW(cube.Check());
  for (const int bad : {8, -1, 1 << 30}) {
    Mesh m = cube;
    m.triangles[5][1] = bad;
    m.triangles[9][2] = bad;
    try {
      m.Check();
      ADD_FAILURE() << "index " << bad << " passed";
    } catch (const Error& e) {
      EXPECT_NE(
          std::string(e.what()).find("triangle 5 has vertex index out of range [0, 8)"),
          std::string::npos)
          << e.what();
    }
  }
}

TEST(TopologyTest, ClosedCube) {
  const Mesh cube = UnitCube();
  const TopologyReport r = AnalyzeTopology(cube);
  EXPECT_TRUE(r.IsClosedManifold()) << r.ToString();
  EXPECT_EQ(r.num_vertices, 8);
  EXPECT_EQ(r.num_edges, 18);
  EXPECT_EQ(r.euler_characteristic, 2);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.genus, 0);
  EXPECT_NEAR(SignedVolume(cube), 1.0, 1e-9);
  std::vector<int> defects = {5};  // cleared
  const TopologyReport listed = AnalyzeTopology(cube, &defects);
  EXPECT_EQ(listed.ToString(), r.ToString());
  EXPECT_TRUE(defects.empty());
}

TEST(TopologyTest, OpenMeshHasBoundary) {
  Mesh m = UnitCube();
  m.triangles.pop_back();
  const TopologyReport r = AnalyzeTopology(m);
  EXPECT_FALSE(r.closed());
  EXPECT_EQ(r.boundary_edges, 3);
  EXPECT_TRUE(r.manifold());
  EXPECT_TRUE(r.oriented());
  // The hole's rim: the removed triangle's corners.
  std::vector<int> defects;
  AnalyzeTopology(m, &defects);
  std::vector<int> rim = {UnitCube().triangles.back()[0], UnitCube().triangles.back()[1],
                          UnitCube().triangles.back()[2]};
  std::sort(rim.begin(), rim.end());
  EXPECT_EQ(defects, rim);
}

TEST(TopologyTest, FlippedTriangleIsInconsistent) {
  Mesh m = Tetrahedron();
  std::swap(m.triangles[0][1], m.triangles[0][2]);
  const TopologyReport r = AnalyzeTopology(m);
  EXPECT_TRUE(r.closed());
  EXPECT_EQ(r.inconsistent_edges, 3);
  EXPECT_FALSE(r.IsClosedManifold());
  std::vector<int> defects;
  AnalyzeTopology(m, &defects);
  EXPECT_EQ(defects, (std::vector<int>{0, 1, 2}));
  EXPECT_GT(SignedVolume(Tetrahedron()), 0);
}

TEST(TopologyTest, EdgeWithThreeTriangles) {
  Mesh m = Tetrahedron();
  m.positions.emplace_back(1, 1, 1);
  m.triangles.emplace_back(1, 2, 4);
  const TopologyReport r = AnalyzeTopology(m);
  EXPECT_EQ(r.non_manifold_edges, 1);
  EXPECT_FALSE(r.manifold());
  // Both ends of the shared edge have more than one fan; the new triangle's
  // other edges are open.
  std::vector<int> defects;
  AnalyzeTopology(m, &defects);
  EXPECT_EQ(defects, (std::vector<int>{1, 2, 4}));
}

TEST(TopologyTest, TwoTetrahedraTouchingAtAVertex) {
  // The second tetrahedron's vertex 0 is merged with the first's vertex 3.
  Mesh a = Tetrahedron();
  Mesh b = Tetrahedron(Eigen::Vector3f(0, 0, 1), 4);
  for (int k = 1; k < 4; ++k) a.positions.push_back(b.positions[k]);
  for (auto t : b.triangles) {
    for (int k = 0; k < 3; ++k) t[k] = t[k] == 4 ? 3 : t[k] - 1;
    a.triangles.push_back(t);
  }
  const TopologyReport r = AnalyzeTopology(a);
  EXPECT_TRUE(r.closed());
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.non_manifold_vertices, 1);
  EXPECT_EQ(r.components, 1);
  std::vector<int> defects;
  AnalyzeTopology(a, &defects);
  EXPECT_EQ(defects, (std::vector<int>{3}));
}

TEST(TopologyTest, ComponentsAndGenusAdd) {
  Mesh m = UnitCube();
  const Mesh t = Tetrahedron(Eigen::Vector3f(3, 0, 0), 8);
  m.positions.insert(m.positions.end(), t.positions.begin(), t.positions.end());
  m.triangles.insert(m.triangles.end(), t.triangles.begin(), t.triangles.end());
  m.positions.emplace_back(9, 9, 9);  // unreferenced
  const TopologyReport r = AnalyzeTopology(m);
  EXPECT_TRUE(r.IsClosedManifold());
  EXPECT_EQ(r.components, 2);
  EXPECT_EQ(r.euler_characteristic, 4);
  EXPECT_EQ(r.genus, 0);
  EXPECT_EQ(r.num_unreferenced_vertices, 1);
}

TEST(TopologyTest, DegenerateAndDuplicateTriangles) {
  Mesh m = UnitCube();
  m.triangles.push_back(m.triangles[0]);
  m.triangles.emplace_back(0, 0, 1);
  const TopologyReport r = AnalyzeTopology(m);
  EXPECT_EQ(r.duplicate_triangles, 1);
  EXPECT_EQ(r.degenerate_triangles, 1);
  EXPECT_FALSE(r.manifold());
}

}  // namespace
}  // namespace studio4d::mesh
