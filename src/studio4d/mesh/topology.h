// Topology report of a triangle mesh: is it a closed, oriented 2-manifold, and
// what are its components, Euler characteristic and genus. Every stage that
// produces or edits meshes (marching cubes, cleanup, decimation) checks its
// output with it in tests.
//
// Definitions follow the usual combinatorial ones (e.g. Botsch et al.,
// "Polygon Mesh Processing", ch. 1): an edge is manifold when exactly two
// triangles share it (one when it is a boundary edge), a vertex is manifold
// when its incident triangles form a single fan connected through shared
// edges, and the orientation is consistent when the two triangles of every
// manifold edge traverse it in opposite directions. For a closed orientable
// surface the Euler characteristic V - E + F equals 2 - 2g per component.
#pragma once

#include <string>
#include <vector>

#include "studio4d/mesh/mesh.h"

namespace studio4d::mesh {

struct TopologyReport {
  int num_vertices = 0;  // referenced by at least one triangle
  int num_unreferenced_vertices = 0;
  int num_triangles = 0;
  int num_edges = 0;              // undirected
  int boundary_edges = 0;         // shared by one triangle
  int non_manifold_edges = 0;     // shared by three or more triangles
  int non_manifold_vertices = 0;  // incident triangles form more than one fan
  int inconsistent_edges = 0;     // two triangles traverse it the same way
  int degenerate_triangles = 0;   // a vertex index repeated
  int duplicate_triangles = 0;    // same vertex set as an earlier triangle
  int components = 0;             // connected through shared vertices
  int euler_characteristic = 0;   // V - E + F over referenced vertices
  // Sum over components of (2 - chi) / 2; meaningful when IsClosedManifold().
  int genus = 0;

  bool closed() const { return boundary_edges == 0; }
  bool manifold() const {
    return non_manifold_edges == 0 && non_manifold_vertices == 0 &&
           degenerate_triangles == 0 && duplicate_triangles == 0;
  }
  bool oriented() const { return inconsistent_edges == 0; }
  // Watertight: closed, 2-manifold and consistently oriented.
  bool IsClosedManifold() const { return closed() && manifold() && oriented(); }
  // One line for logs and test failures.
  std::string ToString() const;
};

// With `defect_vertices`, also the vertices where the mesh is not a closed
// oriented 2-manifold, ascending: those whose triangles form more than one
// fan (both ends of every edge shared by three or more triangles are among
// them) and the ends of boundary and inconsistent edges.
TopologyReport AnalyzeTopology(const Mesh& mesh,
                               std::vector<int>* defect_vertices = nullptr);

// Signed volume enclosed by the triangles (divergence theorem). Positive for a
// closed mesh whose triangles are counter-clockwise seen from outside.
double SignedVolume(const Mesh& mesh);

}  // namespace studio4d::mesh
