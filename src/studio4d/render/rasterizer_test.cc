// Tests of the rasterizer against exact geometry: silhouettes against the
// projected corners and against per-pixel ray casting (with distortion),
// depth against ray-plane intersection, colours and texture lookups.
#include "studio4d/render/rasterizer.h"

#include <limits>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "studio4d/core/error.h"

namespace studio4d::render {
namespace {

using Eigen::Vector3d;
using Eigen::Vector3f;

// An axis-aligned box with outward, counter-clockwise triangles (12 of them).
mesh::Mesh Box(const Vector3f& lo, const Vector3f& hi) {
  mesh::Mesh m;
  for (int i = 0; i < 8; ++i) {
    m.positions.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(),
                             i & 4 ? hi.z() : lo.z());
  }
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.triangles.emplace_back(q[0], q[1], q[2]);
    m.triangles.emplace_back(q[0], q[2], q[3]);
  }
  return m;
}

// An n x n grid of quads spanning origin + [0,1]^2 (a, b), for planes.
mesh::Mesh Grid(const Vector3f& origin, const Vector3f& a, const Vector3f& b, int n) {
  mesh::Mesh m;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      m.positions.push_back(origin + a * (float(i) / n) + b * (float(j) / n));
    }
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const int v = j * (n + 1) + i;
      m.triangles.emplace_back(v, v + 1, v + n + 2);
      m.triangles.emplace_back(v, v + n + 2, v + n + 1);
    }
  }
  return m;
}

// `more`'s vertices and triangles added to `scene` (two meshes as one).
void Append(const mesh::Mesh& more, mesh::Mesh* scene) {
  const int offset = scene->num_vertices();
  scene->positions.insert(scene->positions.end(), more.positions.begin(),
                          more.positions.end());
  for (const auto& t : more.triangles)
    scene->triangles.push_back(t + Eigen::Vector3i::Constant(offset));
}

core::Camera StudioCamera(bool distorted) {
  core::Camera c;
  c.name = "cam";
  c.width = 406;
  c.height = 309;
  c.K << 260, 0, 203.5, 0, 261, 154.2, 0, 0, 1;
  if (distorted) c.dist = {-0.25, 0.09, 0.0005, -0.0004, 0.0};
  const Vector3d centre(2.4, 0.7, 1.9);
  c.R = core::LookAtRotation(centre, Vector3d(0, 0, 0.9));
  c.t = -c.R * centre;
  return c;
}

// Ray vs axis-aligned box (slab test): does the ray hit it in front?
bool RayHitsBox(const core::Ray& ray, const Vector3d& lo, const Vector3d& hi) {
  double t0 = 0, t1 = 1e30;
  for (int k = 0; k < 3; ++k) {
    const double inv = 1.0 / ray.direction[k];
    double a = (lo[k] - ray.origin[k]) * inv, b = (hi[k] - ray.origin[k]) * inv;
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  return t0 <= t1;
}

TEST(Rasterizer, BoxSilhouetteMatchesRayCastingWithDistortion) {
  for (bool distorted : {false, true}) {
    const core::Camera camera = StudioCamera(distorted);
    const Rasterizer rasterizer(camera);
    const Vector3f lo(-0.3f, -0.2f, 0.1f), hi(0.25f, 0.35f, 1.7f);
    RenderOptions options;
    options.shade = false;
    const RenderResult result = rasterizer.Render(Box(lo, hi), options);
    int covered = 0, mismatches = 0;
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        const auto ray = camera.BackProject(Eigen::Vector2d(x, y));
        ASSERT_TRUE(ray.has_value());
        const bool truth = RayHitsBox(*ray, lo.cast<double>(), hi.cast<double>());
        const bool ours = result.triangle_id.at<int>(y, x) >= 0;
        covered += truth;
        mismatches += truth != ours;
      }
    }
    EXPECT_GT(covered, 5000);
    // Exact coverage: only float rounding at pixel centres that lie on an edge
    // can disagree (none expected in practice).
    EXPECT_LE(mismatches, 2) << "distorted=" << distorted;
  }
}

