// Tile-parallel rasterization in undistorted coordinates, deferred shading.
#include "studio4d/render/rasterizer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <opencv2/core.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/vector_clones.h"

namespace studio4d::render {

void RenderOptions::Check() const {
  S4D_CHECK(near_m > 0, "RenderOptions::near_m must be > 0, got {}", near_m);
  S4D_CHECK(tile_size >= 8 && tile_size <= 1024,
            "RenderOptions::tile_size must be in [8, 1024]");
  S4D_CHECK(ambient >= 0, "RenderOptions::ambient must be >= 0");
  S4D_CHECK(triangle_ids || !shade, "RenderOptions: shading needs triangle_ids");
}

cv::Mat RenderResult::Mask() const {
  cv::Mat mask;
  if (triangle_id.empty()) {  // a splat (the pixels that hold a vertex), or no ids
    cv::compare(depth, std::numeric_limits<float>::infinity(), mask, cv::CMP_LT);
  } else {
    cv::compare(triangle_id, 0, mask, cv::CMP_GE);
  }
  return mask;
}

Rasterizer::Rasterizer(const core::Camera& camera) : camera_(camera) {
  camera_.Check();
  undistorted_.create(camera.height, camera.width, CV_32FC2);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  tbb::parallel_for(0, camera.height, [&](int y) {
    cv::Vec2f* row = undistorted_.ptr<cv::Vec2f>(y);
    for (int x = 0; x < camera.width; ++x) {
      const auto u = camera_.PixelToUndistorted(Eigen::Vector2d(x, y));
      row[x] = u ? cv::Vec2f(static_cast<float>(u->x()), static_cast<float>(u->y()))
                 : cv::Vec2f(nan, nan);
    }
  });
  if (camera_.HasDistortion()) bow_per_px2_ = EdgeBowPerSquaredPixel();
}

double Rasterizer::EdgeBowPerSquaredPixel() const {
  // A segment of undistorted length l bows at most M2 l^2 / 8 from its chord
  // in pixels, where M2 bounds the second derivative of the pixel position
  // along any direction; and l <= L / s_min for a chord of L pixels, s_min the
  // smallest singular value of the pixel Jacobian. Both are taken over the
  // pixels the map covers, on a grid, with a safety factor for what falls
  // between its nodes (the lens model is a smooth polynomial).
  auto pixel = [&](double u, double v) {
    return camera_.NormalizedToPixel(camera_.Distort(Eigen::Vector2d(u, v)));
  };
  constexpr int kStep = 8;
  constexpr double h = 1e-3;
  double m2 = 0, s_min = std::numeric_limits<double>::infinity();
  for (int y = 0; y < camera_.height; y += kStep) {
    const cv::Vec2f* row = undistorted_.ptr<cv::Vec2f>(y);
    for (int x = 0; x < camera_.width; x += kStep) {
      const double u = row[x][0], v = row[x][1];
      if (!std::isfinite(u)) continue;
      const Eigen::Vector2d p = pixel(u, v);
      const Eigen::Vector2d pu = pixel(u + h, v), mu = pixel(u - h, v);
      const Eigen::Vector2d pv = pixel(u, v + h), mv = pixel(u, v - h);
      const Eigen::Vector2d uu = (pu - 2 * p + mu) / (h * h);
      const Eigen::Vector2d vv = (pv - 2 * p + mv) / (h * h);
      const Eigen::Vector2d uv = (pixel(u + h, v + h) - pixel(u + h, v - h) -
                                  pixel(u - h, v + h) + pixel(u - h, v - h)) /
                                 (4 * h * h);
      double squared = 0;
      for (int c = 0; c < 2; ++c) {
        // Spectral norm of the symmetric 2x2 Hessian of pixel coordinate c.
        const double norm =
            std::abs(0.5 * (uu[c] + vv[c])) + std::hypot(0.5 * (uu[c] - vv[c]), uv[c]);
        squared += norm * norm;
      }
      m2 = std::max(m2, std::sqrt(squared));
      Eigen::Matrix2d jacobian;
      jacobian.col(0) = (pu - mu) / (2 * h);
      jacobian.col(1) = (pv - mv) / (2 * h);
      const Eigen::Matrix2d jtj = jacobian.transpose() * jacobian;
      const double mean = 0.5 * jtj.trace();
      const double spread = std::hypot(0.5 * (jtj(0, 0) - jtj(1, 1)), jtj(0, 1));
      s_min = std::min(s_min, std::sqrt(std::max(0.0, mean - spread)));
    }
  }
  if (!(s_min > 0) || !std::isfinite(s_min)) return 1.0;  // degenerate: be generous
  return 1.5 * m2 / (8 * s_min * s_min);
}

namespace {

// A triangle ready to rasterize: edge functions in undistorted normalised
// coordinates scaled so that e0 + e1 + e2 = 1 inside (the barycentrics), and
// 1/z per vertex.
struct SetupTriangle {
  float a[3], b[3], c[3];  // lambda_i(u, v) = a_i u + b_i v + c_i
  float inv_z[3];
  int x0, y0, x1, y1;  // inclusive pixel bounding box
  int id;
};

struct ProjectedVertex {
  float u, v;    // undistorted normalised
  float z;       // depth in the camera
  float px, py;  // distorted pixel
  bool valid;
};

// The first pixel centre (integer) at or after x, at least 0; and the last
// at or before x, at most `last` (-1 when x < 0: an empty range). Pixel
// boxes are clamped to the image anyway, and without SSE4.1 std::floor and
// std::ceil are calls, four per triangle.
int FirstCentre(float x) {
  if (!(x > 0)) return 0;
  const int i = static_cast<int>(x);
  return i + (static_cast<float>(i) < x);
}
int LastCentre(float x, int last) {
  if (!(x >= 0)) return -1;
  return std::min(last, static_cast<int>(std::min(x, 2e9f)));
}

}  // namespace

// Working memory of Render(), kept with the result it renders into.
struct RenderResult::Scratch {
  std::vector<ProjectedVertex> vertices;
  std::vector<float> projected;  // ProjectPoints' five arrays, one after another
  std::vector<SetupTriangle> setups;
  std::vector<std::vector<int>> bins;
};

namespace {

// The pinhole-and-lens projection of ProjectVertices in float, for a run of
// points (x, y, z triplets), into separate arrays: a plain loop without
// branches that the AVX2 clone vectorises (it was a fifth of the vertex
// colours' cost). The arithmetic is the scalar code's, operation for
// operation (no contraction into fused multiply-adds in any clone), so
// every clone gives the same pixels.
struct LensModel {
  float r[9], t[3];
  float k1, k2, p1, p2, k3, fx, fy, cx, cy, skew;
};

S4D_VECTOR_CLONES void ProjectPoints(const LensModel& m, const float* __restrict points,
                                     int n, float* __restrict u, float* __restrict v,
                                     float* __restrict z, float* __restrict px,
                                     float* __restrict py) {
  for (int i = 0; i < n; ++i) {
    const float wx = points[3 * i], wy = points[3 * i + 1], wz = points[3 * i + 2];
    // Eigen's R * p + t for 3x3 float: each row's sum unrolled as Eigen
    // splits it, the first term plus the sum of the other two.
    const float cxw = m.r[0] * wx + (m.r[1] * wy + m.r[2] * wz) + m.t[0];
    const float cyw = m.r[3] * wx + (m.r[4] * wy + m.r[5] * wz) + m.t[1];
    const float czw = m.r[6] * wx + (m.r[7] * wy + m.r[8] * wz) + m.t[2];
    const float inv_z = 1.0f / czw;
    const float x = cxw * inv_z, y = cyw * inv_z;
    const float r2 = x * x + y * y;
    const float radial = 1.0f + r2 * (m.k1 + r2 * (m.k2 + r2 * m.k3));
    const float xd = x * radial + 2.0f * m.p1 * x * y + m.p2 * (r2 + 2.0f * x * x);
    const float yd = y * radial + m.p1 * (r2 + 2.0f * y * y) + 2.0f * m.p2 * x * y;
    u[i] = x;
    v[i] = y;
    z[i] = czw;
    px[i] = m.fx * xd + m.skew * yd + m.cx;
    py[i] = m.fy * yd + m.cy;
  }
}

}  // namespace

void Rasterizer::ProjectVertices(const mesh::Mesh& mesh, const RenderOptions& options,
                                 RenderResult* result, const std::vector<uint8_t>* skip,
                                 bool records) const {
  if (!result->scratch) result->scratch = std::make_shared<RenderResult::Scratch>();
  RenderResult::Scratch& scratch = *result->scratch;
  std::vector<ProjectedVertex>& vertices = scratch.vertices;
  const size_t count = mesh.positions.size();
  vertices.resize(records ? count : 0);
  result->vertex_pixels.resize(count);
  result->vertex_depth.resize(count);
  // The lens model in float: pixel positions only bound the triangles' pixel
  // boxes (which allow 1e-3 px for rounding) and seed texture lookups.
  LensModel m;
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col)
      m.r[3 * row + col] = static_cast<float>(camera_.R(row, col));
    m.t[row] = static_cast<float>(camera_.t[row]);
  }
  m.k1 = static_cast<float>(camera_.dist[0]);
  m.k2 = static_cast<float>(camera_.dist[1]);
  m.p1 = static_cast<float>(camera_.dist[2]);
  m.p2 = static_cast<float>(camera_.dist[3]);
  m.k3 = static_cast<float>(camera_.dist[4]);
  m.fx = static_cast<float>(camera_.fx());
  m.fy = static_cast<float>(camera_.fy());
  m.cx = static_cast<float>(camera_.cx());
  m.cy = static_cast<float>(camera_.cy());
  m.skew = static_cast<float>(camera_.skew());
  static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  scratch.projected.resize(5 * count);
  float* const arrays = scratch.projected.data();
  auto project_range = [&](size_t begin, size_t end) {
    // The projection of the range into the arrays, then each vertex's
    // record: skipped ones and those nearer than near_m have no pixel.
    const int n = static_cast<int>(end - begin);
    float *u = arrays + begin, *v = u + count, *z = v + count, *px = z + count,
          *py = px + count;
    ProjectPoints(m, mesh.positions[begin].data(), n, u, v, z, px, py);
    if (!records) {
      // The arrays alone, without a branch per vertex: a record per vertex
      // and camera was a store stream more than the splat reads.
      float* depth = result->vertex_depth.data() + begin;
      Eigen::Vector2f* pixel = result->vertex_pixels.data() + begin;
      const uint8_t* skipped = skip ? skip->data() + begin : nullptr;
      for (int k = 0; k < n; ++k) {
        const bool out = skipped != nullptr && skipped[k] != 0;
        const bool valid = !out && z[k] >= options.near_m;
        depth[k] = out ? nan : z[k];
        pixel[k] = valid ? Eigen::Vector2f(px[k], py[k]) : Eigen::Vector2f(nan, nan);
      }
      return;
    }
    for (int k = 0; k < n; ++k) {
      const size_t i = begin + k;
      ProjectedVertex& out = vertices[i];
      if (skip && (*skip)[i]) {
        out.valid = false;
        result->vertex_depth[i] = nan;
        result->vertex_pixels[i].setConstant(nan);
        continue;
      }
      out.valid = z[k] >= options.near_m;
      out.z = z[k];
      result->vertex_depth[i] = z[k];
      if (!out.valid) {
        result->vertex_pixels[i].setConstant(nan);
        continue;
      }
      out.u = u[k];
      out.v = v[k];
      out.px = px[k];
      out.py = py[k];
      result->vertex_pixels[i] = Eigen::Vector2f(px[k], py[k]);
    }
  };
  if (count == 0) return;
  if (options.parallel) {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 4096),
                      [&](const auto& r) { project_range(r.begin(), r.end()); });
  } else {
    project_range(0, count);
  }
}

