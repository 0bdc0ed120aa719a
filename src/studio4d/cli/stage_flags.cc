// Shared stage flags (see stage_flags.h).
#include "studio4d/cli/stage_flags.h"

#include <CLI/CLI.hpp>

#include "studio4d/core/error.h"
#include "studio4d/hull/visual_hull.h"
#include "studio4d/segment/segmenter.h"

namespace studio4d::cli {

void AddSegmentFlags(CLI::App& app, segment::SegmentOptions* options,
                     SegmentFlagText* text) {
  segment::SphericalOptions& sph = options->spherical;
  segment::CleanOptions& clean = options->clean;
  app.add_option("--method", text->method,
                 "segmentation: spherical (the paper's), rgb or mog2 (these need "
                 "background/ plates); chroma (green/blue screen) or dark (black "
                 "background)")
      ->capture_default_str();
  app.add_option("--key", text->key, "chroma: the screen's colour, green or blue")
      ->capture_default_str();
  app.add_option("--key-ratio", options->chroma.ratio,
                 "chroma: screen where the key channel is this many times the others")
      ->capture_default_str();
  app.add_option("--dark-threshold", options->dark.threshold,
                 "dark: foreground above this brightest-channel level (0: chosen per "
                 "image)")
      ->capture_default_str();
  app.add_option("--k", sph.k, "spherical: threshold mu_D + k * s")
      ->capture_default_str();
  app.add_option("--rho-weight", sph.rho_weight,
                 "spherical: weight of the rho difference")
      ->capture_default_str();
  app.add_option("--theta-weight", sph.theta_weight, "spherical: weight of theta")
      ->capture_default_str();
  app.add_option("--phi-weight", sph.phi_weight, "spherical: weight of phi")
      ->capture_default_str();
  app.add_option("--dark-rho", sph.dark_rho,
                 "spherical: brightness below which the angles fade out (0 = off)")
      ->capture_default_str();
  app.add_option("--rgb-threshold", options->rgb.threshold,
                 "rgb: largest channel difference (grey levels)")
      ->capture_default_str();
  app.add_option("--mog2-var-threshold", options->mog2.var_threshold,
                 "mog2: squared Mahalanobis distance threshold")
      ->capture_default_str();
  app.add_option("--open-radius", clean.open_radius, "disc opening radius (px)")
      ->capture_default_str();
  app.add_option("--close-radius", clean.close_radius, "disc closing radius (px)")
      ->capture_default_str();
}

void ApplySegmentFlags(const SegmentFlagText& text, segment::SegmentOptions* options) {
  options->method = segment::ParseMethod(text.method);
  if (text.key != "green" && text.key != "blue")
    ThrowInputError("--key must be green or blue, got '{}'", text.key);
  options->chroma.key =
      text.key == "green" ? segment::KeyColour::kGreen : segment::KeyColour::kBlue;
  CheckUserOptions(*options);
}

HullFlags AddHullFlags(CLI::App& app, hull::HullOptions* options, std::string* bbox,
                       bool chosen_from_rig) {
  HullFlags flags;
  flags.voxel = app.add_option(
      "--voxel", options->voxel_size,
      chosen_from_rig ? "voxel edge in metres (default: from the box and the "
                        "cameras' resolution, at most 0.01)"
                      : "voxel edge in metres");
  app.add_option("--bbox", *bbox,
                 "x0,y0,z0,x1,y1,z1 (m); default: capture.json's \"volume\" if any, else "
                 "from the silhouette cones");
  app.add_option("--max-missing", options->max_missing,
                 "keep voxels that all but this many of the cameras seeing them call "
                 "foreground (segmentation errors)")
      ->capture_default_str();
  flags.min_views =
      app.add_option("--min-views", options->min_views,
                     chosen_from_rig ? "cameras that must see a voxel for it to count "
                                       "(default: a majority of the cameras)"
                                     : "cameras that must see a voxel for it to count");
  // A default the command chooses is not the field's value: not shown.
  if (!chosen_from_rig) {
    flags.voxel->capture_default_str();
    flags.min_views->capture_default_str();
  }
  return flags;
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
                 "the cones (0: off; 5 with --voxel 0.005 for the smoothest shading)")
      ->capture_default_str();
  app.add_option("--decimate", options->target_triangles,
                 "decimate to at most this many triangles, the mesh kept closed (0: off)")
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
