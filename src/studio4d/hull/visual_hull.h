// The visual hull of a set of silhouettes (Laurentini, "The visual hull
// concept for silhouette-based image understanding", IEEE PAMI 1994) by octree
// carving (in the spirit of Szeliski, "Rapid octree construction from image
// sequences", CVGIP 1993), turned into a closed triangle mesh by marching
// cubes whose vertices sit on the hull's true boundary.
//
// A point is inside the hull when at most `max_missing` of the cameras that see
// it call it background and at least `min_views` cameras see it. Cells are
// decided from coarse to fine: each camera projects a cell and looks at the
// mask over its conservative footprint (silhouette.h). A cell every point of
// which is carved, or one that no camera can carve, is decided at once; only
// border cells are split, down to blocks of 4x4x4 (or 2x2x2) voxels, where
// the 125 (27) lattice points are tested one by one, and only against the
// cameras still undecided for that block. On each grid edge whose ends disagree, the
// cameras that carve the outside end walk their pixels along the edge's image to where
// the silhouette ends, so the marching-cubes vertex lands where the hull boundary
// actually crosses the edge, not at the midpoint: no staircase. The marching
// cubes table (mesh/marching_cubes.h) makes the mesh a closed, oriented
// 2-manifold whatever the labels.
//
// Everything works on in-memory masks and returns the mesh with a summary;
// VisualHull keeps what depends on the rig only, so the pipeline (and live
// mode) builds it once and calls Compute() per frame.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "studio4d/core/rig.h"
#include "studio4d/mesh/mesh.h"

namespace studio4d::hull {

// An axis-aligned box in the world frame (metres).
struct Box {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  bool valid() const {
    return (max.array() > min.array()).all() && min.allFinite() && max.allFinite();
  }
  Eigen::Vector3d size() const { return max - min; }
};

// "x0,y0,z0,x1,y1,z1" (metres, as --bbox takes it) -> Box; InputError if
// malformed or empty.
Box ParseBox(const std::string& text);

struct HullOptions {
  // Edge of the finest voxel (metres). Default 1 cm.
  double voxel_size = 0.01;
  // Volume to carve. When absent it is found from the silhouette cones (a
  // coarse carve of the space the cameras see, see auto_voxel_size).
  std::optional<Box> bbox;
  // Voxel size of the coarse carve that finds the box automatically. Default 4 cm.
  double auto_voxel_size = 0.04;
  // Where that carve looks. Absent (default): around the camera centres, a
  // metre beyond them; a previous, coarser automatic box narrows it.
  std::optional<Box> auto_search_box;
  // Robustness to segmentation errors: a point survives when at most this many
  // of the cameras that see it call it background. Default 0 (the exact hull).
  int max_missing = 0;
  // A point must be seen by at least this many cameras to be inside (a point
  // seen by one camera is unconstrained along its ray). Default 2.
  int min_views = 2;
  // Sub-voxel crossings. An edge ended by carving cameras gets its vertex
  // where their pixels turn background (a walk along each camera's image of
  // the edge); other edges (ended for lack of views, or by the box) are
  // bisected in this many steps, to 2^-refine_steps voxel. 0 puts every
  // vertex at the edge midpoint (the staircase, for comparison). Default 5.
  int refine_steps = 5;
  // Edge of the octree's finest cells, in voxels: 2 or 4. Border cells of
  // this size are not split further; the corners of their voxels are tested
  // point by point. 4 trades the last level's cell tests for more point tests
  // (cheaper, see docs/BENCHMARKS.md). Default 4.
  int block_size = 4;
  // The coarsest octree cells are at most this large (metres). Default 0.32.
  double top_cell_size = 0.32;
  // Crossing points stay this fraction of an edge away from corners so no
  // triangle has zero area. Default 1e-3, in [0, 0.5).
  float min_edge_fraction = 1e-3f;
  // A camera that sees none of the box is an error (a wrong calibration or a
  // wrong box) unless this is set. Default false.
  bool allow_blind_cameras = false;
  // Vertex normals from the triangles. Default true.
  bool compute_normals = true;
  void Check() const;
};

// Cells of one octree level: visited, and decided inside, outside, or border.
struct HullLevel {
  double cell_size = 0;  // metres
  int64_t visited = 0;
  int64_t inside = 0;
  int64_t outside = 0;
  int64_t border = 0;
};

struct HullSummary {
  Box bbox;                                        // the box carved
  Eigen::Vector3i grid = Eigen::Vector3i::Zero();  // voxels per axis
  double voxel_size = 0;
  // Coarse to fine; the last level is that of the blocks (block_size voxels).
  std::vector<HullLevel> levels;
  int64_t border_blocks = 0;   // blocks whose lattice points were tested
  int64_t point_tests = 0;     // point-against-camera tests (corners and bisection)
  int64_t cell_tests = 0;      // cell-against-camera footprint tests
  int64_t corner_labels = 0;   // distinct grid corners labelled
  int64_t surface_cells = 0;   // voxels with a surface (marching cubes cells)
  int64_t crossing_edges = 0;  // bisected grid edges = vertices on edges
  int vertices = 0;
  int triangles = 0;
  bool empty = true;          // no surface at all
  bool touches_bbox = false;  // the hull reaches the box, so the mesh is cut there
  // Which faces it reaches: bit 2 * axis for the face at bbox.min[axis], bit
  // 2 * axis + 1 for bbox.max[axis] (bit 4: the bottom, z = min).
  int touched_faces = 0;
  // The hull is cut by a face other than the studio floor (a bottom face at
  // z <= 2 cm in a world whose Z = 0 is the floor, where an actor stands):
  // the box is too small for the object.
  bool CutAboveTheFloor() const {
    const int floor = bbox.min.z() <= 0.02 ? 1 << 4 : 0;
    return (touched_faces & ~floor) != 0;
  }
  double prepare_ms = 0;  // masks -> packed silhouette bits
  double carve_ms = 0;    // octree down to the border blocks
  double surface_ms = 0;  // corner tests, bisection, marching cubes
  double total_ms = 0;
  std::string ToString() const;  // one line for the log
};

struct HullResult {
  mesh::Mesh mesh;
  HullSummary summary;
};

class VisualHull {
 public:
  // Checks the rig and the options; precomputes the per-camera lens data.
  VisualHull(const core::Rig& rig, const HullOptions& options);
  ~VisualHull();
  VisualHull(const VisualHull&) = delete;
  VisualHull& operator=(const VisualHull&) = delete;