RenderResult Rasterizer::Render(const mesh::Mesh& mesh,
                                const RenderOptions& options) const {
  RenderResult result;
  Render(mesh, options, &result);
  return result;
}

void Rasterizer::Render(const mesh::Mesh& mesh, const RenderOptions& options,
                        RenderResult* output) const {
  options.Check();
  const int width = camera_.width, height = camera_.height;
  RenderResult& result = *output;
  result.depth.create(height, width, CV_32F);
  result.depth.setTo(std::numeric_limits<float>::infinity());
  if (options.triangle_ids) {
    result.triangle_id.create(height, width, CV_32S);
    result.triangle_id.setTo(-1);
  } else {
    result.triangle_id.release();
  }

  // 1. Vertices into the camera.
  ProjectVertices(mesh, options, &result);
  const std::vector<ProjectedVertex>& vertices = result.scratch->vertices;

  // 2. Triangle setup, and (in parallel) binning into tiles.
  const int tile = options.tile_size;
  const int tiles_x = (width + tile - 1) / tile, tiles_y = (height + tile - 1) / tile;
  // One triangle's pixels in [x0, x1] x [y0, y1]: depth test on z, and the
  // ids with_ids (options.triangle_ids).
  auto draw_pixels = [&](auto with_ids, const SetupTriangle& s, int x0, int x1, int y0,
                         int y1) {
    for (int y = y0; y <= y1; ++y) {
      const cv::Vec2f* uv = undistorted_.ptr<cv::Vec2f>(y);
      float* depth = result.depth.ptr<float>(y);
      int32_t* ids = with_ids ? result.triangle_id.ptr<int32_t>(y) : nullptr;
      for (int x = x0; x <= x1; ++x) {
        const float u = uv[x][0], v = uv[x][1];
        const float l0 = s.a[0] * u + s.b[0] * v + s.c[0];
        const float l1 = s.a[1] * u + s.b[1] * v + s.c[1];
        const float l2 = s.a[2] * u + s.b[2] * v + s.c[2];
        // NaN (pixels with no undistortion) fails these comparisons.
        if (!(l0 >= 0 && l1 >= 0 && l2 >= 0)) continue;
        const float z = 1.0f / (l0 * s.inv_z[0] + l1 * s.inv_z[1] + l2 * s.inv_z[2]);
        if (z < depth[x]) {
          depth[x] = z;
          if constexpr (with_ids) ids[x] = s.id;
        }
      }
    }
  };
  auto draw = [&](const SetupTriangle& s, int x0, int x1, int y0, int y1) {
    if (options.triangle_ids) {
      draw_pixels(std::true_type(), s, x0, x1, y0, y1);
    } else {
      draw_pixels(std::false_type(), s, x0, x1, y0, y1);
    }
  };
  // On one thread the triangles are drawn as they are set up, in index
  // order: each pixel then sees them in the order the tiles' bins would
  // give (ties in depth go to the lower index either way), without the
  // setups stored and binned (most of a 5 mm hull's triangles cover one or
  // two pixels, and storing, binning and reading them back cost more).
  const bool immediate = !options.parallel;
  std::vector<SetupTriangle>& setups = result.scratch->setups;
  setups.clear();
  if (!immediate) setups.reserve(mesh.triangles.size());
  const bool distorted = camera_.HasDistortion();
  for (int id = 0; id < mesh.num_triangles(); ++id) {
    const Eigen::Vector3i& tri = mesh.triangles[id];
    const ProjectedVertex& v0 = vertices[tri[0]];
    const ProjectedVertex& v1 = vertices[tri[1]];
    const ProjectedVertex& v2 = vertices[tri[2]];
    if (!(v0.valid && v1.valid && v2.valid)) continue;
    // Twice the signed area in (u, v); y points down, so a triangle that is
    // counter-clockwise seen from the camera has negative area.
    const float area2 = (v1.u - v0.u) * (v2.v - v0.v) - (v2.u - v0.u) * (v1.v - v0.v);
    if (area2 == 0.0f || !std::isfinite(area2)) continue;
    if (options.cull_back_faces && area2 > 0) continue;
    float x_min = std::min({v0.px, v1.px, v2.px}),
          x_max = std::max({v0.px, v1.px, v2.px});
    float y_min = std::min({v0.py, v1.py, v2.py}),
          y_max = std::max({v0.py, v1.py, v2.py});
    const bool large = x_max - x_min > 16 || y_max - y_min > 16;
    if (distorted && large) {
      // Large triangles: distorted edges bow away from their chords, so take
      // the box of points sampled along the edges (distortion is smooth, so
      // the 1-pixel margin below covers what falls between samples).
      const ProjectedVertex* corner[3] = {&v0, &v1, &v2};
      for (int e = 0; e < 3; ++e) {
        const ProjectedVertex& p = *corner[e];
        const ProjectedVertex& q = *corner[(e + 1) % 3];
        constexpr int kSamples = 16;
        for (int s = 1; s < kSamples; ++s) {
          const double f = double(s) / kSamples;
          const Eigen::Vector2d pixel = camera_.NormalizedToPixel(camera_.Distort(
              Eigen::Vector2d(p.u + f * (q.u - p.u), p.v + f * (q.v - p.v))));
          x_min = std::min(x_min, float(pixel.x()));
          x_max = std::max(x_max, float(pixel.x()));
          y_min = std::min(y_min, float(pixel.y()));
          y_max = std::max(y_max, float(pixel.y()));
        }
      }
    }
    SetupTriangle s;
    if (large) {
      s.x0 = std::max(0, int(std::floor(x_min)) - 1);
      s.y0 = std::max(0, int(std::floor(y_min)) - 1);
      s.x1 = std::min(width - 1, int(std::ceil(x_max)) + 1);
      s.y1 = std::min(height - 1, int(std::ceil(y_max)) + 1);
    } else {
      // Only the pixel centres (integers) inside the vertices' box, widened by
      // how far a distorted edge can bow from its chord, and by the float
      // rounding of the pixel positions. Most triangles of a dense mesh are
      // a pixel or two across, so a loose box would cost several times the
      // pixels they cover.
      const float w = x_max - x_min, h = y_max - y_min;
      const float margin = static_cast<float>(bow_per_px2_) * (w * w + h * h) + 1e-3f;
      s.x0 = FirstCentre(x_min - margin);
      s.y0 = FirstCentre(y_min - margin);
      s.x1 = LastCentre(x_max + margin, width - 1);
      s.y1 = LastCentre(y_max + margin, height - 1);
    }
    if (s.x0 > s.x1 || s.y0 > s.y1) continue;
    const float inv_area2 = 1.0f / area2;
    const ProjectedVertex* p[3] = {&v0, &v1, &v2};
    for (int i = 0; i < 3; ++i) {
      // lambda_i is the edge function of the edge opposite vertex i.
      const ProjectedVertex& a = *p[(i + 1) % 3];
      const ProjectedVertex& b = *p[(i + 2) % 3];
      s.a[i] = (a.v - b.v) * inv_area2;
      s.b[i] = (b.u - a.u) * inv_area2;
      s.c[i] = (a.u * b.v - b.u * a.v) * inv_area2;
      s.inv_z[i] = 1.0f / p[i]->z;
    }
    s.id = id;
    if (immediate) {
      draw(s, s.x0, s.x1, s.y0, s.y1);
    } else {
      setups.push_back(s);
    }
  }
  if (!immediate) {
    std::vector<std::vector<int>>& bins = result.scratch->bins;
    bins.resize(size_t(tiles_x) * tiles_y);
    for (auto& bin : bins) bin.clear();
    for (int i = 0; i < static_cast<int>(setups.size()); ++i) {
      const SetupTriangle& s = setups[i];
      for (int ty = s.y0 / tile; ty <= s.y1 / tile; ++ty) {
        for (int tx = s.x0 / tile; tx <= s.x1 / tile; ++tx)
          bins[ty * tiles_x + tx].push_back(i);
      }
    }
    // 3. Rasterize each tile in parallel: depth test on z, ids.
    tbb::parallel_for(0, tiles_x * tiles_y, [&](int tile_index) {
      const int tx = tile_index % tiles_x, ty = tile_index / tiles_x;
      const int tile_x0 = tx * tile, tile_y0 = ty * tile;
      const int tile_x1 = std::min(width, tile_x0 + tile) - 1;
      const int tile_y1 = std::min(height, tile_y0 + tile) - 1;
      for (int index : bins[tile_index]) {
        const SetupTriangle& s = setups[index];
        draw(s, std::max(s.x0, tile_x0), std::min(s.x1, tile_x1), std::max(s.y0, tile_y0),
             std::min(s.y1, tile_y1));
      }
    });
  }
  if (!options.shade) {
    result.color.release();
    return;
  }

  // 4. Deferred shading of the visible pixels only.
  result.color.create(height, width, CV_8UC3);
  result.color.setTo(cv::Scalar::all(0));
  const bool textured = mesh.has_texture();
  const bool coloured = mesh.has_colors();
  const bool smooth = options.smooth_normals && mesh.has_normals();
  auto shade_rows = [&](int y_begin, int y_end) {
    for (int y = y_begin; y < y_end; ++y) {
      const int32_t* ids = result.triangle_id.ptr<int32_t>(y);
      cv::Vec3b* out = result.color.ptr<cv::Vec3b>(y);
      for (int x = 0; x < width; ++x) {
        const int id = ids[x];
        if (id < 0) continue;
        const Eigen::Vector3i& tri = mesh.triangles[id];
        const Eigen::Vector3f bary = Barycentrics(mesh, id, x, y);
        Eigen::Vector3f albedo = options.default_albedo;
        if (textured) {
          const Eigen::Vector2f uv = bary[0] * mesh.corner_uvs[3 * id] +
                                     bary[1] * mesh.corner_uvs[3 * id + 1] +
                                     bary[2] * mesh.corner_uvs[3 * id + 2];
          // glTF UVs: (0, 0) is the top-left corner of the top-left texel.
          const float tx_f = uv.x() * mesh.texture.cols - 0.5f;
          const float ty_f = uv.y() * mesh.texture.rows - 0.5f;
          const int tx0 = std::clamp(int(std::floor(tx_f)), 0, mesh.texture.cols - 1);
          const int ty0 = std::clamp(int(std::floor(ty_f)), 0, mesh.texture.rows - 1);
          const int tx1 = std::min(tx0 + 1, mesh.texture.cols - 1);
          const int ty1 = std::min(ty0 + 1, mesh.texture.rows - 1);
          const float fx = std::clamp(tx_f - tx0, 0.0f, 1.0f);
          const float fy = std::clamp(ty_f - ty0, 0.0f, 1.0f);
          const cv::Vec3b& c00 = mesh.texture.at<cv::Vec3b>(ty0, tx0);
          const cv::Vec3b& c01 = mesh.texture.at<cv::Vec3b>(ty0, tx1);
          const cv::Vec3b& c10 = mesh.texture.at<cv::Vec3b>(ty1, tx0);
          const cv::Vec3b& c11 = mesh.texture.at<cv::Vec3b>(ty1, tx1);
          for (int k = 0; k < 3; ++k) {
            const float top = c00[k] + fx * (c01[k] - c00[k]);
            const float bottom = c10[k] + fx * (c11[k] - c10[k]);
            albedo[2 - k] = (top + fy * (bottom - top)) / 255.0f;  // BGR -> RGB
          }
        } else if (coloured) {
          albedo = bary[0] * mesh.colors[tri[0]] + bary[1] * mesh.colors[tri[1]] +
                   bary[2] * mesh.colors[tri[2]];
        }
        float shading = 1.0f;
        if (!options.lights.empty()) {
          const Eigen::Vector3f point = bary[0] * mesh.positions[tri[0]] +
                                        bary[1] * mesh.positions[tri[1]] +
                                        bary[2] * mesh.positions[tri[2]];
          Eigen::Vector3f normal =
              smooth ? Eigen::Vector3f(bary[0] * mesh.normals[tri[0]] +
                                       bary[1] * mesh.normals[tri[1]] +
                                       bary[2] * mesh.normals[tri[2]])
                     : Eigen::Vector3f(
                           (mesh.positions[tri[1]] - mesh.positions[tri[0]])
                               .cross(mesh.positions[tri[2]] - mesh.positions[tri[0]]));
          normal.normalize();
          shading = options.ambient;
          for (const PointLight& light : options.lights) {
            const Eigen::Vector3f l = (light.position_in_world - point).normalized();
            shading += light.intensity * std::max(0.0f, normal.dot(l));
          }
        }
        const Eigen::Vector3f rgb =
            (albedo * shading * 255.0f).cwiseMin(255.0f).cwiseMax(0.0f);
        out[x] = cv::Vec3b(static_cast<uint8_t>(rgb.z() + 0.5f),
                           static_cast<uint8_t>(rgb.y() + 0.5f),
                           static_cast<uint8_t>(rgb.x() + 0.5f));
      }
    }
  };
  if (options.parallel) {
    tbb::parallel_for(tbb::blocked_range<int>(0, height, 16),
                      [&](const auto& r) { shade_rows(r.begin(), r.end()); });
  } else {
    shade_rows(0, height);
  }
}

