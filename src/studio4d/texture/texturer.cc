// Visibility, labelling, seam levelling and atlas assembly (see texturer.h).
#include "studio4d/texture/texturer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <unordered_map>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/vector_clones.h"
#include "studio4d/render/rasterizer.h"
#include "studio4d/texture/atlas.h"

namespace studio4d::texture {

namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// The data term's range: a candidate's cost is kCostScale * (1 - area / best).
constexpr double kCostScale = 1000.0;

// Each vertex's cosine between its normal and the direction to the camera
// centre (0 at the centre itself), and whether it faces away by more than a
// little (below -0.1). The arithmetic of Eigen's normalized() and dot(), in
// a plain loop over the float triplets that the AVX2 clone vectorises: per
// vertex it was a fifth of a camera's visibility pass.
S4D_VECTOR_CLONES void VertexFacing(const float* __restrict positions,
                                    const float* __restrict normals, int n,
                                    const Eigen::Vector3f& centre,
                                    float* __restrict facing, uint8_t* __restrict away) {
  const float cx = centre.x(), cy = centre.y(), cz = centre.z();
  for (int v = 0; v < n; ++v) {
    const float dx = cx - positions[3 * v], dy = cy - positions[3 * v + 1],
                dz = cz - positions[3 * v + 2];
    // Sums of three as Eigen unrolls them: the first term plus the other two.
    // At the centre itself d is 0 and so is the cosine (0 / FLT_MIN), with
    // no branch to keep the loop scalar.
    const float length = std::max(std::sqrt(dx * dx + (dy * dy + dz * dz)),
                                  std::numeric_limits<float>::min());
    const float f = normals[3 * v] * (dx / length) + (normals[3 * v + 1] * (dy / length) +
                                                      normals[3 * v + 2] * (dz / length));
    facing[v] = f;
    away[v] = f < -0.1f;
  }
}

// One camera's view of one mesh.
struct CameraView {
  bool available = false;
  bool splatted = false;                // visibility from splatted vertices (vertex mode)
  std::vector<Eigen::Vector2f> pixels;  // per vertex, in the full-resolution image
  std::vector<float> depth;             // per vertex, z in the camera
  std::vector<uint8_t> vertex_ok;       // visible and inside the shrunk mask
  std::vector<float> area;              // per triangle: projected px^2, 0 = no candidate
  std::vector<float> facing;            // per triangle: cos to the camera
  std::vector<Eigen::Vector3f> color;   // per triangle: mean BGR of its corners
};

// Triangles sharing an edge: pairs t < u.
std::vector<std::array<int, 2>> TrianglePairs(const mesh::Mesh& mesh) {
  const int nv = mesh.num_vertices(), nt = mesh.num_triangles();
  std::vector<int> offsets(nv + 1, 0);
  for (const auto& tri : mesh.triangles) {
    for (int k = 0; k < 3; ++k) ++offsets[tri[k] + 1];
  }
  for (int v = 0; v < nv; ++v) offsets[v + 1] += offsets[v];
  std::vector<int> incident(offsets[nv]);
  {
    std::vector<int> fill(offsets.begin(), offsets.end() - 1);
    for (int t = 0; t < nt; ++t) {
      for (int k = 0; k < 3; ++k) incident[fill[mesh.triangles[t][k]]++] = t;
    }
  }
  std::vector<std::array<int, 2>> pairs;
  pairs.reserve(static_cast<size_t>(nt) * 3 / 2);
  for (int t = 0; t < nt; ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      const int a = tri[k], b = tri[(k + 1) % 3];
      for (int i = offsets[a]; i < offsets[a + 1]; ++i) {
        const int u = incident[i];
        if (u <= t) continue;
        const Eigen::Vector3i& other = mesh.triangles[u];
        if (other[0] == b || other[1] == b || other[2] == b) pairs.push_back({t, u});
      }
    }
  }
  return pairs;
}

// Vertex neighbours (CSR): the other corners of each incident triangle,
// with repeats, which only reweight the diffusion average slightly.
struct VertexNeighbours {
  std::vector<int> offsets, neighbours;
};

// The neighbours of the vertices without a colour (have == 0) only; the
// others' rows are empty. DiffuseColors reads no other row, and most
// vertices have a colour: the rows of all of them were 1.6% of a live frame.
VertexNeighbours UncolouredVertexNeighbours(const mesh::Mesh& mesh,
                                            const std::vector<uint8_t>& have) {
  const int nv = mesh.num_vertices();
  VertexNeighbours adj;
  adj.offsets.assign(nv + 1, 0);
  for (const auto& tri : mesh.triangles) {
    for (int k = 0; k < 3; ++k) adj.offsets[tri[k] + 1] += 2 * !have[tri[k]];
  }
  for (int v = 0; v < nv; ++v) adj.offsets[v + 1] += adj.offsets[v];
  adj.neighbours.resize(adj.offsets[nv]);
  if (adj.neighbours.empty()) return adj;
  std::vector<int> fill(adj.offsets.begin(), adj.offsets.end() - 1);
  for (const auto& tri : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      const int v = tri[k];
      if (have[v]) continue;
      for (int j = 0; j < 3; ++j) {
        if (tri[j] != v) adj.neighbours[fill[v]++] = tri[j];
      }
    }
  }
  // A degenerate triangle (repeated vertex) leaves slots: point them at v.
  for (int v = 0; v < nv; ++v) {
    while (fill[v] < adj.offsets[v + 1]) adj.neighbours[fill[v]++] = v;
  }
  return adj;
}

// Colours for vertices without one (have == 0), spread from their coloured
// neighbours ring by ring. Returns false if no vertex had a colour.
bool DiffuseColors(const VertexNeighbours& adj, std::vector<Eigen::Vector3f>* colors,
                   std::vector<uint8_t>* have) {
  const int nv = static_cast<int>(colors->size());
  if (std::none_of(have->begin(), have->end(), [](uint8_t h) { return h != 0; }))
    return false;
  std::vector<int> frontier;
  for (int v = 0; v < nv; ++v) {
    if (!(*have)[v]) frontier.push_back(v);
  }
  std::vector<int> next;
  std::vector<std::pair<int, Eigen::Vector3f>> updates;
  while (!frontier.empty()) {
    updates.clear();
    next.clear();
    for (int v : frontier) {
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      int count = 0;
      for (int i = adj.offsets[v]; i < adj.offsets[v + 1]; ++i) {
        const int w = adj.neighbours[i];
        if ((*have)[w]) {
          sum += (*colors)[w];
          ++count;
        }
      }
      if (count > 0) {
        updates.emplace_back(v, sum / static_cast<float>(count));
      } else {
        next.push_back(v);
      }
    }
    if (updates.empty()) break;  // the rest is disconnected from every colour
    for (const auto& [v, c] : updates) {
      (*colors)[v] = c;
      (*have)[v] = 1;
    }
    frontier.swap(next);
  }
  return true;
}