TEST(Rasterizer, BoxSilhouetteMatchesTheHullOfProjectedCorners) {
  const core::Camera camera = StudioCamera(false);
  const Rasterizer rasterizer(camera);
  const Vector3f lo(-0.3f, -0.2f, 0.1f), hi(0.25f, 0.35f, 1.7f);
  RenderOptions options;
  options.shade = false;
  const mesh::Mesh box = Box(lo, hi);
  const cv::Mat mask = rasterizer.Render(box, options).Mask();
  // Convex hull of the 8 projected corners (gift wrapping is enough for 8).
  std::vector<Eigen::Vector2d> corners;
  for (const auto& p : box.positions) {
    Eigen::Vector2d pixel;
    ASSERT_TRUE(camera.Project(p.cast<double>(), &pixel));
    corners.push_back(pixel);
  }
  std::vector<Eigen::Vector2d> hull;
  int start = 0;
  for (int i = 1; i < 8; ++i) {
    if (corners[i].x() < corners[start].x()) start = i;
  }
  int current = start;
  do {
    hull.push_back(corners[current]);
    int next = (current + 1) % 8;
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector2d a = corners[next] - corners[current];
      const Eigen::Vector2d b = corners[i] - corners[current];
      if (a.x() * b.y() - a.y() * b.x() < 0) next = i;
    }
    current = next;
  } while (current != start && hull.size() < 9);
  int mismatches = 0, inside_count = 0;
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      bool inside = true;
      for (size_t i = 0; i < hull.size(); ++i) {
        const Eigen::Vector2d a = hull[(i + 1) % hull.size()] - hull[i];
        const Eigen::Vector2d b = Eigen::Vector2d(x, y) - hull[i];
        if (a.x() * b.y() - a.y() * b.x() < 0) inside = false;
      }
      inside_count += inside;
      mismatches += inside != (mask.at<uint8_t>(y, x) != 0);
    }
  }
  EXPECT_GT(inside_count, 5000);
  EXPECT_LE(mismatches, 2);
}

TEST(Rasterizer, DepthMatchesRayPlaneIntersection) {
  const core::Camera camera = StudioCamera(true);
  const Rasterizer rasterizer(camera);
  // A plane through the volume tilted ~20 degrees from facing the camera, as
  // an open grid (no culling).
  const Vector3f a(-0.55f, 1.9f, 0.0f), b(0.5f, 0.15f, 1.5f);
  const Vector3f origin = Vector3f(0.0f, 0.0f, 0.9f) - 0.5f * a - 0.5f * b;
  RenderOptions options;
  options.shade = false;
  options.cull_back_faces = false;
  const RenderResult result = rasterizer.Render(Grid(origin, a, b, 20), options);
  const Vector3d n = a.cast<double>().cross(b.cast<double>()).normalized();
  int checked = 0;
  double worst = 0;
  for (int y = 0; y < camera.height; y += 3) {
    for (int x = 0; x < camera.width; x += 3) {
      const float depth = result.depth.at<float>(y, x);
      if (!std::isfinite(depth)) continue;
      const auto ray = camera.BackProject(Eigen::Vector2d(x, y));
      const double s = n.dot(origin.cast<double>() - ray->origin) / n.dot(ray->direction);
      const double z_truth = camera.CamFromWorld(ray->origin + s * ray->direction).z();
      worst = std::max(worst, std::abs(depth - z_truth) / z_truth);
      ++checked;
    }
  }
  EXPECT_GT(checked, 2000);
  // Float32 rounding of the 1/z interpolation only: 3e-5 is 0.1 mm at 3 m.
  EXPECT_LT(worst, 3e-5);
}

TEST(Rasterizer, NearerSurfaceWinsAndIdsAgreeWithDepth) {
  const core::Camera camera = StudioCamera(true);
  const Rasterizer rasterizer(camera);
  mesh::Mesh scene = Box({-0.1f, -0.1f, 0.8f}, {0.1f, 0.1f, 1.0f});
  const mesh::Mesh behind = Box({-0.8f, -0.8f, 0.0f}, {-0.5f, 0.8f, 1.8f});
  const int first_behind = scene.num_triangles();
  Append(behind, &scene);
  RenderOptions options;
  options.shade = false;
  const RenderResult result = rasterizer.Render(scene, options);
  Eigen::Vector2d centre;
  ASSERT_TRUE(camera.Project({0, 0, 0.9}, &centre));
  const int id = result.triangle_id.at<int>(int(std::lround(centre.y())),
                                            int(std::lround(centre.x())));
  EXPECT_GE(id, 0);
  EXPECT_LT(id, first_behind);  // the small box is in front of the big one
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      EXPECT_EQ(result.triangle_id.at<int>(y, x) >= 0,
                std::isfinite(result.depth.at<float>(y, x)));
    }
  }
}