float Rasterizer::Splat(const mesh::Mesh& mesh, const RenderOptions& options,
                        RenderResult* output, const std::vector<uint8_t>* skip) const {
  options.Check();
  const int width = camera_.width, height = camera_.height;
  RenderResult& result = *output;
  result.depth.create(height, width, CV_32F);
  result.depth.setTo(std::numeric_limits<float>::infinity());
  result.triangle_id.release();
  result.color.release();
  S4D_CHECK(!skip || skip->size() == mesh.positions.size(),
            "{} skip flags for {} vertices", skip ? skip->size() : 0,
            mesh.positions.size());
  ProjectVertices(mesh, options, &result, skip, /*records=*/false);
  // A vertex without a pixel (skipped, nearer than near_m) has NaN there.
  const std::vector<Eigen::Vector2f>& pixels = result.vertex_pixels;
  const std::vector<float>& z = result.vertex_depth;
  for (size_t i = 0; i < pixels.size(); ++i) {
    // Nearest pixel centre; the comparisons also drop NaN positions.
    const float px = pixels[i].x(), py = pixels[i].y();
    if (!(px >= -0.5f && py >= -0.5f && px < width - 0.5f && py < height - 0.5f))
      continue;
    float& depth =
        result.depth.at<float>(static_cast<int>(py + 0.5f), static_cast<int>(px + 0.5f));
    depth = std::min(depth, z[i]);
  }
  // The density figure: projected edge lengths of evenly spaced triangles.
  const int nt = mesh.num_triangles();
  const int step = std::max(1, nt / 1000);
  std::vector<float> lengths;
  lengths.reserve(nt / step + 1);
  for (int f = 0; f < nt; f += step) {
    const Eigen::Vector3i& tri = mesh.triangles[f];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2f& a = pixels[tri[k]];
      const Eigen::Vector2f& b = pixels[tri[(k + 1) % 3]];
      if (!std::isnan(a.x()) && !std::isnan(b.x()))
        lengths.push_back(std::hypot(a.x() - b.x(), a.y() - b.y()));
    }
  }
  if (lengths.empty()) return std::numeric_limits<float>::infinity();
  std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
  return lengths[lengths.size() / 2];
}

