// Smoothing a visual hull's mesh without leaving the hull. A hull built from
// 5 mm voxels is faceted: cones meet in creases and marching cubes cuts
// every voxel into a few flat triangles, so its face normals are off the
// true surface's by a median of about 12 degrees on the studio preset, and
// it shades as facets. Taubin's lambda|mu smoothing (mesh/cleanup.h) removes
// the facets without shrinking, but on its own it also moves vertices
// outward, out of the silhouette cones, where no camera saw the actor. Here
// every few lambda|mu pairs are followed by a check of each moved vertex against
// the hull's exact point test (VisualHull::IsInside: the same masks, the
// same max_missing / min_views rule): a vertex that left the hull is pulled
// back along its move, by bisection, to the last position inside. The
// smoothed surface therefore stays inside every silhouette cone (up to a
// tolerance for vertices that sit on the hull's boundary to begin with),
// and since the true surface lies inside the hull too, flattening a crease
// can only move the mesh towards it.
#pragma once

#include <cstdint>
#include <string>

#include "studio4d/hull/visual_hull.h"
#include "studio4d/mesh/mesh.h"

namespace studio4d::hull {

struct HullSmoothingOptions {
  // Taubin lambda|mu pairs (default 30; 0: off). See mesh::TaubinOptions.
  // Measured on the studio preset at 5 mm (docs/BENCHMARKS.md): the median
  // face-normal error falls from 16 to 10 degrees at 10 pairs, 7.5 at 30,
  // and barely further at 50.
  int iterations = 30;
  double lambda = 0.5;
  double mu = -0.53;
  // A vertex counts as inside when the point this far inward along its
  // original normal is (in voxels; default 0.5). Marching cubes leaves the
  // hull's own vertices on its boundary, where the point test falls either
  // way; without the tolerance they could not slide along it. Half a 5 mm
  // voxel is under a pixel at the studio's 3.3 m (f = 990 px), about what a
  // mask's boundary is worth: 0.1 voxel left 9 degrees of normal error.
  double tolerance_voxels = 0.5;
  // Bisection steps along a move that left the hull (default 5: to 1/32 of
  // the move).
  int bisection_steps = 5;
  // Check the vertices against the hull after every this many pairs (and
  // after the last). Default 5: on the studio preset the same figures as
  // checking after every pair (7.5 degrees, IoU 0.9958) at half the time
  // (cleanup 0.45 s a frame instead of 0.9 s).
  int check_every = 5;
  // Normal-guided rounds after the pairs (default 0: off), after Sun et
  // al. 2007, "Fast and effective feature-preserving mesh denoising", without
  // its feature threshold (a hull's creases are not the actor's features):
  // the face normals are averaged over their neighbours `normal_passes`
  // times (area-weighted, faces sharing a vertex), then every vertex is moved
  // `vertex_updates` times towards the planes of its faces' averaged normals,
  // and held inside the hull as above. Taubin's pairs flatten a crease only
  // as fast as they move vertices, and more of them round off the
  // silhouettes; fitting the faces to smoothed normals moves each vertex
  // along its normal only. Measured on the studio preset (docs/BENCHMARKS.md,
  // "Smoothing"): at 5 mm the median face-normal error falls from 7.6 degrees
  // after the 30 pairs to 5.6 with 3 rounds, at IoU 0.9952 and 3.4 mm (0.9951
  // and 3.5 mm unsmoothed). At 1 cm it costs outline instead (IoU 0.9933 ->
  // 0.9911): arms a few voxels across are flattened. Hence off by default.
  int normal_rounds = 0;
  int normal_passes = 5;
  int vertex_updates = 5;
  void Check() const;  // InputError naming the field
};

struct HullSmoothingStats {
  int vertices = 0;
  // Vertex moves pulled back into the hull, summed over the pairs.
  int64_t held_back = 0;
  double ms = 0;
  std::string ToString() const;
};

// Smooths `mesh`, the surface of the hull `hull` last computed (its masks
// are still set), of voxel edge `voxel_size` metres. Connectivity is kept;
// normals are recomputed when the mesh has them.
HullSmoothingStats SmoothInsideHull(const VisualHull& hull, double voxel_size,
                                    const HullSmoothingOptions& options,
                                    mesh::Mesh* mesh);

}  // namespace studio4d::hull
