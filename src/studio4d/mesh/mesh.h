// The triangle mesh of studio4d: flat arrays (positions, triangles, optional
// normals, colours, UVs and a texture image), so stages can hand meshes to
// each other, to the GPU or over MPI without conversion.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

namespace studio4d::mesh {

struct Mesh {
  // Vertex positions in the world frame (metres).
  std::vector<Eigen::Vector3f> positions;
  // Triangles as vertex indices, counter-clockwise seen from outside.
  std::vector<Eigen::Vector3i> triangles;
  // Optional per-vertex unit normals (empty or positions.size()).
  std::vector<Eigen::Vector3f> normals;
  // Optional per-vertex colours, RGB in [0, 1] (empty or positions.size()).
  std::vector<Eigen::Vector3f> colors;
  // Optional texture: per-corner UVs, three per triangle (empty or
  // 3 * triangles.size()), glTF convention (u right, v down from the image's
  // top-left), and the texture image (BGR 8-bit).
  std::vector<Eigen::Vector2f> corner_uvs;
  cv::Mat texture;

  int num_vertices() const { return static_cast<int>(positions.size()); }
  int num_triangles() const { return static_cast<int>(triangles.size()); }
  bool has_normals() const { return !normals.empty(); }
  bool has_colors() const { return !colors.empty(); }
  bool has_texture() const { return !corner_uvs.empty() && !texture.empty(); }

  // Throws studio4d::Error if indices are out of range or an optional array has
  // the wrong length.
  void Check() const;
  // Area-weighted vertex normals from the triangles.
  void ComputeNormals();
  // Axis-aligned bounds of the positions (min, max); zeros for an empty mesh.
  std::pair<Eigen::Vector3f, Eigen::Vector3f> Bounds() const;
  double SurfaceArea() const;
};

}  // namespace studio4d::mesh