  // One frame: one mask per camera, in the rig's order, CV_8U (foreground >
  // 127) of the camera's size. InputError naming the camera on a missing or
  // wrong mask, or a camera that sees none of the box. An empty hull is not
  // an error: the result has no triangles and summary.empty is set.
  // `foreground_boxes`, if not empty, holds per camera a rectangle outside of
  // which its mask is background (empty: not known), as a segmenter reports
  // it: only that part of the mask is read.
  HullResult Compute(const std::vector<cv::Mat>& masks,
                     const std::vector<cv::Rect>& foreground_boxes = {});

  // The box the silhouette cones allow (what Compute() uses when options.bbox
  // is absent); masks as for Compute(). Empty (invalid) when nothing survives.
  Box AutoBoundingBox(const std::vector<cv::Mat>& masks);

  // The exact point test of the hull, as Compute() applies it (for tests and
  // evaluation); masks must have been set by Compute() or AutoBoundingBox().
  bool IsInside(const Eigen::Vector3f& point) const;
  // IsInside of `count` points into inside[0..count) (1 or 0), camera by
  // camera with the projections vectorised over the points: the same
  // verdicts, several times faster for many points.
  void AreInside(const Eigen::Vector3f* points, int count, uint8_t* inside) const;

  const core::Rig& rig() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// What a pixel of the images is worth at `point_in_world`: the median over
// the cameras in front of it of the size of one pixel there (m); 0 when no
// camera has it in front.
double PixelFootprint(const core::Rig& rig, const Eigen::Vector3d& point_in_world);

// InputError when no point could pass these counts on a rig of
// `num_cameras`: min_views above the number of cameras (nothing is ever
// inside), or max_missing at or above it (nothing is ever carved: the hull
// is the box itself).
void CheckViewCounts(const HullOptions& options, int num_cameras);

// One-shot convenience: VisualHull(rig, options).Compute(masks).
HullResult ComputeVisualHull(const core::Rig& rig, const std::vector<cv::Mat>& masks,
                             const HullOptions& options);

}  // namespace studio4d::hull