// Nearest-centroid lookup into the previous frame, bucketed in cells.
class CentroidGrid {
 public:
  CentroidGrid(const std::vector<Eigen::Vector3f>& points, float cell)
      : points_(points), cell_(cell) {
    for (int i = 0; i < static_cast<int>(points.size()); ++i)
      cells_[Key(points[i])].push_back(i);
  }
  // Index of the nearest point within one cell, or -1.
  int Nearest(const Eigen::Vector3f& p) const {
    const Eigen::Vector3i k = Cell(p);
    int best = -1;
    float best_d = cell_ * cell_;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = cells_.find(Hash(k + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (int i : it->second) {
            const float d = (points_[i] - p).squaredNorm();
            if (d < best_d) {
              best_d = d;
              best = i;
            }
          }
        }
    return best;
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3f& p) const {
    return (p / cell_).array().floor().cast<int>();
  }
  static int64_t Hash(const Eigen::Vector3i& k) {
    return (int64_t(k.x()) * 73856093) ^ (int64_t(k.y()) * 19349663) ^
           (int64_t(k.z()) * 83492791);
  }
  int64_t Key(const Eigen::Vector3f& p) const { return Hash(Cell(p)); }
  const std::vector<Eigen::Vector3f>& points_;
  float cell_;
  std::unordered_map<int64_t, std::vector<int>> cells_;
};

core::Camera ScaledCamera(const core::Camera& camera, int downscale) {
  if (downscale == 1) return camera;
  // Pixel edges scale, centres sit at integers: u' = s (u + 0.5) - 0.5.
  const double s = 1.0 / downscale;
  core::Camera scaled = camera;
  scaled.width = std::max(1, camera.width / downscale);
  scaled.height = std::max(1, camera.height / downscale);
  scaled.K(0, 0) *= s;
  scaled.K(0, 1) *= s;
  scaled.K(1, 1) *= s;
  scaled.K(0, 2) = s * (camera.K(0, 2) + 0.5) - 0.5;
  scaled.K(1, 2) = s * (camera.K(1, 2) + 0.5) - 0.5;
  return scaled;
}

}  // namespace

Mode ParseMode(const std::string& name) {
  if (name == "atlas") return Mode::kAtlas;
  if (name == "vertex") return Mode::kVertex;
  ThrowInputError("unknown texture mode '{}'; use atlas or vertex", name);
}

const char* ModeName(Mode mode) { return mode == Mode::kAtlas ? "atlas" : "vertex"; }

void TextureOptions::Check() const {
  auto bad = [](const char* field, const std::string& what) {
    ThrowInputError("texture option {} {}", field, what);
  };
  if (!(depth_tolerance_m > 0)) bad("depth_tolerance_m", "must be > 0 (metres)");
  // Bounded: a margin wider than any image leaves no camera to texture from.
  if (!(edge_margin_px >= 0 && edge_margin_px <= 1000))
    bad("edge_margin_px", "must be in [0, 1000] px");
  if (!(min_cos >= 0 && min_cos < 1)) bad("min_cos", "must be in [0, 1)");
  if (!(smoothness >= 0 && smoothness <= 100)) bad("smoothness", "must be in [0, 100]");
  if (!(photo_consistency >= 0 && photo_consistency <= 100))
    bad("photo_consistency", "must be in [0, 100]");
  if (!(outlier_distance >= 0)) bad("outlier_distance", "must be >= 0");
  if (!(temporal_weight >= 0 && temporal_weight <= 100))
    bad("temporal_weight", "must be in [0, 100]");
  if (atlas_max_size < 64 || atlas_max_size > 16384)
    bad("atlas_max_size", fmt::format("must be in [64, 16384], got {}", atlas_max_size));
  if (padding < 0 || padding > 16) bad("padding", "must be in [0, 16]");
  if (visibility_downscale < 1 || visibility_downscale > 8)
    bad("visibility_downscale", "must be in [1, 8]");
  if (!(splat_max_edge_px > 0 && splat_max_edge_px <= 4))
    bad("splat_max_edge_px", "must be in (0, 4] pixels");
  if (visibility_max_width < 64) bad("visibility_max_width", "must be >= 64");
  if (!((fallback_color.array() >= 0).all() && (fallback_color.array() <= 1).all()))
    bad("fallback_color", "must be RGB in [0, 1]");
  expansion.Check();
  leveling.Check();
}

std::string TextureSummary::ToString() const {
  std::string s = fmt::format("{} triangles, {} cameras", triangles, cameras_used);
  if (mode == Mode::kAtlas) {
    s += fmt::format(", {} charts, atlas {}x{}{}", charts, atlas_width, atlas_height,
                     atlas_scale < 1 ? fmt::format(" (scaled {:.2f})", atlas_scale) : "");
  }
  s += fmt::format(", unseen {:.2f}%", 100 * unseen_share());
  if (leveling.seam_vertices > 0) {
    s += fmt::format(", seams {:.1f} -> {:.1f} levels RMS ({} unknowns, {} iterations)",
                     leveling.seam_rms_before, leveling.seam_rms_after, leveling.unknowns,
                     leveling.iterations);
  }
  s += fmt::format(
      " ({:.0f} ms: visibility {:.0f}, labels {:.0f}, levelling {:.0f}, atlas {:.0f})",
      total_ms, visibility_ms, labeling_ms, leveling_ms, atlas_ms);
  return s;
}

TemporalState MakeTemporalState(const mesh::Mesh& mesh, const std::vector<int>& labels) {
  TemporalState state;
  if (labels.size() != mesh.triangles.size()) return state;
  state.labels = labels;
  state.centroids.reserve(mesh.triangles.size());
  for (const auto& tri : mesh.triangles) {
    state.centroids.push_back(
        (mesh.positions[tri[0]] + mesh.positions[tri[1]] + mesh.positions[tri[2]]) /
        3.0f);
  }
  return state;
}

TemporalState TextureResult::NextState() const { return MakeTemporalState(mesh, labels); }