TEST(Rasterizer, OneThreadDrawsExactlyTheTiledBuffers) {
  // On one thread the triangles are drawn as they are set up, not binned
  // into tiles: the same depth and ids, pixel for pixel, with dense grids
  // whose triangles cover a pixel or less, large boxes crossing many tiles,
  // and two coplanar grids whose equal depths go to the lower index.
  const core::Camera camera = StudioCamera(true);
  const Rasterizer rasterizer(camera);
  mesh::Mesh scene = Box({-0.1f, -0.1f, 0.8f}, {0.1f, 0.1f, 1.0f});
  Append(Box({-0.8f, -0.8f, 0.0f}, {-0.5f, 0.8f, 1.8f}), &scene);
  const mesh::Mesh grid = Grid({-0.4f, 0.3f, 0.2f}, {0, 0, 1.4f}, {0.8f, 0, 0}, 150);
  Append(grid, &scene);
  Append(grid, &scene);
  RenderOptions tiled;
  tiled.shade = false;
  RenderOptions one_thread = tiled;
  one_thread.parallel = false;
  const RenderResult a = rasterizer.Render(scene, tiled);
  const RenderResult b = rasterizer.Render(scene, one_thread);
  int covered = 0, by_first_grid = 0;
  const int first_grid = scene.num_triangles() - 2 * grid.num_triangles();
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      ASSERT_EQ(a.triangle_id.at<int>(y, x), b.triangle_id.at<int>(y, x))
          << x << " " << y;
      const float da = a.depth.at<float>(y, x), db = b.depth.at<float>(y, x);
      ASSERT_TRUE(da == db || (std::isinf(da) && std::isinf(db))) << x << " " << y;
      const int id = a.triangle_id.at<int>(y, x);
      covered += id >= 0;
      by_first_grid += id >= first_grid && id < first_grid + grid.num_triangles();
    }
  }
  EXPECT_GT(covered, 10000);
  EXPECT_GT(by_first_grid, 1000);  // the copy behind it at equal depth never wins
}

TEST(Rasterizer, DepthOnlyRendersTheSameDepthAndMask) {
  // Without the triangle ids, on one thread and tiled: the depth buffer is
  // the one rendered with them, pixel for pixel, and so is Mask() (from the
  // depth then). Rendered into a result that held ids before, as the
  // texturer's pooled buffers do.
  const core::Camera camera = StudioCamera(true);
  const Rasterizer rasterizer(camera);
  mesh::Mesh scene = Box({-0.1f, -0.1f, 0.8f}, {0.1f, 0.1f, 1.0f});
  Append(Grid({-0.4f, 0.3f, 0.2f}, {0, 0, 1.4f}, {0.8f, 0, 0}, 150), &scene);
  for (const bool parallel : {false, true}) {
    RenderOptions with_ids;
    with_ids.shade = false;
    with_ids.parallel = parallel;
    RenderOptions depth_only = with_ids;
    depth_only.triangle_ids = false;
    const RenderResult a = rasterizer.Render(scene, with_ids);
    RenderResult b = rasterizer.Render(scene, with_ids);
    rasterizer.Render(scene, depth_only, &b);
    EXPECT_TRUE(b.triangle_id.empty());
    ASSERT_EQ(a.depth.size(), b.depth.size());
    int covered = 0;
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        const float da = a.depth.at<float>(y, x), db = b.depth.at<float>(y, x);
        ASSERT_TRUE(da == db || (std::isinf(da) && std::isinf(db))) << x << " " << y;
        covered += a.triangle_id.at<int>(y, x) >= 0;
      }
    }
    EXPECT_GT(covered, 2000);
    EXPECT_EQ(cv::countNonZero(a.Mask() != b.Mask()), 0);
  }
  RenderOptions shaded_without_ids;
  shaded_without_ids.triangle_ids = false;
  EXPECT_THROW(rasterizer.Render(scene, shaded_without_ids), std::exception);
}

