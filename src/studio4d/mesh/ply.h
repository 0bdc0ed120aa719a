// PLY (Stanford polygon file) reading and writing for studio4d meshes.
//
// Writer: binary little-endian, the compact form every tool reads (MeshLab,
// Blender, CloudCompare, Open3D). Vertices carry float x y z, optionally
// float nx ny nz and uchar red green blue; faces are "list uchar int
// vertex_indices". PLY has no standard for per-corner UVs or textures, so
// those parts of a Mesh are not written.
//
// Reader: "ascii" and "binary_little_endian" files with any scalar types in
// the vertex element (x y z required; nx ny nz and red green blue used when
// all three are present: integer colours are divided by their type's maximum,
// float colours taken as [0, 1]); faces as "vertex_indices" or "vertex_index"
// lists with any integer count and index types, polygons split into a fan of
// triangles. Other elements and properties are skipped.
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
