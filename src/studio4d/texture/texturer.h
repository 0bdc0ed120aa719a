// Texturing of a frame's mesh from the studio's cameras (PAPER.md 3.2 step
// 5): per triangle and camera a visibility and quality measure, a labelling
// that picks one camera per triangle by graph cuts (data + Potts smoothness,
// labeling.h), a global colour adjustment that levels the seams between
// cameras (seam_leveling.h), and one texture atlas per frame whose texels are
// the cameras' own pixels (atlas.h). A cheaper per-vertex colour mode shares
// the visibility test.
//
// Following Waechter, Moehrle and Goesele, "Let there be color! Large-scale
// texturing of 3D reconstructions", ECCV 2014, with these choices:
//  - Visibility: a triangle is a candidate for a camera when it faces it
//    (cos of the angle between the face normal and the direction to the
//    camera >= min_cos), its three vertices pass the depth test against the
//    camera's depth buffer (the rasterizer's, exact under lens distortion, so
//    limbs hide the torso), and they lie inside the camera's mask shrunk by
//    edge_margin_px: near the silhouette border the hull is at its worst and
//    a footprint there would pick up background colour.
//  - Quality: the triangle's projected area in pixels, not the integral of
//    the gradient magnitude. The studio's cameras are synchronised, of one
//    make and equally sharp, so the gradient term mostly rewards image noise
//    and the actor's own texture, while the area directly measures the
//    resolution a camera gives the triangle; it is also exact for the 1-3 px
//    triangles of a 1 cm hull, where a gradient integral is not.
//  - Data term per triangle: 1 - area / best area over its candidates, so
//    triangles weigh alike whatever their size; plus, with temporal
//    stability on, a cost for leaving the camera that the nearest triangle of
//    the previous frame used.
//  - Triangles no camera sees (soles, armpits) get colours spread from their
//    neighbours' vertices: no holes, no black.
//
// Texturer holds what depends on the rig only (one rasterizer per camera),
// so a sequence builds it once and calls Texture() per frame; Texture() is
// const and may run for several frames at once.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "studio4d/core/rig.h"
#include "studio4d/mesh/mesh.h"
#include "studio4d/texture/labeling.h"
#include "studio4d/texture/seam_leveling.h"

