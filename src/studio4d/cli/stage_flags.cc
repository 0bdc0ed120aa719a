// Shared stage flags (see stage_flags.h).
#include "studio4d/cli/stage_flags.h"

#include <CLI/CLI.hpp>

#include "studio4d/core/error.h"
#include "studio4d/hull/reconstruct.h"

namespace studio4d::cli {

void AddHullFlags(CLI::App& app, hull::HullOptions* options, std::string* bbox) {
  app.add_option("--voxel", options->voxel_size, "voxel edge in metres")
      ->capture_default_str();
  app.add_option("--bbox", *bbox,
                 "x0,y0,z0,x1,y1,z1 (m); default: capture.json's \"volume\" if any, else "
                 "from the silhouette cones");
  app.add_option("--max-missing", options->max_missing,
                 "keep voxels that all but this many of the cameras seeing them call "
                 "foreground (segmentation errors)")
      ->capture_default_str();
  app.add_option("--min-views", options->min_views,
                 "cameras that must see a voxel for it to count")
      ->capture_default_str();
}

void ApplyHullFlags(const std::string& bbox, hull::HullOptions* options) {
  if (!(options->voxel_size > 0) || options->voxel_size > 1) {
    ThrowInputError("--voxel must be in (0, 1] metres, got {}", options->voxel_size);
  }
  if (options->max_missing < 0) ThrowInputError("--max-missing must be >= 0");
  if (options->min_views < 1) ThrowInputError("--min-views must be >= 1");
  if (!bbox.empty()) options->bbox = hull::ParseBox(bbox);
}

void AddCleanupFlags(CLI::App& app, pipeline::CleanupOptions* options) {
  app.add_option("--min-component", options->min_component_area_fraction,
                 "drop components below this fraction of the mesh's area (0: keep all)")
      ->capture_default_str();
  app.add_option("--smooth", options->smooth_iterations,
                 "Taubin smoothing pairs, kept inside the silhouette cones (0: off)")
      ->capture_default_str();
  app.add_option("--normal-rounds", options->normal_rounds,
                 "after --smooth: rounds fitting the faces to smoothed normals, inside "
                 "the cones (0: off; 3 with --voxel 0.005 for the smoothest shading)")
      ->capture_default_str();
  app.add_option("--decimate", options->target_triangles,
                 "decimate to at most this many triangles (0: off)")
      ->capture_default_str();
}

void AddTextureFlags(CLI::App& app, texture::TextureOptions* options) {
  app.add_option("--atlas", options->atlas_max_size,
                 "largest atlas edge in texels (charts are scaled down to fit)")
      ->capture_default_str();
  app.add_option("--smoothness", options->smoothness,
                 "Potts weight of a seam between cameras (graph cut)")
      ->capture_default_str();
  app.add_option("--temporal", options->temporal_weight,
                 "cost of leaving the previous frame's camera (0: off; frames then run "
                 "one at a time)")
      ->capture_default_str();
  app.add_option("--edge-margin", options->edge_margin_px,
                 "reject footprints this close to a silhouette border (px at 1624 wide)")
      ->capture_default_str();
  app.add_flag(
      "--no-leveling", [options](int64_t) { options->seam_leveling = false; },
      "skip the global colour adjustment over the seams");
}

}  // namespace studio4d::cli
