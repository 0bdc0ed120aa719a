// Smoothing a visual hull's mesh without leaving the hull. A hull built from
// 5 mm voxels is faceted: cones meet in creases and marching cubes cuts
// every voxel into a few flat triangles, so its face normals are off the
// true surface's by a median of about 12 degrees on the studio preset, and
// it shades as facets. Taubin's lambda|mu smoothing (mesh/cleanup.h) removes
// the facets without shrinking, but on its own it also moves vertices
// outward, out of the silhouette cones, where no camera saw the actor. Here
// every few lambda|mu pairs are followed by a check of each moved vertex
// against the hull's exact point test (VisualHull::IsInside: the same masks,
// the same max_missing / min_views rule). A vertex that left the hull is
// projected back onto it along the hull's own normal there, so that it keeps
// what it slid along the surface; one that cannot be is pulled back along its
// move, by bisection, to the last position inside. The smoothed surface
// therefore stays inside every silhouette cone (up to a tolerance for
// vertices that sit on the hull's boundary to begin with), and since the
// true surface lies inside the hull too, flattening a crease can only move
// the mesh towards it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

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
  // A vertex counts as inside when the point this far inward along the
  // hull's normal there is: the smaller of `tolerance_voxels` voxels (default
  // 0.5) and `tolerance_px` pixels (default 0.35) at the mesh's distance from
  // the cameras (their median pixel size at its centre, PixelFootprint).
  // Marching cubes leaves the hull's own vertices on its boundary, where the
  // point test falls either way; without a tolerance they could not slide
  // along it (0.1 of a 5 mm voxel left 9 degrees of normal error). The
  // tolerance is also how far a smoothed outline may grow past a silhouette,
  // which is why pixels bound it: on the studio preset at 1 cm (2.9 mm pixels
  // at the actor) half a voxel, 1.7 px, let the outlines grow by 47 px a view,
  // and the IoU with the true masks fell below the unsmoothed hull's; 0.35 px
  // (1.0 mm there) keeps it above at 1 cm and 5 mm alike (docs/BENCHMARKS.md,
  // "Smooth hull surfaces").
  double tolerance_voxels = 0.5;
  double tolerance_px = 0.35;
  // Bisection steps along a move that left the hull (default 5: to 1/32 of
  // the move).
  int bisection_steps = 5;
  // Check the vertices against the hull after every this many pairs (and
  // after the last). Default 5: on the studio preset the same figures as
  // checking after every pair (7.5 degrees, IoU 0.9958) at half the time
  // (cleanup 0.45 s a frame instead of 0.9 s).
  int check_every = 5;
  // Normal-guided rounds after the pairs (default 1), after Sun et al. 2007,
  // "Fast and effective feature-preserving mesh denoising", without its
  // feature threshold (a hull's creases are not the actor's features): the
  // face normals are averaged over their neighbours `normal_passes` times
  // (area-weighted, faces sharing a vertex), then every vertex is moved
  // `vertex_updates` times towards the planes of its faces' averaged normals,
  // and held inside the hull as above. Taubin's pairs flatten a crease only as
  // fast as they move vertices, and more of them round off the silhouettes;
  // fitting the faces to smoothed normals moves each vertex along its normal
  // only. Measured on the studio preset (docs/BENCHMARKS.md, six frames): at
  // 1 cm one round takes the median face-normal error from 5.8 degrees after
  // the 30 pairs to 5.4, at IoU 0.9940 and 3.05 mm (unsmoothed 11.3 degrees,
  // 0.9936 and 3.28 mm); more rounds flatten arms a few voxels across and
  // cost outline. At 5 mm five rounds reach 5.8 degrees.
  int normal_rounds = 1;
  int normal_passes = 5;
  int vertex_updates = 5;
  void Check() const;  // InputError naming the field
};

struct HullSmoothingStats {
  int vertices = 0;
  // Vertex moves projected or pulled back into the hull, summed over the
  // checks.
  int64_t held_back = 0;
  // The tolerance applied (m): see HullSmoothingOptions::tolerance_voxels.
  double tolerance_m = 0;
  double ms = 0;
  std::string ToString() const;
};

// Smooths `mesh`, the surface of the hull `hull` last computed (its masks
// are still set), of voxel edge `voxel_size` metres. Connectivity is kept;
// normals are recomputed when the mesh has them. `after_pairs` (may be
// null) receives the positions after the pairs, before the normal rounds:
// what mesh::Decimate should choose its collapses on (see there).
HullSmoothingStats SmoothInsideHull(const VisualHull& hull, double voxel_size,
                                    const HullSmoothingOptions& options, mesh::Mesh* mesh,
                                    std::vector<Eigen::Vector3f>* after_pairs = nullptr);

}  // namespace studio4d::hull