Eigen::Vector3f Rasterizer::Barycentrics(const mesh::Mesh& mesh, int id, int x,
                                         int y) const {
  const Eigen::Vector3i& tri = mesh.triangles[id];
  const Eigen::Matrix3f R = camera_.R.cast<float>();
  const Eigen::Vector3f t = camera_.t.cast<float>();
  Eigen::Vector3f p[3];
  for (int i = 0; i < 3; ++i) p[i] = R * mesh.positions[tri[i]] + t;
  const cv::Vec2f uv = undistorted_.at<cv::Vec2f>(y, x);
  // The ray through the pixel is d = (u, v, 1); solve d * s = sum w_i p_i with
  // sum w_i = 1 as a plane intersection, then barycentrics from sub-areas.
  const Eigen::Vector3f d(uv[0], uv[1], 1.0f);
  const Eigen::Vector3f n = (p[1] - p[0]).cross(p[2] - p[0]);
  const float denom = n.dot(d);
  if (std::abs(denom) < 1e-20f) return Eigen::Vector3f(1.0f / 3, 1.0f / 3, 1.0f / 3);
  const Eigen::Vector3f q = d * (n.dot(p[0]) / denom);
  const float inv = 1.0f / n.squaredNorm();
  const float w0 = n.dot((p[1] - q).cross(p[2] - q)) * inv;
  const float w1 = n.dot((p[2] - q).cross(p[0] - q)) * inv;
  return Eigen::Vector3f(w0, w1, 1.0f - w0 - w1);
}

}  // namespace studio4d::render
