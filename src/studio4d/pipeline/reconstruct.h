// `studio4d reconstruct` as a library function: for each frame of a capture,
// masks read from files -> the frame path from the hull on
// (FrameProcessor::ProcessMasks: visual hull, marching cubes, cleanup, the
// same code as `run`) -> meshes/NNNNNN.ply and .glb, plus reconstruct.json
// with the per-frame counts, timings and whether each mesh is watertight.
//
// What is this driver's own: reading masks (and rescuing 0/1 ones), the
// defaults it chooses from the rig (box, voxel, views), the data set's frame,
// and the result folder's staging. Frames run in parallel (TBB).
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "studio4d/hull/visual_hull.h"
#include "studio4d/mesh/topology.h"
#include "studio4d/pipeline/frame_processor.h"

namespace studio4d::pipeline {

// Voxels across the longest side of the box that auto_voxel aims at.
inline constexpr int kAutoGridVoxels = 160;

struct ReconstructOptions {
  std::filesystem::path capture_dir;  // capture.json and the camera names
  std::filesystem::path calib_path;   // calib.json
  std::filesystem::path masks_dir;    // <cam>/NNNNNN.png, CV_8U 0/255
  std::filesystem::path out_dir;      // meshes/ and reconstruct.json go here
  // Frame range "A:B" (B exclusive), "A:" or "" for all frames of the capture.
  std::string frames;
  // The hull. When hull.bbox is absent, the capture's "volume" (capture.json:
  // {"volume": {"min": [x, y, z], "max": [x, y, z]}}) is used if present,
  // otherwise the box is found from the silhouette cones.
  hull::HullOptions hull;
  // Cleanup, as in `run` but unsmoothed and undecimated by default
  // (smooth_iterations and target_triangles 0: the meshes are the hull's own
  // surface, sub-voxel crossings and all).
  CleanupOptions cleanup = [] {
    CleanupOptions c;
    c.smooth_iterations = 0;
    c.target_triangles = 0;
    return c;
  }();
  // Write the GLB next to the PLY (default true).
  bool write_glb = true;
  // Worker threads over frames (default 0: all cores).
  int threads = 0;
  // Choose hull.min_views from the rig instead: a majority of the cameras
  // (at least 2). A sparse ring of cameras around a small object sees the
  // object from all of them, while regions that only two cameras see make the
  // hull of a 10 cm temple half a metre wide. Default false (the CLI sets it
  // when --min-views is not given).
  bool auto_min_views = false;
  // Choose hull.voxel_size from the box and the cameras' resolution: about
  // kAutoGridVoxels across the box's longest side, never finer than a pixel's
  // footprint at the box and never coarser than hull.voxel_size (so the
  // studio keeps its 1 cm). With an automatic box, the box's own coarse
  // carve is refined to the object's scale first. Default false (the CLI
  // sets it when --voxel is not given). Either way a grid far too coarse or
  // too fine for the box is warned about.
  bool auto_voxel = false;
  // When the calibration's world is a mirrored data set's (core::Rig::
  // mirrored_x, from left-handed P matrices), write the meshes back in the
  // data set's own frame: x negated, triangles re-wound so they still face
  // out. Default false (the meshes are in the calibration's frame).
  bool dataset_frame = false;
  // Warnings (masks that look like 0/1, a box that cuts the object, a
  // decimation stopped short) and empty frames fail the run with an
  // InputError once every frame is done, instead of exiting 0. Default false.
  bool strict = false;
  void Check() const;  // InputError naming the field
};

struct FrameReport {
  int index = 0;
  bool empty = false;  // no surface: no mesh file is written
  hull::HullSummary hull;
  int components_removed = 0;
  int triangles_removed = 0;
  int triangles_after_decimation = 0;
  mesh::TopologyReport topology;  // of the mesh as written
  double cleanup_ms = 0;
  double write_ms = 0;
  // What the log warned about this frame, one sentence each.
  std::vector<std::string> warnings;
};

struct ReconstructReport {
  std::vector<FrameReport> frames;
  int empty_frames = 0;
  int non_watertight_frames = 0;
  int warnings = 0;  // over all frames
  double seconds = 0;
};

// InputError on a missing or malformed capture, calibration or mask (naming
// the file and the camera), masks of the wrong size, a camera of the capture
// missing from the calibration, a camera that sees none of the box,
// --min-views or --max-missing that no rig of this size can meet, an --out
// that is a file, or a frame whose surface would not fit in memory. On an
// error nothing of this run is left behind (no meshes/ folder made for it);
// on success, meshes of frames this run found empty or did not select are
// removed, so the folder describes this run only.
// `progress` is called after each frame, from one thread at a time.
ReconstructReport Reconstruct(
    const ReconstructOptions& options,
    const std::function<void(int done, int total)>& progress = nullptr);

}  // namespace studio4d::pipeline
