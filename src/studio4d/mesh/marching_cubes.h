// Marching cubes (Lorensen & Cline, "Marching Cubes: A High Resolution 3D
// Surface Construction Algorithm", SIGGRAPH 1987) with a case table that is
// topologically consistent by construction, so every output is a closed,
// oriented 2-manifold.
//
// The 256-case table is not typed in: it is generated at start-up from one
// rule. On each cube face the surface crosses the edges whose end corners
// differ; on a face with four crossings (the "ambiguous face" of Dürst 1988 /
// Nielson & Hamann 1991) the inside corners are always kept apart. Because the
// rule looks only at the four corners of a face, the two cells sharing a face
// draw the same segments on it, which is what closes the surface. The face
// segments chain into closed cycles on the cube boundary, and each cycle is
// triangulated as a disk: as a fan when no fan diagonal joins two points of one
// face (such a diagonal could be drawn again by the neighbour cell and make an
// edge with four triangles), otherwise around an extra vertex at the cycle's
// centroid. Every crossing point then has one disk in each of the four cells
// around its grid edge, and those disks close up into a single fan: the
// vertex is manifold. Cycles are oriented so that triangles are
// counter-clockwise seen from outside (from the inside corners' side towards
// the outside ones).
//
// Corner numbering: corner c sits at (c & 1, (c >> 1) & 1, (c >> 2) & 1).
// Edge e runs along axis kMcEdgeAxis[e] from corner kMcEdgeCorners[e][0]
// (the lower one) to kMcEdgeCorners[e][1]. Case index: bit c set when corner c
// is inside.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "studio4d/mesh/mesh.h"

namespace studio4d::mesh {

inline constexpr std::array<std::array<int, 2>, 12> kMcEdgeCorners = {{
    {0, 1},
    {2, 3},
    {4, 5},
    {6, 7},  // along x
    {0, 2},
    {1, 3},
    {4, 6},
    {5, 7},  // along y
    {0, 4},
    {1, 5},
    {2, 6},
    {3, 7},  // along z
}};
inline constexpr std::array<int, 12> kMcEdgeAxis = {0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2};

// One cube configuration: closed cycles of crossed edges and their triangles.
struct McCase {
  // Triangles; a slot < 12 is the crossing point on that cube edge, a slot
  // 12 + p is the centroid of cycle p (only when a fan would not be safe).
  std::vector<std::array<uint8_t, 3>> triangles;
  // Cycles as lists of edges, in the orientation of the triangles.
  std::vector<std::vector<uint8_t>> cycles;
  // Per cycle: whether its triangles use its centroid.
  std::vector<bool> cycle_uses_centroid;
  // True when some triangle uses a centroid slot.
  bool uses_centroids = false;
};

// The 256 cases, built once (thread-safe) on first use.
const std::array<McCase, 256>& McCaseTable();

struct MarchingCubesOptions {
  // The iso level: a corner is inside when its value is below it (signed
  // distance convention: negative inside). Default 0.
  float iso = 0.0f;
  // Crossing points are kept at least this fraction of an edge away from its
  // corners, so that no triangle collapses to zero area. Default 1e-3;
  // must lie in [0, 0.5).
  float min_edge_fraction = 1e-3f;
  // Compute area-weighted vertex normals. Default true.
  bool compute_normals = true;
  void Check() const;
};

// A dense scalar volume: values at grid corners, x fastest, then y, then z.
// Corner (i, j, k) sits at origin + voxel * (i, j, k).
struct ScalarVolume {
  Eigen::Vector3i dims = Eigen::Vector3i::Zero();
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double voxel = 1.0;
  std::vector<float> values;
  float at(int i, int j, int k) const {
    return values[(static_cast<size_t>(k) * dims.y() + j) * dims.x() + i];
  }
  void Check() const;
};

// Extracts the iso-surface of a dense volume. Corners beyond the grid count as
// outside, so the mesh is closed even where the inside reaches the border.
// Crossing points sit at the linear interpolation of the values along each
// edge; vertices are shared between cells.
Mesh MarchingCubes(const ScalarVolume& volume, const MarchingCubesOptions& options = {});

}  // namespace studio4d::mesh