TEST(Rasterizer, SplattedVerticesGiveTheDepthOfADenseSurface) {
  const core::Camera camera = StudioCamera(true);
  const Rasterizer rasterizer(camera);
  // The tilted plane of DepthMatchesRayPlaneIntersection, in front of a
  // box whose corners it hides in part (the plane's vertex must win there);
  // 400x400 quads, a third of a pixel each.
  const Vector3f a(-0.55f, 1.9f, 0.0f), b(0.5f, 0.15f, 1.5f);
  const Vector3f origin = Vector3f(0.0f, 0.0f, 0.9f) - 0.5f * a - 0.5f * b;
  mesh::Mesh scene = Grid(origin, a, b, 400);
  const mesh::Mesh behind = Box({-1.2f, -1.2f, 0.2f}, {-0.9f, 0.3f, 1.6f});
  Append(behind, &scene);
  RenderOptions options;
  options.shade = false;
  options.cull_back_faces = false;
  const RenderResult rendered = rasterizer.Render(scene, options);
  RenderResult splatted;
  const float spacing = rasterizer.Splat(scene, options, &splatted);
  EXPECT_GT(spacing, 0.1f);
  EXPECT_LT(spacing, 0.75f);
  EXPECT_TRUE(splatted.triangle_id.empty());
  ASSERT_EQ(splatted.vertex_depth, rendered.vertex_depth);
  // Where the rasterized plane covers a pixel (away from its border), the
  // splat holds a plane vertex: within the depth run of half a pixel.
  const Vector3d n = a.cast<double>().cross(b.cast<double>()).normalized();
  int plane_pixels = 0, covered = 0;
  double worst_run = 0;
  const int plane_triangles = 2 * 400 * 400;
  for (int y = 1; y + 1 < camera.height; ++y) {
    for (int x = 1; x + 1 < camera.width; ++x) {
      bool interior = true;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int id = rendered.triangle_id.at<int>(y + dy, x + dx);
          interior &= id >= 0 && id < plane_triangles;
        }
      }
      if (!interior) continue;
      ++plane_pixels;
      const float z = splatted.depth.at<float>(y, x);
      if (!std::isfinite(z)) continue;
      ++covered;
      // The plane's depth change over half a pixel here.
      const auto ray = camera.BackProject(Eigen::Vector2d(x, y));
      const auto ray_x = camera.BackProject(Eigen::Vector2d(x + 0.5, y));
      const auto ray_y = camera.BackProject(Eigen::Vector2d(x, y + 0.5));
      const auto depth_on = [&](const auto& r) {
        const double s = n.dot(origin.cast<double>() - r->origin) / n.dot(r->direction);
        return camera.CamFromWorld(r->origin + s * r->direction).z();
      };
      const double z0 = depth_on(ray);
      const double run = std::abs(depth_on(ray_x) - z0) + std::abs(depth_on(ray_y) - z0);
      worst_run = std::max(worst_run, (z0 - z) / std::max(run, 1e-9));
      EXPECT_LE(z, z0 + 1e-4) << x << "," << y;  // nearest vertex: never behind
    }
  }
  EXPECT_GT(plane_pixels, 5000);
  EXPECT_EQ(covered, plane_pixels);
  EXPECT_LE(worst_run, 1.0);
  // A splat's mask is its pixels that hold a vertex.
  const cv::Mat finite = splatted.depth < std::numeric_limits<float>::infinity();
  EXPECT_EQ(cv::countNonZero(splatted.Mask() != finite), 0);
}