namespace studio4d::texture {

enum class Mode {
  kAtlas,   // one camera per triangle by graph cut, one texture atlas
  kVertex,  // per-vertex colours blended over the visible cameras
};
Mode ParseMode(const std::string& name);  // "atlas", "vertex"; InputError otherwise
const char* ModeName(Mode mode);

enum class Selection {
  kGraphCut,  // data + Potts smoothness by alpha-expansion (default)
  kBestView,  // each triangle's best-facing candidate camera (the naive baseline)
};

struct TextureOptions {
  Mode mode = Mode::kAtlas;
  Selection selection = Selection::kGraphCut;
  // A vertex is visible when its depth is within this of the depth buffer's
  // (metres). Default 0.01: a hull's facets deviate by less, limbs in front
  // of the torso by far more.
  double depth_tolerance_m = 0.01;
  // Footprints within this many pixels of a camera's silhouette border are
  // rejected (default 2 at the studio's resolution; scaled with the image
  // width relative to 1624 px, and at least 1).
  double edge_margin_px = 2.0;
  // Faces seen at a grazing angle stretch a few pixels over the triangle:
  // rejected below this cosine (default 0.2, about 78 degrees).
  double min_cos = 0.2;
  // Potts weight of a seam between neighbouring triangles, in units of the
  // data term's range (default 1: a triangle leaves its neighbours' camera
  // only for a clearly better view; fewer seams measured better than 0.1 to
  // 0.5 on the synthetic studio, docs/BENCHMARKS.md).
  double smoothness = 1.0;
  // Photo-consistency: a candidate's data cost grows by this much (data
  // term units) per 100 levels of distance between its colour of the
  // triangle and the median over the candidates (default 1). Where the hull
  // is wrong, or something stands between a camera and the actor, the
  // cameras disagree; the median is what most of them see.
  double photo_consistency = 3.0;
  // Candidates farther than this (8-bit levels, Euclidean over BGR) from the
  // median are rejected outright when at least three cameras see the
  // triangle (default 40; 0 disables).
  double outlier_distance = 40.0;
  // The moves label groups of up to 16 neighbouring triangles that the same
  // cameras see (AlphaExpansionOptions::group_size). On the studio preset
  // at 5 mm (250k triangles, 13 cameras) that halves the labelling's time,
  // 178 -> 87 ms a frame on one core, and the leave-one-out PSNR over 24
  // held-out views is 29.77 dB against 29.78 for single triangles
  // (docs/BENCHMARKS.md): the labels are smooth, 700 charts a frame.
  AlphaExpansionOptions expansion{.group_size = 16};
  // Global colour adjustment over the seams (default on).
  bool seam_leveling = true;
  // Offsets that close the seams, fading within a few triangles
  // (regularization 0.5 measured best on the synthetic studio).
  SeamLevelingOptions leveling{1.0, 0.5};
  // Largest atlas edge in texels (default 4096). Charts are copied at the
  // cameras' resolution; when they do not fit they are scaled down together
  // (and the summary says by how much).
  int atlas_max_size = 4096;
  // Texels around each chart filled from its border so that bilinear
  // filtering and the first mip levels do not bleed across charts (default 2).
  int padding = 2;
  // Temporal stability: extra data cost (same units as smoothness) for a
  // triangle whose nearest triangle in the previous frame used another
  // camera (default 0: off).
  double temporal_weight = 0.0;
  // The depth buffers of the visibility test are rendered at most this wide
  // (default 1024: the studio's 1624 px cameras at half resolution; the
  // depth test needs centimetres, not pixels, and the footprints are still
  // measured at full resolution).
  int visibility_max_width = 1024;
  // kVertex: the depth buffers at 1/visibility_downscale of the cameras'
  // resolution (default 4: the cheap path of the live mode).
  int visibility_downscale = 4;
  // kVertex: test visibility against the mesh's vertices splatted as points
  // into the depth buffers (render::Rasterizer::Splat) rather than against
  // its rasterized triangles, in each camera where the triangles' median
  // edge projects shorter than `splat_max_edge_px` buffer pixels (default
  // 0.75: a hull's vertices then cover every pixel of its surface; a
  // decimated mesh is rasterized). Default on: the depth buffers of a live
  // frame for a tenth of the cost, the same colours (texturer_test).
  bool splat_visibility = true;
  double splat_max_edge_px = 0.75;
  // Colour of a frame no camera sees at all (RGB in [0, 1]).
  Eigen::Vector3f fallback_color = Eigen::Vector3f(0.5f, 0.5f, 0.5f);
  // Throws InputError naming the bad field.
  void Check() const;
};

// What the previous frame chose, for temporal stability.
struct TemporalState {
  std::vector<Eigen::Vector3f> centroids;  // of its triangles
  std::vector<int> labels;                 // camera index per triangle, -1 unseen
  bool empty() const { return centroids.empty(); }
};

// The state a frame leaves for the next: its triangles' centroids and
// labels (camera per triangle, -1 unseen); empty when they do not match.
TemporalState MakeTemporalState(const mesh::Mesh& mesh, const std::vector<int>& labels);

struct TextureSummary {
  Mode mode = Mode::kAtlas;
  int triangles = 0;
  int vertices = 0;
  int cameras_used = 0;
  std::vector<std::string> cameras_missing;  // no image given for this frame
  int unseen_triangles = 0;                  // no camera sees them: colours spread
  double unseen_share() const {
    return triangles > 0 ? static_cast<double>(unseen_triangles) / triangles : 0.0;
  }
  int degenerate_triangles = 0;  // zero area: coloured from neighbours
  // Vertex mode: cameras whose visibility came from the splatted vertices
  // (TextureOptions::splat_visibility); the others were rasterized.
  int splatted_views = 0;
  // Atlas mode.
  int charts = 0;
  int atlas_width = 0, atlas_height = 0;
  double atlas_scale = 1.0;  // texels per camera pixel (< 1: scaled down to fit)
  double atlas_fill = 0.0;   // share of the atlas covered by charts
  int64_t initial_energy = 0, final_energy = 0;
  int expansion_cycles = 0;
  SeamLevelingSummary leveling;
  // Per camera: triangles labelled with it (capture order).
  std::vector<int> triangles_per_camera;
  double visibility_ms = 0, labeling_ms = 0, leveling_ms = 0, atlas_ms = 0, total_ms = 0;
  std::vector<std::string> warnings;
  std::string ToString() const;  // one line for the log
};

struct TextureResult {
  // The input mesh with corner_uvs + texture (atlas) or colors (vertex).
  mesh::Mesh mesh;
  // Camera per triangle (-1: unseen); atlas mode only.
  std::vector<int> labels;
  TextureSummary summary;
  // Pass to the next frame's Texture() for temporal stability.
  TemporalState NextState() const;
};

class Texturer {
 public:
  // Checks the rig and options; builds one rasterizer per camera.
  Texturer(const core::Rig& rig, const TextureOptions& options);
  ~Texturer();
  Texturer(const Texturer&) = delete;
  Texturer& operator=(const Texturer&) = delete;

  const TextureOptions& options() const { return options_; }
  const core::Rig& rig() const { return rig_; }

  // Textures `mesh` from `images` (BGR 8-bit, the rig's order; an empty Mat
  // leaves that camera out and is reported) with optional `masks` (CV_8U,
  // empty vector or empty Mats: each camera's mask is the mesh's own
  // silhouette). `previous` may be null. InputError on an image or mask of
  // the wrong size or type, or a wrong number of them. A mesh without
  // triangles gives an empty result; one no camera sees gets
  // fallback_color and a warning.
  TextureResult Texture(const mesh::Mesh& mesh, const std::vector<cv::Mat>& images,
                        const std::vector<cv::Mat>& masks = {},
                        const TemporalState* previous = nullptr) const;

 private:
  struct Impl;
  core::Rig rig_;
  TextureOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace studio4d::texture
