// Mesh cleanup between marching cubes and texturing: drop floating blobs
// (RemoveSmallComponents), smooth the voxel staircase without shrinking
// (TaubinSmooth), cut the triangle count for streaming (Decimate), and merge
// duplicated vertices (WeldVertices). Each edits the mesh in place and
// returns counts so that the pipeline can log and report them.
//
// All of them keep the optional per-vertex arrays (normals, colours) in step
// with the vertices and the per-corner UVs in step with the triangles, and
// leave a mesh that passes Mesh::Check.
#pragma once

#include <functional>
#include <vector>

#include <Eigen/Core>

#include "studio4d/mesh/mesh.h"
#include "studio4d/mesh/topology.h"

namespace studio4d::mesh {

// --- Connected components --------------------------------------------------

struct ComponentFilterOptions {
  // Remove components with fewer triangles than this (default 0: no limit).
  int min_triangles = 0;
  // Remove components whose area is below this fraction of the whole mesh's
  // area (default 0.01: a visual hull's floaters, ghost blobs where a few
  // cameras' masks happen to agree, are far smaller than 1% of an actor).
  double min_area_fraction = 0.01;
  // Keep the largest component by area only (default false: a studio may
  // hold several actors or props).
  bool keep_largest_only = false;

  // Throws studio4d::Error naming the bad field.
  void Check() const;
};

struct ComponentFilterStats {
  int components = 0;  // before filtering
  int components_removed = 0;
  int triangles_removed = 0;
  int vertices_removed = 0;
};

// Removes the connected components (triangles connected through shared
// vertices) that fail any of the options' limits, and the vertices only they
// used. The order of what remains is kept. A triangle soup (every triangle
// with its own vertices) is all components of one triangle: WeldVertices
// first.
ComponentFilterStats RemoveSmallComponents(Mesh* mesh,
                                           const ComponentFilterOptions& options = {});

// Removes vertices no triangle uses, keeping the order of the others;
// returns how many went.
int RemoveUnreferencedVertices(Mesh* mesh);

// --- Smoothing --------------------------------------------------------------

// Taubin's lambda|mu smoothing ("A signal processing approach to fair surface
// design", SIGGRAPH 1995): a shrinking Laplacian step (lambda > 0) then an
// inflating one (mu < -lambda), a low-pass filter with pass-band frequency
// k_pb = 1/lambda + 1/mu that removes noise and voxel steps but keeps the
// volume, unlike plain Laplacian smoothing. Umbrella (uniform) weights over
// the edge neighbours of each vertex.
struct TaubinOptions {
  // Number of lambda|mu pairs (default 10: removes marching-cubes steps;
  // more flattens real detail such as fingers and folds).
  int iterations = 10;
  // Shrinking step, in (0, 1) (default 0.5).
  double lambda = 0.5;
  // Inflating step, in (-1, -lambda) (default -0.53: Taubin's own values,
  // k_pb = 0.1).
  double mu = -0.53;
  // Recompute the normals afterwards if the mesh has them (default true).
  bool update_normals = true;
  // Called after every `constrain_every` lambda|mu pairs (and after the
  // last) with the positions before those pairs and after them (per
  // vertex); may move vertices of `after`, e.g. back towards `before` where
  // the pairs left a constraint. Default: none.
  std::function<void(const std::vector<Eigen::Vector3d>& before,
                     std::vector<Eigen::Vector3d>* after)>
      constrain;
  int constrain_every = 1;

  // Throws studio4d::Error naming the bad field.
  void Check() const;
};

// Moves the vertices; the connectivity is unchanged.
void TaubinSmooth(Mesh* mesh, const TaubinOptions& options = {});

// --- Decimation -------------------------------------------------------------

struct DecimateOptions {
  // Triangles wanted (default 50000: a frame the browser viewer streams at
  // 25 fps). Meshes already at or below it are left alone.
  int target_triangles = 50000;
  // Largest deviation allowed, as a fraction of the mesh's extent (default
  // 0.01: 2 cm for a 2 m actor). The simplifier stops short of the target
  // rather than exceed it.
  double max_relative_error = 0.01;
  // Keep the vertices on open borders where they are (default false: a
  // visual hull is closed; set it when decimating a piece of a larger mesh).
  bool lock_border = false;

  // Throws studio4d::Error naming the bad field.
  void Check() const;
};

struct DecimateStats {
  int triangles_before = 0;
  int triangles_after = 0;
  int vertices_before = 0;
  int vertices_after = 0;
  // The deviation the simplifier reports, in metres (0 if nothing was done).
  double error = 0;
  // Edge collapses can pinch a closed surface into non-manifold edges or
  // split it into pieces. When the input is a closed 2-manifold, the output
  // keeps it and its number of components: if the target breaks either, the
  // smallest count found that keeps both is used instead and this is set
  // (triangles_after is then above the target).
  bool stopped_for_topology = false;
  // Passes that kept the original triangles around where an earlier pass
  // pinched the surface, and how many triangles the last one kept (0 when
  // the first pass kept the topology).
  int guarded_passes = 0;
  int guarded_triangles = 0;
  // The output's topology report, computed to check the output whenever the
  // mesh was above the target (topology_checked false: it was left alone); a
  // caller that needs one can take it.
  bool topology_checked = false;
  TopologyReport topology;
};

// Edge-collapse simplification by meshoptimizer (quadric error metric). The
// surviving vertices are a subset of the original ones, unmoved, so their
// normals and colours are kept as they were. Duplicated vertices along a
// seam count as an open border that cannot collapse, so weld first.
// A closed 2-manifold input stays one, with as many components: meshoptimizer
// does not test the link condition, so a collapse across a thin gap can join
// its two sides at an edge or a vertex; the pass is then redone with the
// original triangles around each such spot kept as they are (at most three
// guarded passes, see guarded_passes), and only if that fails does it stop
// above the target (stopped_for_topology). Precondition: no corner UVs
// (decimate before texturing; a texture atlas would not survive collapses).
//
// With `collapse_positions` (one per vertex), the collapses are chosen and
// their error measured on those positions, and the mesh keeps its own: a
// mesh fitted to smoothed normals (hull/smooth.h) has thin bridges flat
// enough that the simplifier collapses them early and pinches the surface,
// which its positions before the fit do not.
DecimateStats Decimate(Mesh* mesh, const DecimateOptions& options = {},
                       const std::vector<Eigen::Vector3f>* collapse_positions = nullptr);

// --- The chain after marching cubes --------------------------------------

// What reconstruct and the pipeline run on every hull: small components
// out, then optional Taubin smoothing, then optional decimation (normals
// recomputed if the mesh had them). Each step is skipped at its zero.
struct CleanMeshOptions {
  double min_component_area_fraction = 0.01;  // ComponentFilterOptions
  int smooth_iterations = 0;                  // TaubinOptions::iterations
  int target_triangles = 0;                   // DecimateOptions::target_triangles
};

struct CleanMeshStats {
  ComponentFilterStats components;
  DecimateStats decimate;  // all zero when decimation did not run
  int triangles_after = 0;
};

CleanMeshStats CleanMesh(Mesh* mesh, const CleanMeshOptions& options);

// --- Welding ----------------------------------------------------------------

struct WeldStats {
  int vertices_merged = 0;    // vertices removed because another had the position
  int triangles_removed = 0;  // triangles that lost a corner to a merge
};

// Merges vertices with exactly equal positions (0.0 and -0.0 count as equal)
// into the first of them: their normals are summed and renormalised, their
// colours averaged. Triangles left with a repeated vertex are removed.
WeldStats WeldVertices(Mesh* mesh);

}  // namespace studio4d::mesh
