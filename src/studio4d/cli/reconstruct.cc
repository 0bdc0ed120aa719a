// `studio4d reconstruct`: masks of a capture -> one closed mesh per frame
// (visual hull, marching cubes, cleanup), see pipeline/reconstruct.h.
#include <optional>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/cli/commands.h"
#include "studio4d/cli/stage_flags.h"
#include "studio4d/core/error.h"
#include "studio4d/core/logging.h"
#include "studio4d/pipeline/reconstruct.h"

namespace studio4d::cli {

int RunReconstruct(int argc, char** argv) {
  CLI::App app(
      "Reconstruct one mesh per frame from the masks of a capture: octree visual hull, "
      "marching cubes with sub-voxel crossings (closed 2-manifold), cleanup. Writes "
      "OUT/meshes/NNNNNN.ply and .glb and OUT/reconstruct.json.",
      "reconstruct");
  pipeline::ReconstructOptions options;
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
  app.add_option("--frames", options.frames, "frame range A:B (B exclusive), A: or all");
  const HullFlags hull_flags =
      AddHullFlags(app, &options.hull, &bbox, /*chosen_from_rig=*/true);
  AddCleanupFlags(app, &options.cleanup);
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
  options.auto_voxel = hull_flags.voxel->count() == 0;
  options.auto_min_views = hull_flags.min_views->count() == 0;
  ApplyHullFlags(bbox, &options.hull);
  options.capture_dir = capture;
  options.calib_path = calib;
  options.masks_dir = masks;
  options.out_dir = out;
  options.write_glb = !no_glb;
  CheckUserOptions(options);
  std::optional<core::Progress> progress;  // made when the frame count is known
  const pipeline::ReconstructReport report =
      pipeline::Reconstruct(options, [&](int, int total) {
        if (!progress) progress.emplace("reconstruct", total);
        progress->Tick();
      });
  if (progress) progress->Finish();
  spdlog::info(
      "reconstructed {} frames in {:.1f} s: {} empty, {} not watertight; {}/meshes",
      report.frames.size(), report.seconds, report.empty_frames,
      report.non_watertight_frames, out);
  return 0;
}

}  // namespace studio4d::cli