TEST(Rasterizer, InterpolatesColoursAndTexturesPerspectiveCorrectly) {
  const core::Camera camera = StudioCamera(true);
  const Rasterizer rasterizer(camera);
  // A plane facing the camera textured with a 2x2 checker: the texel seen at
  // each pixel must be the one the ray hits.
  const Vector3f origin(-0.5f, 0.5f, 0.3f), a(0.0f, -1.0f, 0.0f), b(0.0f, 0.0f, 1.2f);
  mesh::Mesh plane = Grid(origin, a, b, 4);
  for (const auto& t : plane.triangles) {
    for (int k = 0; k < 3; ++k) {
      const Vector3f rel = plane.positions[t[k]] - origin;
      plane.corner_uvs.emplace_back(rel.dot(a) / a.squaredNorm(),
                                    rel.dot(b) / b.squaredNorm());
    }
  }
  plane.texture.create(2, 2, CV_8UC3);
  plane.texture.at<cv::Vec3b>(0, 0) = plane.texture.at<cv::Vec3b>(1, 1) =
      cv::Vec3b(0, 0, 255);
  plane.texture.at<cv::Vec3b>(0, 1) = plane.texture.at<cv::Vec3b>(1, 0) =
      cv::Vec3b(255, 0, 0);
  RenderOptions options;
  options.cull_back_faces = false;
  const RenderResult result = rasterizer.Render(plane, options);
  const Vector3d n = a.cast<double>().cross(b.cast<double>()).normalized();
  int checked = 0, wrong = 0;
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      if (result.triangle_id.at<int>(y, x) < 0) continue;
      const auto ray = camera.BackProject(Eigen::Vector2d(x, y));
      const double s = n.dot(origin.cast<double>() - ray->origin) / n.dot(ray->direction);
      const Vector3d rel = ray->origin + s * ray->direction - origin.cast<double>();
      const double u = rel.dot(a.cast<double>()) / a.squaredNorm();
      const double v = rel.dot(b.cast<double>()) / b.squaredNorm();
      // Away from the texel borders (where bilinear filtering blends), the
      // colour is that texel's.
      if (std::abs(u - 0.5) < 0.3 && std::abs(v - 0.5) < 0.3) continue;
      if (u < 0.2 || u > 0.8 || v < 0.2 || v > 0.8) {
        if (std::abs(u - 0.5) < 0.3 || std::abs(v - 0.5) < 0.3) continue;
      }
      const bool red = (u < 0.5) == (v < 0.5);
      const cv::Vec3b c = result.color.at<cv::Vec3b>(y, x);
      wrong += red ? !(c[2] > 200 && c[0] < 50) : !(c[0] > 200 && c[2] < 50);
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_EQ(wrong, 0);

  // Per-vertex colours, no lights: a uniformly coloured box renders exactly.
  mesh::Mesh box = Box({-0.2f, -0.2f, 0.5f}, {0.2f, 0.2f, 1.2f});
  box.colors.assign(box.num_vertices(), Vector3f(0.2f, 0.6f, 1.0f));
  const RenderResult coloured = rasterizer.Render(box, {});
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      if (coloured.triangle_id.at<int>(y, x) < 0) continue;
      EXPECT_EQ(coloured.color.at<cv::Vec3b>(y, x), cv::Vec3b(255, 153, 51));
    }
  }
}

TEST(Rasterizer, LambertShadingFollowsTheLight) {
  const core::Camera camera = StudioCamera(false);
  const Rasterizer rasterizer(camera);
  mesh::Mesh box = Box({-0.3f, -0.3f, 0.3f}, {0.3f, 0.3f, 1.5f});
  RenderOptions options;
  options.ambient = 0.0f;
  options.smooth_normals = false;
  options.lights = {{Eigen::Vector3f(50, 0, 0.9f), 1.0f}};  // far along +x
  const RenderResult lit = rasterizer.Render(box, options);
  // The +x face (facing the light) is bright, the +y face (grazing) dark.
  Eigen::Vector2d px_face, py_face;
  ASSERT_TRUE(camera.Project({0.3, 0.0, 0.9}, &px_face));
  ASSERT_TRUE(camera.Project({0.0, 0.3, 0.9}, &py_face));
  const cv::Vec3b bright =
      lit.color.at<cv::Vec3b>(int(px_face.y()), int(px_face.x()) - 2);
  const cv::Vec3b dark = lit.color.at<cv::Vec3b>(int(py_face.y()), int(py_face.x()));
  EXPECT_GT(bright[1], 190);
  EXPECT_LT(dark[1], 20);
}

TEST(Rasterizer, OptionsAreChecked) {
  RenderOptions options;
  options.tile_size = 2;
  EXPECT_THROW(options.Check(), Error);
  options = {};
  options.near_m = 0;
  EXPECT_THROW(options.Check(), Error);
}

}  // namespace
}  // namespace studio4d::render
