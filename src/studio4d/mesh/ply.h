// PLY (Stanford polygon file) reading and writing for studio4d meshes.
//
// Writer: binary little-endian, the compact form every tool reads (MeshLab,
// Blender, CloudCompare, Open3D). Vertices carry float x y z, optionally
// float nx ny nz and uchar red green blue; faces are "list uchar int
// vertex_indices". PLY has no standard for textures; the writer follows
// MeshLab's convention, which MeshLab and Blender read: per-corner UVs as a
// face property "list uchar float texcoord" (u0 v0 u1 v1 u2 v2, v up from
// the image's bottom, so 1 - v of ours) and the image, written as
// `name.png` beside `name.ply`, named in "comment TextureFile name.png".
//
// Reader: "ascii" and "binary_little_endian" files with any scalar types in
// the vertex element (x y z required; nx ny nz and red green blue used when
// all three are present: integer colours are divided by their type's maximum,
// float colours taken as [0, 1]); faces as "vertex_indices" or "vertex_index"
// lists with any integer count and index types, polygons split into a fan of
// triangles; MeshLab texcoord lists and TextureFile comments as above. Other
// elements and properties are skipped.
//
// Every problem in a file (bad header, truncated body, index out of range,
// unsupported format such as binary_big_endian) is an InputError naming the
// file.
#pragma once

#include <filesystem>
#include <string>

#include "studio4d/mesh/mesh.h"

namespace studio4d::mesh {

struct PlyWriteOptions {
  // Write the normals when the mesh has them (default true).
  bool write_normals = true;
  // Write the vertex colours, rounded to 8 bits, when the mesh has them
  // (default true).
  bool write_colors = true;
  // Write the corner UVs (texcoord) when the mesh has them, and the texture
  // as a PNG beside the PLY when it has one (default true).
  bool write_texture = true;
  // A "comment" line in the header, e.g. the frame number; must not contain
  // a line break (default empty: no comment beyond the generator's).
  std::string comment;

  // Throws studio4d::Error naming the bad field.
  void Check() const;
};

// Writes `mesh` (which must pass Mesh::Check) to `path` atomically: a
// failed write leaves no file behind and an existing file untouched.
void WritePly(const std::filesystem::path& path, const Mesh& mesh,
              const PlyWriteOptions& options = {});

// Reads a PLY file; the result passes Mesh::Check. InputError naming the
// file on any problem.
Mesh ReadPly(const std::filesystem::path& path);

}  // namespace studio4d::mesh
