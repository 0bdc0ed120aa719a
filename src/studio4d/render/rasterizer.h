// CPU rasterizer of triangle meshes into a calibrated camera, lens distortion
// included: depth, triangle id and shaded colour.
//
// How distortion is handled (and why it is exact): a 3D triangle projects to
// a straight-edged triangle in the *undistorted* normalised image plane, so a
// pixel of the real (distorted) image is covered iff the undistorted position
// of its centre lies in that triangle. The Rasterizer precomputes, once per
// camera, the undistorted position of every pixel centre; rasterizing then
// evaluates the triangle's edge functions at those positions. Unlike the usual
// "render a pinhole image with a margin, then remap", there is no resampling
// step and so no resampling error: coverage and depth are exact up to float
// rounding (rasterizer_test bounds it against per-pixel ray casting).
// Perspective-correct interpolation uses the fact that 1/z and a/z are affine
// in undistorted normalised coordinates.
//
// Work is split into screen tiles, each rasterizing the triangles binned to it,
// so tiles run in parallel (TBB) without locks.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "studio4d/core/camera.h"
#include "studio4d/mesh/mesh.h"

namespace studio4d::render {

// A point light for Lambert shading.
struct PointLight {
  Eigen::Vector3f position_in_world = Eigen::Vector3f(0, 0, 3);
  float intensity = 0.7f;
};

struct RenderOptions {
  // Skip triangles facing away from the camera. Right for closed meshes with
  // outward (counter-clockwise) triangles; turn off for open surfaces.
  bool cull_back_faces = true;
  // Triangles with a vertex nearer than this (metres, z in the camera) are
  // skipped rather than clipped.
  float near_m = 0.05f;
  // Produce the colour image (the deferred shading pass). Depth and ids only
  // when false, which is all silhouettes need.
  bool shade = true;
  // Write RenderResult::triangle_id (default true; shading needs it). A depth
  // test needs the depth only: without the ids a render clears and writes
  // half the bytes (13 cameras' buffers a textured frame), and Mask() is
  // the same, from the depth.
  bool triangle_ids = true;
  // Lambert shading: colour = albedo * (ambient + sum_l intensity_l * max(0, n.l)).
  // With no lights the albedo is output unshaded.
  float ambient = 0.35f;
  std::vector<PointLight> lights;
  // Interpolate per-vertex normals (smooth) instead of using face normals.
  bool smooth_normals = true;
  // Albedo when the mesh has neither colours nor a texture (RGB in [0, 1]).
  Eigen::Vector3f default_albedo = Eigen::Vector3f(0.8f, 0.8f, 0.8f);
  // Square screen tile edge in pixels; each tile is one parallel task.
  int tile_size = 64;
  // Run tiles in parallel with TBB (false: on the calling thread only).
  bool parallel = true;
  void Check() const;
};

struct RenderResult {
  cv::Mat depth;        // CV_32F, z in the camera frame (metres); +inf where empty
  cv::Mat triangle_id;  // CV_32S, index into mesh.triangles; -1 where empty
  cv::Mat color;        // CV_8UC3 BGR (empty unless options.shade); black where empty
  // Per mesh vertex, as the rasterizer projected it: the distorted pixel
  // position (NaN nearer than RenderOptions::near_m) and z in the camera.
  // Callers that need the projections too (texturing) read them here
  // rather than projecting every vertex a second time.
  std::vector<Eigen::Vector2f> vertex_pixels;
  std::vector<float> vertex_depth;
  // The rasterizer's working memory, kept for the next render into this
  // result (fresh pages cost more than the rendering on some VMs). Copies
  // share it: render into a result from one thread at a time.
  struct Scratch;
  std::shared_ptr<Scratch> scratch;
  // Pixels covered by the mesh (by a vertex, after Splat), as a CV_8U 0/255
  // mask.
  cv::Mat Mask() const;
};

class Rasterizer {
 public:
  // Precomputes the undistorted normalised position of every pixel centre
  // (the expensive part; reuse the Rasterizer across meshes and frames).
  explicit Rasterizer(const core::Camera& camera);

  const core::Camera& camera() const { return camera_; }
  RenderResult Render(const mesh::Mesh& mesh, const RenderOptions& options = {}) const;
  // The same into `result`, reusing its buffers when they have the right
  // size: per-frame callers (texturing renders 13 depth buffers a frame)
  // then touch no fresh memory.
  void Render(const mesh::Mesh& mesh, const RenderOptions& options,
              RenderResult* result) const;

  // The depth of the mesh's vertices as points, without its triangles: each
  // vertex's z goes to the pixel nearest its projection, the nearest vertex
  // winning; `triangle_id` and `color` stay empty. Where the vertices lie
  // closer together than a pixel (a hull in a depth buffer a few times
  // coarser than its images), every pixel the surface covers holds a vertex
  // within half a pixel of its centre, so this is the nearest surface's
  // depth to within the depth run of half a pixel, for the cost of
  // projecting the vertices: a tenth of rasterizing a mesh whose triangles
  // are smaller than a pixel, which is bound by their set-up. Returns the
  // median projected edge length of the triangles (pixels, from a sample of
  // about 1000), by which the caller judges whether the vertices were dense
  // enough; +inf when no sampled edge projects. Vertices flagged in `skip`
  // (optional, one flag per vertex) are left out as if behind the camera
  // (NaN pixel and depth): the caller's back-facing ones, which a closed
  // surface's front hides anyway.
  float Splat(const mesh::Mesh& mesh, const RenderOptions& options, RenderResult* result,
              const std::vector<uint8_t>* skip = nullptr) const;

  // Undistorted normalised coordinates of pixel (x, y) (CV_32FC2 map).
  const cv::Mat& undistorted_map() const { return undistorted_; }

  // Barycentric coordinates (perspective-correct, in the triangle's own
  // vertex order) of the surface point seen at pixel (x, y) of triangle `id`.
  Eigen::Vector3f Barycentrics(const mesh::Mesh& mesh, int id, int x, int y) const;

 private:
  // How far (pixels) a distorted triangle edge can bow from its chord, per
  // squared pixel of chord length: widens small triangles' pixel boxes.
  double EdgeBowPerSquaredPixel() const;
  // Step 1 of Render and Splat: every vertex into the camera, into
  // result->vertex_pixels and vertex_depth, and (with `records`, which the
  // triangles of Render need and Splat does not) the scratch's vertices.
  void ProjectVertices(const mesh::Mesh& mesh, const RenderOptions& options,
                       RenderResult* result, const std::vector<uint8_t>* skip = nullptr,
                       bool records = true) const;

  core::Camera camera_;
  cv::Mat undistorted_;
  double bow_per_px2_ = 0;
};

}  // namespace studio4d::render