struct Texturer::Impl {
  std::vector<std::unique_ptr<render::Rasterizer>> rasterizers;
  std::vector<int> downscale;  // of each camera's depth buffer
  mutable std::mutex buffers_mutex;
  mutable std::vector<std::unique_ptr<render::RenderResult>> idle_buffers;

  std::unique_ptr<render::RenderResult> AcquireBuffers() const {
    std::lock_guard<std::mutex> lock(buffers_mutex);
    if (idle_buffers.empty()) return std::make_unique<render::RenderResult>();
    auto buffers = std::move(idle_buffers.back());
    idle_buffers.pop_back();
    return buffers;
  }
  void ReleaseBuffers(std::unique_ptr<render::RenderResult> buffers) const {
    std::lock_guard<std::mutex> lock(buffers_mutex);
    idle_buffers.push_back(std::move(buffers));
  }

  CameraView View(const core::Camera& camera, const render::Rasterizer& raster,
                  int downscale, const mesh::Mesh& mesh,
                  const std::vector<Eigen::Vector3f>& face_normals,
                  const std::vector<Eigen::Vector3f>& face_centroids,
                  const std::vector<Eigen::Vector3f>& vertex_normals,
                  const cv::Mat& image, const cv::Mat& mask,
                  const TextureOptions& options, bool per_vertex) const;
};

Texturer::Texturer(const core::Rig& rig, const TextureOptions& options)
    : rig_(rig), options_(options), impl_(std::make_unique<Impl>()) {
  options_.Check();
  rig_.Check();
  impl_->downscale.resize(rig_.size());
  impl_->rasterizers.resize(rig_.size());
  tbb::parallel_for(0, rig_.size(), [&](int c) {
    const core::Camera& camera = rig_.cameras[c];
    const int downscale =
        options_.mode == Mode::kVertex
            ? options_.visibility_downscale
            : std::max(1, (camera.width + options_.visibility_max_width - 1) /
                              options_.visibility_max_width);
    impl_->downscale[c] = downscale;
    impl_->rasterizers[c] =
        std::make_unique<render::Rasterizer>(ScaledCamera(camera, downscale));
  });
}

Texturer::~Texturer() = default;

