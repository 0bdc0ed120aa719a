// `studio4d reconstruct`: masks of a capture -> one closed mesh per frame
// (visual hull, marching cubes, cleanup), see hull/reconstruct.h.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"
#include "studio4d/hull/reconstruct.h"

namespace studio4d::cli {

int RunReconstruct(int argc, char** argv) {
  CLI::App app(
      "Reconstruct one mesh per frame from the masks of a capture: octree visual hull, "
      "marching cubes with sub-voxel crossings (closed 2-manifold), cleanup. Writes "
      "OUT/meshes/NNNNNN.ply and .glb and OUT/reconstruct.json.",
      "reconstruct");
  hull::ReconstructOptions options;
  std::string capture, calib, masks, out, bbox;
  app.add_option("--capture", capture,
                 "capture folder (capture.json: cameras; frames/ is not needed)")
      ->required();
  app.add_option("--calib", calib, "calib.json of the rig")->required();
  app.add_option("--masks", masks,
                 "masks folder: <cam>/NNNNNN.png, 0/255; its indices are the frames "
                 "when the capture has no frames/")
      ->required();
  app.add_option("--out", out, "result folder")->required();
  auto* voxel = app.add_option("--voxel", options.hull.voxel_size,
                               "voxel edge in metres (default: from the box and the "
                               "cameras' resolution, at most 0.01)");
  app.add_option("--bbox", bbox,
                 "x0,y0,z0,x1,y1,z1 (m); default: capture.json's \"volume\" if any, else "
                 "from the silhouette cones");
  app.add_option("--frames", options.frames, "frame range A:B (B exclusive), A: or all");
  app.add_option("--max-missing", options.hull.max_missing,
                 "keep voxels that all but this many of the cameras seeing them call "
                 "foreground (segmentation errors)")
      ->capture_default_str();
  auto* min_views = app.add_option("--min-views", options.hull.min_views,
                                   "cameras that must see a voxel for it to count "
                                   "(default: a majority of the cameras)");
  app.add_option("--min-component", options.min_component_area_fraction,
                 "drop components below this fraction of the mesh's area (0: keep all)")
      ->capture_default_str();
  app.add_option("--smooth", options.smooth_iterations,
                 "Taubin smoothing iterations (volume-preserving; 0: off)")
      ->capture_default_str();
  app.add_option("--decimate", options.target_triangles,
                 "decimate to at most this many triangles (0: off)")
      ->capture_default_str();
  app.add_flag("--dataset-frame", options.dataset_frame,
               "write the meshes in the data set's own frame when import-calib "
               "mirrored its left-handed P matrices (calib.json world_mirrored_x)");
  app.add_flag("--strict", options.strict,
               "fail (exit 1) when a frame is empty or warns (0/1 masks, a box that cuts "
               "the mesh, a decimation stopped short); the results are still written");
  bool no_glb = false;
  app.add_flag("--no-glb", no_glb, "write only the PLY meshes");
  app.add_option("--threads", options.threads,
                 "worker threads over frames (0: all cores)")
      ->capture_default_str();
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  options.auto_voxel = voxel->count() == 0;
  options.auto_min_views = min_views->count() == 0;
  if (!(options.hull.voxel_size > 0) || options.hull.voxel_size > 1) {
    ThrowInputError("--voxel must be in (0, 1] metres, got {}", options.hull.voxel_size);
  }
  if (options.hull.max_missing < 0) ThrowInputError("--max-missing must be >= 0");
  if (options.hull.min_views < 1) ThrowInputError("--min-views must be >= 1");
  if (!(options.min_component_area_fraction >= 0 &&
        options.min_component_area_fraction < 1)) {
    ThrowInputError("--min-component must be in [0, 1), got {}",
                    options.min_component_area_fraction);
  }
  if (options.smooth_iterations < 0) ThrowInputError("--smooth must be >= 0");
  if (options.target_triangles < 0) ThrowInputError("--decimate must be >= 0");
  if (options.threads < 0) ThrowInputError("--threads must be >= 0");
  options.capture_dir = capture;
  options.calib_path = calib;
  options.masks_dir = masks;
  options.out_dir = out;
  options.write_glb = !no_glb;
  if (!bbox.empty()) options.hull.bbox = hull::ParseBox(bbox);
  CheckUserOptions(options);
  const hull::ReconstructReport report = hull::Reconstruct(options);
  spdlog::info(
      "reconstructed {} frames in {:.1f} s: {} empty, {} not watertight; {}/meshes",
      report.frames.size(), report.seconds, report.empty_frames,
      report.non_watertight_frames, out);
  return 0;
}

}  // namespace studio4d::cli