CameraView Texturer::Impl::View(const core::Camera& camera,
                                const render::Rasterizer& raster, int downscale,
                                const mesh::Mesh& mesh,
                                const std::vector<Eigen::Vector3f>& face_normals,
                                const std::vector<Eigen::Vector3f>& face_centroids,
                                const std::vector<Eigen::Vector3f>& vertex_normals,
                                const cv::Mat& image, const cv::Mat& mask,
                                const TextureOptions& options, bool per_vertex) const {
  CameraView view;
  view.available = true;
  const int nv = mesh.num_vertices(), nt = mesh.num_triangles();
  render::RenderOptions render_options;
  render_options.shade = false;
  render_options.parallel = false;      // cameras already run in parallel
  render_options.triangle_ids = false;  // the depth test and Mask() need the depth only
  // Buffers from a pool, reused frame after frame (fresh pages cost more
  // than the rendering on this VM). A pool, not thread-local storage:
  // OpenCV's erode below may run another camera's View on this thread.
  std::unique_ptr<render::RenderResult> buffers = AcquireBuffers();
  struct Return {
    const Impl* impl;
    std::unique_ptr<render::RenderResult>* buffers;
    ~Return() { impl->ReleaseBuffers(std::move(*buffers)); }
  } give_back{this, &buffers};
  render::RenderResult& rendered = *buffers;
  const Eigen::Vector3f centre = camera.CentreInWorld().cast<float>();
  // Vertex mode: the facing test per vertex normal goes into `facing`,
  // indexed by vertex, first, so that the splat can leave out the vertices
  // that face away (a little beyond 90 degrees: at an occluder's outline
  // vertex normals turn away before its faces do).
  std::vector<uint8_t> away;
  if (per_vertex) {
    view.facing.resize(nv);
    away.resize(nv);
    static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float));
    VertexFacing(mesh.positions.data()->data(), vertex_normals.data()->data(), nv, centre,
                 view.facing.data(), away.data());
  }
  // Vertex mode against given masks may splat (TextureOptions); a mesh too
  // coarse for it in this camera is rasterized after all.
  const bool splat =
      per_vertex && options.splat_visibility && !mask.empty() &&
      raster.Splat(mesh, render_options, &rendered, &away) <= options.splat_max_edge_px;
  if (!splat) raster.Render(mesh, render_options, &rendered);
  view.splatted = splat;
  const cv::Mat& depth = rendered.depth;

  view.pixels.resize(nv);
  view.depth.resize(nv);
  view.vertex_ok.assign(nv, 0);
  // The rasterizer's own vertex projections, from its (downscaled) camera
  // back to full-resolution pixels: the inverse of ScaledCamera's
  // u' = (u + 0.5) / s - 0.5. Vertex mode leaves out the vertices that face
  // the camera less than min_cos (the blend takes no camera there), about
  // half of them, and the mask's footprint below is that of the others.
  cv::Point2i lo(camera.width, camera.height), hi(-1, -1);
  std::vector<int> candidates;  // in front, inside the image, facing enough
  candidates.reserve(nv);
  const float scale = static_cast<float>(downscale);
  const float x_end = camera.width - 0.5f, y_end = camera.height - 0.5f;
  for (int v = 0; v < nv; ++v) {
    if (per_vertex && !(view.facing[v] >= options.min_cos)) continue;
    const Eigen::Vector2f& scaled = rendered.vertex_pixels[v];
    if (!std::isfinite(scaled.x())) continue;  // nearer than near_m
    const Eigen::Vector2f px((scaled.x() + 0.5f) * scale - 0.5f,
                             (scaled.y() + 0.5f) * scale - 0.5f);
    if (!(px.x() >= -0.5f && px.y() >= -0.5f && px.x() < x_end && px.y() < y_end))
      continue;
    candidates.push_back(v);
    view.depth[v] = rendered.vertex_depth[v];
    view.pixels[v] = px;
    lo.x = std::min(lo.x, static_cast<int>(px.x()));
    lo.y = std::min(lo.y, static_cast<int>(px.y()));
    hi.x = std::max(hi.x, static_cast<int>(px.x()) + 1);
    hi.y = std::max(hi.y, static_cast<int>(px.y()) + 1);
  }
  if (hi.x < 0) return view;  // nothing in the image

  // The mask shrunk by the margin, over the mesh's footprint only. Without a
  // given mask, the mesh's own silhouette.
  const double margin = std::max(options.edge_margin_px > 0 ? 1.0 : 0.0,
                                 options.edge_margin_px * camera.width / 1624.0);
  const int r = static_cast<int>(std::ceil(margin));
  cv::Mat silhouette;
  int mask_scale = 1;
  if (!mask.empty()) {
    silhouette = mask;
  } else {
    silhouette = rendered.Mask();
    mask_scale = downscale;
  }
  const int pad = r + 2;
  const cv::Rect roi = cv::Rect(lo.x / mask_scale - pad, lo.y / mask_scale - pad,
                                (hi.x - lo.x) / mask_scale + 2 * pad + 1,
                                (hi.y - lo.y) / mask_scale + 2 * pad + 1) &
                       cv::Rect(0, 0, silhouette.cols, silhouette.rows);
  cv::Mat shrunk;
  const int mr =
      std::max(0, static_cast<int>(std::lround(r / static_cast<double>(mask_scale))));
  if (mr > 0) {
    cv::Mat binary;
    cv::compare(silhouette(roi), 127, binary, cv::CMP_GT);
    cv::erode(
        binary, shrunk,
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * mr + 1, 2 * mr + 1)),
        cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, 0);
  } else {
    cv::compare(silhouette(roi), 127, shrunk, cv::CMP_GT);
  }

  const float tolerance = static_cast<float>(options.depth_tolerance_m);
  const float s = 1.0f / downscale;
  // A splatted pixel holds the nearest vertex within half a pixel of its
  // centre, so a visible vertex on a slanted surface may lie behind it by
  // the depth run of half a pixel: z / f per pixel, times the tangent of
  // the viewing angle (capped where min_cos rejects the vertex anyway).
  const float half_pixel_per_m =
      splat ? 0.5f / static_cast<float>(raster.camera().fx()) : 0;
  const float min_facing = static_cast<float>(std::max(options.min_cos, 0.05));
  for (const int v : candidates) {
    float vertex_tolerance = tolerance;
    if (per_vertex && splat) {
      const float f = std::max(view.facing[v], min_facing);
      vertex_tolerance += half_pixel_per_m * view.depth[v] * std::sqrt(1 - f * f) / f;
    }
    const Eigen::Vector2f& px = view.pixels[v];
    // Nearest mask pixel; px >= -0.5 here, so truncation rounds.
    const float inv_scale = 1.0f / mask_scale;
    const int mx = static_cast<int>(px.x() * inv_scale + 0.5f) - roi.x;
    const int my = static_cast<int>(px.y() * inv_scale + 0.5f) - roi.y;
    if (mx < 0 || my < 0 || mx >= shrunk.cols || my >= shrunk.rows ||
        !shrunk.at<uint8_t>(my, mx))
      continue;
    // Depth test against the nearest depth-buffer pixels (the largest of
    // the 2x2 around the point, so that a vertex on a depth edge of its own
    // surface is not hidden by rounding).
    const float dx = s * (px.x() + 0.5f) - 0.5f, dy = s * (px.y() + 0.5f) - 0.5f;
    const int x0 = std::clamp(static_cast<int>(std::floor(dx)), 0, depth.cols - 1);
    const int y0 = std::clamp(static_cast<int>(std::floor(dy)), 0, depth.rows - 1);
    const int x1 = std::min(x0 + 1, depth.cols - 1),
              y1 = std::min(y0 + 1, depth.rows - 1);
    const float buffer = std::max({depth.at<float>(y0, x0), depth.at<float>(y0, x1),
                                   depth.at<float>(y1, x0), depth.at<float>(y1, x1)});
    if (view.depth[v] <= buffer + vertex_tolerance) view.vertex_ok[v] = 1;
  }
  if (per_vertex) return view;
  view.area.assign(nt, 0.0f);
  view.facing.assign(nt, 0.0f);
  view.color.assign(nt, Eigen::Vector3f::Zero());
  // Each seen vertex's colour, sampled once rather than once for each of the
  // six or so triangles around it.
  std::vector<Eigen::Vector3f> vertex_color(nv);
  for (int v = 0; v < nv; ++v) {
    if (view.vertex_ok[v])
      vertex_color[v] = SampleBgr(image, view.pixels[v].x(), view.pixels[v].y());
  }
  for (int f = 0; f < nt; ++f) {
    const Eigen::Vector3i& tri = mesh.triangles[f];
    if (!(view.vertex_ok[tri[0]] && view.vertex_ok[tri[1]] && view.vertex_ok[tri[2]]))
      continue;
    const float facing = face_normals[f].dot((centre - face_centroids[f]).normalized());
    if (!(facing >= options.min_cos)) continue;
    const Eigen::Vector2f a = view.pixels[tri[1]] - view.pixels[tri[0]];
    const Eigen::Vector2f b = view.pixels[tri[2]] - view.pixels[tri[0]];
    view.facing[f] = facing;
    view.color[f] =
        (vertex_color[tri[0]] + vertex_color[tri[1]] + vertex_color[tri[2]]) / 3.0f;
    // A minimum keeps sub-pixel candidates distinguishable from "none".
    view.area[f] = std::max(0.5f * std::abs(a.x() * b.y() - a.y() * b.x()), 1e-6f);
  }
  return view;
}

TextureResult Texturer::Texture(const mesh::Mesh& mesh,
                                const std::vector<cv::Mat>& images,
                                const std::vector<cv::Mat>& masks,
                                const TemporalState* previous) const {
  const auto start = Clock::now();
  mesh.Check();
  const int nc = rig_.size();
  if (static_cast<int>(images.size()) != nc) {
    ThrowInputError("texture: {} images for a rig of {} cameras", images.size(), nc);
  }
  if (!masks.empty() && static_cast<int>(masks.size()) != nc) {
    ThrowInputError("texture: {} masks for a rig of {} cameras", masks.size(), nc);
  }
  TextureResult result;
  TextureSummary& summary = result.summary;
  summary.mode = options_.mode;
  summary.triangles = mesh.num_triangles();
  summary.vertices = mesh.num_vertices();
  summary.triangles_per_camera.assign(nc, 0);
  for (int c = 0; c < nc; ++c) {
    const core::Camera& cam = rig_.cameras[c];
    if (images[c].empty()) {
      summary.cameras_missing.push_back(cam.name);
      continue;
    }
    if (images[c].type() != CV_8UC3 || images[c].cols != cam.width ||
        images[c].rows != cam.height) {
      ThrowInputError(
          "texture: the image of camera '{}' is {}x{} with {} channels; the calibration "
          "says "
          "{}x{} colour (BGR 8-bit)",
          cam.name, images[c].cols, images[c].rows, images[c].channels(), cam.width,
          cam.height);
    }
    if (!masks.empty() && !masks[c].empty() &&
        (masks[c].type() != CV_8UC1 || masks[c].cols != cam.width ||
         masks[c].rows != cam.height)) {
      ThrowInputError(
          "texture: the mask of camera '{}' is {}x{} with {} channels; expected {}x{} "
          "single-channel 8-bit",
          cam.name, masks[c].cols, masks[c].rows, masks[c].channels(), cam.width,
          cam.height);
    }
    ++summary.cameras_used;
  }
  if (!summary.cameras_missing.empty()) {
    summary.warnings.push_back(
        fmt::format("no image from camera(s) {}: textured from the others",
                    fmt::join(summary.cameras_missing, ", ")));
  }
  result.mesh = mesh;
  mesh::Mesh& out = result.mesh;
  out.corner_uvs.clear();
  out.texture.release();
  out.colors.clear();
  const int nv = mesh.num_vertices(), nt = mesh.num_triangles();
  if (nt == 0) {
    summary.total_ms = MsSince(start);
    return result;
  }

  // Face and vertex normals of the input as it is (a hull's normals may be
  // faceted; the face normals decide facing).
  std::vector<Eigen::Vector3f> face_normals(nt);
  std::vector<Eigen::Vector3f> vertex_normals(nv, Eigen::Vector3f::Zero());
  // Face centroids for the atlas's facing tests (vertex mode has none),
  // once for all the cameras rather than once in each camera's.
  const bool per_vertex = options_.mode == Mode::kVertex;
  std::vector<Eigen::Vector3f> face_centroids(per_vertex ? 0 : nt);
  for (int f = 0; f < nt; ++f) {
    const Eigen::Vector3i& tri = mesh.triangles[f];
    const Eigen::Vector3f n = (mesh.positions[tri[1]] - mesh.positions[tri[0]])
                                  .cross(mesh.positions[tri[2]] - mesh.positions[tri[0]]);
    const float length = n.norm();
    face_normals[f] =
        length > 1e-12f ? Eigen::Vector3f(n / length) : Eigen::Vector3f::Zero();
    if (!(length > 1e-12f)) ++summary.degenerate_triangles;
    if (!per_vertex) {
      face_centroids[f] =
          (mesh.positions[tri[0]] + mesh.positions[tri[1]] + mesh.positions[tri[2]]) /
          3.0f;
    }
    for (int k = 0; k < 3; ++k) vertex_normals[tri[k]] += n;
  }
  for (auto& n : vertex_normals) {
    const float length = n.norm();
    n = length > 0 ? Eigen::Vector3f(n / length) : Eigen::Vector3f::Zero();
  }

  // 1. Visibility per camera.
  auto phase = Clock::now();
  std::vector<CameraView> views(nc);
  std::vector<std::array<int, 2>> triangle_pairs;
  const auto view_all = [&] {
    tbb::parallel_for(0, nc, [&](int c) {
      if (images[c].empty()) return;
      const cv::Mat no_mask;
      const cv::Mat& mask = (!masks.empty() && !masks[c].empty()) ? masks[c] : no_mask;
      views[c] = impl_->View(rig_.cameras[c], *impl_->rasterizers[c], impl_->downscale[c],
                             mesh, face_normals, face_centroids, vertex_normals,
                             images[c], mask, options_, per_vertex);
    });
  };
  if (per_vertex) {
    view_all();
  } else {
    // The triangle pairs alongside the cameras: they need no view, and one
    // more task evens out the cores' load.
    tbb::parallel_invoke(view_all, [&] { triangle_pairs = TrianglePairs(mesh); });
  }
  summary.visibility_ms = MsSince(phase);
  for (const CameraView& view : views) summary.splatted_views += view.splatted;

  if (per_vertex) {
    // 2'. Vertex colours: the visible cameras blended, weighted by cos^2 of
    // the viewing angle times the pixel density (f / z)^2.
    phase = Clock::now();
    std::vector<Eigen::Vector3f> bgr(nv, Eigen::Vector3f::Zero());
    std::vector<uint8_t> have(nv, 0);
    // In blocks of vertices, camera by camera within a block: each camera's
    // per-vertex arrays are then read as a few streams at a time. Read
    // vertex by vertex across all cameras, 4 arrays of 13 cameras were more
    // streams than the prefetcher follows, and the blend waited on memory.
    // Each vertex still adds its cameras in order, so the sums are the same.
    const auto blend = [&](const tbb::blocked_range<int>& range) {
      const int v0 = range.begin(), n = range.end() - v0;
      std::vector<Eigen::Vector3f> sum(n, Eigen::Vector3f::Zero());
      std::vector<float> weight(n, 0.0f);
      for (int c = 0; c < nc; ++c) {
        const CameraView& view = views[c];
        if (!view.available || view.pixels.empty()) continue;
        const float fx = static_cast<float>(rig_.cameras[c].fx());
        for (int i = 0; i < n; ++i) {
          const int v = v0 + i;
          if (!view.vertex_ok[v]) continue;
          const float facing = view.facing[v];
          if (!(facing >= options_.min_cos)) continue;
          const float density = fx / view.depth[v];
          const float w = facing * facing * density * density;
          const Eigen::Vector2f& px = view.pixels[v];
          sum[i] += w * SampleBgr(images[c], px.x(), px.y());
          weight[i] += w;
        }
      }
      for (int i = 0; i < n; ++i) {
        if (weight[i] > 0) {
          bgr[v0 + i] = sum[i] / weight[i];
          have[v0 + i] = 1;
        }
      }
    };
    constexpr int kBlock = 2048;
    tbb::parallel_for(tbb::blocked_range<int>(0, nv, kBlock), blend);
    // Unseen: triangles none of whose vertices a camera saw directly.
    for (const auto& tri : mesh.triangles) {
      summary.unseen_triangles += !(have[tri[0]] || have[tri[1]] || have[tri[2]]);
    }
    if (!DiffuseColors(UncolouredVertexNeighbours(mesh, have), &bgr, &have)) {
      summary.warnings.push_back(
          "no camera sees any part of the mesh: flat fallback colour");
    }
    out.colors.resize(nv);
    for (int v = 0; v < nv; ++v) {
      out.colors[v] = have[v]
                          ? Eigen::Vector3f(bgr[v].z(), bgr[v].y(), bgr[v].x()) / 255.0f
                          : options_.fallback_color;
    }
    summary.atlas_ms = MsSince(phase);
    summary.total_ms = MsSince(start);
    return result;
  }

  // 2. Labels: cameras 0..nc-1, and nc for "no camera" (feasible only for
  // triangles without a candidate).
  phase = Clock::now();
  LabelingProblem problem;
  problem.num_nodes = nt;
  problem.num_labels = nc + 1;
  problem.data.assign(static_cast<size_t>(nt) * (nc + 1), kInfeasible);
  std::vector<int> previous_label(nt, -1);
  if (previous != nullptr && !previous->empty() && options_.temporal_weight > 0) {
    const CentroidGrid grid(previous->centroids, 0.03f);
    tbb::parallel_for(0, nt, [&](int f) {
      const Eigen::Vector3i& tri = mesh.triangles[f];
      const Eigen::Vector3f centroid =
          (mesh.positions[tri[0]] + mesh.positions[tri[1]] + mesh.positions[tri[2]]) /
          3.0f;
      const int nearest = grid.Nearest(centroid);
      if (nearest >= 0) previous_label[f] = previous->labels[nearest];
    });
  }
  const int32_t temporal_cost =
      static_cast<int32_t>(std::lround(options_.temporal_weight * kCostScale));
  std::vector<int> best_facing(nt, nc);
  // Each camera's per-triangle arrays, null for a camera without them: the
  // loop below reads every camera's for each triangle.
  std::vector<const float*> area_of(nc, nullptr), facing_of(nc, nullptr);
  std::vector<const Eigen::Vector3f*> color_of(nc, nullptr);
  for (int c = 0; c < nc; ++c) {
    if (!views[c].available || views[c].area.empty()) continue;
    area_of[c] = views[c].area.data();
    facing_of[c] = views[c].facing.data();
    color_of[c] = views[c].color.data();
  }
  // In blocks of triangles, each camera's arrays copied into the block's
  // buffers first, as the vertex blend does and for the same reason: three
  // arrays of 13 cameras read triangle by triangle are more streams than the
  // prefetcher follows. The arithmetic per triangle is as it was.
  constexpr int kTriangleBlock = 1024;
  const auto data_costs = [&](const tbb::blocked_range<int>& range) {
    const int f0 = range.begin(), n = range.end() - f0;
    std::vector<float> block_area(static_cast<size_t>(nc) * n),
        block_facing(block_area.size());
    std::vector<Eigen::Vector3f> block_color(block_area.size());
    for (int c = 0; c < nc; ++c) {
      if (area_of[c] == nullptr) continue;
      std::copy(area_of[c] + f0, area_of[c] + f0 + n, block_area.begin() + c * n);
      std::copy(facing_of[c] + f0, facing_of[c] + f0 + n, block_facing.begin() + c * n);
      std::copy(color_of[c] + f0, color_of[c] + f0 + n, block_color.begin() + c * n);
    }
    for (int t = 0; t < n; ++t) {
      const int f = f0 + t;
      // The candidates (cameras that see some of the triangle), the first 32
      // of them with their colours for the median.
      float best_area = 0, best_cos = -1;
      float channel[3][32];
      int candidates = 0;
      for (int c = 0; c < nc; ++c) {
        if (area_of[c] == nullptr) continue;
        const float area = block_area[c * n + t];
        best_area = std::max(best_area, area);
        if (area > 0 && block_facing[c * n + t] > best_cos) {
          best_cos = block_facing[c * n + t];
          best_facing[f] = c;
        }
        if (area > 0 && candidates < 32) {
          for (int k = 0; k < 3; ++k) channel[k][candidates] = block_color[c * n + t][k];
          ++candidates;
        }
      }
      int32_t* row = &problem.data[static_cast<size_t>(f) * (nc + 1)];
      if (best_area <= 0) {
        row[nc] = 0;
        continue;
      }
      // The median colour over the candidates, per channel: a dozen values,
      // sorted by insertion (nth_element's set-up cost more than the sort).
      Eigen::Vector3f median;
      for (int k = 0; k < 3; ++k) {
        float* v = channel[k];
        for (int i = 1; i < candidates; ++i) {
          const float x = v[i];
          int j = i;
          for (; j > 0 && v[j - 1] > x; --j) v[j] = v[j - 1];
          v[j] = x;
        }
        median[k] = v[candidates / 2];
      }
      const bool reject = options_.outlier_distance > 0 && candidates >= 3;
      bool any = false;
      for (int c = 0; c < nc; ++c) {
        if (area_of[c] == nullptr || block_area[c * n + t] <= 0) continue;
        const double distance = (block_color[c * n + t] - median).norm();
        if (reject && distance > options_.outlier_distance) continue;
        any = true;
        int32_t cost = static_cast<int32_t>(
            std::lround(kCostScale * (1.0 - block_area[c * n + t] / best_area +
                                      options_.photo_consistency * distance / 100.0)));
        if (previous_label[f] >= 0 && previous_label[f] != c) cost += temporal_cost;
        row[c] = cost;
      }
      if (!any) row[nc] = 0;
    }
  };
  tbb::parallel_for(tbb::blocked_range<int>(0, nt, kTriangleBlock), data_costs);
  problem.edges = triangle_pairs;
  problem.weights.assign(
      problem.edges.size(),
      static_cast<int32_t>(std::lround(options_.smoothness * kCostScale)));
  std::vector<int> labels;
  if (options_.selection == Selection::kBestView) {
    labels = best_facing;
    summary.initial_energy = summary.final_energy = LabelingEnergy(problem, labels);
  } else {
    labels = CheapestLabels(problem);
    const AlphaExpansionSummary expansion =
        AlphaExpansion(problem, &labels, options_.expansion);
    summary.initial_energy = expansion.energies.front();
    summary.final_energy = expansion.energies.back();
    summary.expansion_cycles = expansion.cycles;
  }
  result.labels.resize(nt);
  for (int f = 0; f < nt; ++f) {
    result.labels[f] = labels[f] == nc ? -1 : labels[f];
    if (labels[f] == nc) {
      ++summary.unseen_triangles;
    } else {
      ++summary.triangles_per_camera[labels[f]];
    }
  }
  summary.labeling_ms = MsSince(phase);

  // 3. Seam levelling.
  phase = Clock::now();
  std::vector<Eigen::Vector3f> corner_offsets;
  if (options_.seam_leveling) {
    // Lent to the levelling and given back: a copy was 13 MB a 5 mm frame.
    std::vector<std::vector<Eigen::Vector2f>> vertex_pixels(nc);
    for (int c = 0; c < nc; ++c) vertex_pixels[c] = std::move(views[c].pixels);
    corner_offsets = LevelSeams(mesh, result.labels, vertex_pixels, images,
                                options_.leveling, &summary.leveling);
    for (int c = 0; c < nc; ++c) views[c].pixels = std::move(vertex_pixels[c]);
  } else {
    corner_offsets.assign(3 * static_cast<size_t>(nt), Eigen::Vector3f::Zero());
  }
  summary.leveling_ms = MsSince(phase);

  // 4. Atlas: charts are connected triangles of one camera; each is copied
  // from its camera's image as the rectangle around its footprint.
  phase = Clock::now();
  std::vector<int> chart_of(nt, -1);
  std::vector<std::vector<int>> charts;
  {
    std::vector<int> offsets(nt + 1, 0);
    for (const auto& [a, b] : triangle_pairs) {
      ++offsets[a + 1];
      ++offsets[b + 1];
    }
    for (int f = 0; f < nt; ++f) offsets[f + 1] += offsets[f];
    std::vector<int> neighbours(offsets[nt]);
    std::vector<int> fill(offsets.begin(), offsets.end() - 1);
    for (const auto& [a, b] : triangle_pairs) {
      neighbours[fill[a]++] = b;
      neighbours[fill[b]++] = a;
    }
    std::vector<int> stack;
    for (int f = 0; f < nt; ++f) {
      if (chart_of[f] >= 0 || result.labels[f] < 0) continue;
      const int id = static_cast<int>(charts.size());
      charts.emplace_back();
      chart_of[f] = id;
      stack.assign(1, f);
      while (!stack.empty()) {
        const int g = stack.back();
        stack.pop_back();
        charts[id].push_back(g);
        for (int i = offsets[g]; i < offsets[g + 1]; ++i) {
          const int h = neighbours[i];
          if (chart_of[h] < 0 && result.labels[h] == result.labels[f]) {
            chart_of[h] = id;
            stack.push_back(h);
          }
        }
      }
    }
  }
  summary.charts = static_cast<int>(charts.size());

  // Colours of the unseen triangles' vertices: from the levelled colours of
  // the seen corners around them, then spread.
  std::vector<Eigen::Vector3f> vertex_bgr(nv, Eigen::Vector3f::Zero());
  std::vector<uint8_t> have(nv, 0);
  std::vector<int> unseen;
  for (int f = 0; f < nt; ++f) {
    if (result.labels[f] >= 0) continue;
    unseen.push_back(f);
  }
  if (!unseen.empty()) {
    // Only the unseen triangles' corners read these colours, directly or
    // through the diffusion (an uncoloured vertex's neighbours are corners
    // of its triangles, all unseen): the others are counted, not sampled
    // (sampling every seen corner was 760k samples a 5 mm frame).
    std::vector<uint8_t> needed(nv, 0);
    for (int f : unseen) {
      for (int k = 0; k < 3; ++k) needed[mesh.triangles[f][k]] = 1;
    }
    std::vector<float> count(nv, 0);
    for (int f = 0; f < nt; ++f) {
      const int c = result.labels[f];
      if (c < 0) continue;
      for (int k = 0; k < 3; ++k) {
        const int v = mesh.triangles[f][k];
        count[v] += 1;
        if (!needed[v]) continue;
        const Eigen::Vector2f& px = views[c].pixels[v];
        vertex_bgr[v] += SampleBgr(images[c], px.x(), px.y()) + corner_offsets[3 * f + k];
      }
    }
    for (int v = 0; v < nv; ++v) {
      if (count[v] > 0) {
        vertex_bgr[v] /= count[v];
        have[v] = 1;
      }
    }
    if (!DiffuseColors(UncolouredVertexNeighbours(mesh, have), &vertex_bgr, &have)) {
      summary.warnings.push_back(
          "no camera sees any part of the mesh: flat fallback colour");
    }
    const Eigen::Vector3f fallback(255 * options_.fallback_color.z(),
                                   255 * options_.fallback_color.y(),
                                   255 * options_.fallback_color.x());
    for (int v = 0; v < nv; ++v) {
      if (!have[v]) vertex_bgr[v] = fallback;
    }
  }

  // Chart rectangles in their cameras' images, padded.
  const int pad = options_.padding + 1;
  std::vector<cv::Rect> rois(charts.size());
  for (size_t i = 0; i < charts.size(); ++i) {
    const int c = result.labels[charts[i].front()];
    float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
    for (int f : charts[i]) {
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2f& px = views[c].pixels[mesh.triangles[f][k]];
        x0 = std::min(x0, px.x());
        y0 = std::min(y0, px.y());
        x1 = std::max(x1, px.x());
        y1 = std::max(y1, px.y());
      }
    }
    // Pixel centres at integers: pixel x spans [x - 0.5, x + 0.5).
    const int ix0 = static_cast<int>(std::floor(x0 + 0.5f)) - pad;
    const int iy0 = static_cast<int>(std::floor(y0 + 0.5f)) - pad;
    const int ix1 = static_cast<int>(std::floor(x1 + 0.5f)) + pad + 1;
    const int iy1 = static_cast<int>(std::floor(y1 + 0.5f)) + pad + 1;
    rois[i] = cv::Rect(ix0, iy0, ix1 - ix0, iy1 - iy0);
  }
  // Unseen triangles get a 2x2 cell each: their corners' colours on three
  // texel centres, which bilinear filtering interpolates over the triangle.
  constexpr int kCell = 2;
  double chart_area = 0;
  for (const cv::Rect& r : rois) chart_area += static_cast<double>(r.area());
  const double cell_area = static_cast<double>(unseen.size()) * kCell * kCell;
  const int max_size = options_.atlas_max_size;
  double scale = 1.0;
  std::vector<cv::Size> sizes;
  std::vector<cv::Point> corners;
  int width = 0, height = 0;
  for (int attempt = 0; attempt < 30; ++attempt) {
    sizes.clear();
    int widest = kCell;
    for (const cv::Rect& r : rois) {
      const cv::Size s(std::max(1, static_cast<int>(std::ceil(r.width * scale))),
                       std::max(1, static_cast<int>(std::ceil(r.height * scale))));
      sizes.push_back(s);
      widest = std::max(widest, s.width);
    }
    for (size_t i = 0; i < unseen.size(); ++i) sizes.emplace_back(kCell, kCell);
    // A near-square strip (shelves waste a little), widths rounded to 4.
    const double needed = chart_area * scale * scale + cell_area;
    width = std::max(widest, static_cast<int>(std::ceil(std::sqrt(needed * 1.1))));
    width = std::min(((width + 3) / 4) * 4, std::max(max_size, widest));
    corners = PackShelves(sizes, width, &height);
    height = ((height + 3) / 4) * 4;
    if (width <= max_size && height <= max_size) break;
    // Shrink the charts by the room they lack (the unseen cells keep their
    // size), and at least a little, so that rounding cannot stall it.
    const double room = static_cast<double>(max_size) * max_size * 0.85 - cell_area;
    if (room <= 0) break;
    const double shrink = std::min({0.97 * std::sqrt(room / (chart_area * scale * scale)),
                                    0.97 * static_cast<double>(max_size) / widest, 0.95});
    scale *= shrink;
  }
  if (width > max_size || height > max_size) {
    ThrowInputError(
        "texture: the charts do not fit into a {}x{} atlas even scaled down; "
        "raise --atlas",
        max_size, max_size);
  }
  summary.atlas_scale = scale;
  if (scale < 1.0) {
    summary.warnings.push_back(
        fmt::format("the charts need more than {}x{} texels at the cameras' resolution: "
                    "scaled by {:.2f}",
                    max_size, max_size, scale));
  }
  summary.atlas_width = width;
  summary.atlas_height = height;
  cv::Mat atlas(height, width, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat covered(height, width, CV_8UC1, cv::Scalar(0));
  out.corner_uvs.assign(3 * static_cast<size_t>(nt), Eigen::Vector2f::Zero());
  const float inv_w = 1.0f / width, inv_h = 1.0f / height;
  std::vector<double> covered_texels(charts.size(), 0);
  tbb::parallel_for(size_t{0}, charts.size(), [&](size_t i) {
    const int c = result.labels[charts[i].front()];
    const cv::Mat& image = images[c];
    const cv::Rect& roi = rois[i];
    const cv::Rect dst(corners[i], sizes[i]);
    // Copy the rectangle (the parts outside the image stay black; the
    // padding fill below replaces them).
    const cv::Rect inside = roi & cv::Rect(0, 0, image.cols, image.rows);
    if (scale == 1.0) {
      image(inside).copyTo(
          atlas(cv::Rect(dst.x + inside.x - roi.x, dst.y + inside.y - roi.y, inside.width,
                         inside.height)));
    } else {
      cv::Mat padded(roi.size(), CV_8UC3, cv::Scalar(0, 0, 0));
      image(inside).copyTo(padded(
          cv::Rect(inside.x - roi.x, inside.y - roi.y, inside.width, inside.height)));
      cv::resize(padded, atlas(dst), dst.size(), 0, 0, cv::INTER_AREA);
    }
    // UVs, then the seam offsets over each triangle's texels.
    const float sx = static_cast<float>(dst.width) / roi.width;
    const float sy = static_cast<float>(dst.height) / roi.height;
    for (int f : charts[i]) {
      Eigen::Vector2f texel[3];
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2f& px = views[c].pixels[mesh.triangles[f][k]];
        // Texel units inside the atlas: pixel x spans [x - 0.5, x + 0.5).
        texel[k] = Eigen::Vector2f(dst.x + (px.x() + 0.5f - roi.x) * sx,
                                   dst.y + (px.y() + 0.5f - roi.y) * sy);
        out.corner_uvs[3 * f + k] =
            Eigen::Vector2f(texel[k].x() * inv_w, texel[k].y() * inv_h);
      }
      const Eigen::Vector3f* offset = &corner_offsets[3 * static_cast<size_t>(f)];
      ForEachTexel(texel, width, height, [&](int x, int y, const Eigen::Vector3f& bary) {
        uint8_t& m = covered.at<uint8_t>(y, x);
        if (m) return;
        m = 255;
        const Eigen::Vector3f delta =
            bary[0] * offset[0] + bary[1] * offset[1] + bary[2] * offset[2];
        cv::Vec3b& texel_bgr = atlas.at<cv::Vec3b>(y, x);
        for (int k = 0; k < 3; ++k) {
          texel_bgr[k] = cv::saturate_cast<uint8_t>(texel_bgr[k] + delta[k]);
        }
      });
    }
    FillPadding(&atlas, &covered, dst, options_.padding + 1);
  });
  // Unseen triangles: corners on the centres of three texels of their cell,
  // the fourth texel the mean of the other corners (never sampled inside
  // the triangle, only by the mip levels).
  for (size_t u = 0; u < unseen.size(); ++u) {
    const int f = unseen[u];
    const cv::Point cell = corners[charts.size() + u];
    const Eigen::Vector2f origin(cell.x, cell.y);
    const Eigen::Vector2f texel[3] = {origin + Eigen::Vector2f(0.5f, 0.5f),
                                      origin + Eigen::Vector2f(1.5f, 0.5f),
                                      origin + Eigen::Vector2f(0.5f, 1.5f)};
    const Eigen::Vector3f col[3] = {vertex_bgr[mesh.triangles[f][0]],
                                    vertex_bgr[mesh.triangles[f][1]],
                                    vertex_bgr[mesh.triangles[f][2]]};
    auto put = [&](int dx, int dy, const Eigen::Vector3f& c) {
      atlas.at<cv::Vec3b>(cell.y + dy, cell.x + dx) =
          cv::Vec3b(cv::saturate_cast<uint8_t>(c[0]), cv::saturate_cast<uint8_t>(c[1]),
                    cv::saturate_cast<uint8_t>(c[2]));
    };
    put(0, 0, col[0]);
    put(1, 0, col[1]);
    put(0, 1, col[2]);
    put(1, 1, 0.5f * (col[1] + col[2]));
    for (int k = 0; k < 3; ++k) {
      out.corner_uvs[3 * f + k] =
          Eigen::Vector2f(texel[k].x() * inv_w, texel[k].y() * inv_h);
    }
  }
  double used = 0;
  for (const cv::Size& s : sizes) used += static_cast<double>(s.area());
  summary.atlas_fill = used / (static_cast<double>(width) * height);
  out.texture = atlas;
  summary.atlas_ms = MsSince(phase);
  summary.total_ms = MsSince(start);
  return result;
}

}  // namespace studio4d::texture
