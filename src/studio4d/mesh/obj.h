// Wavefront OBJ (+ MTL + PNG texture) writing and reading.
//
// Writer: `name.obj` with v (and, for a coloured mesh, the common
// "v x y z r g b" extension that MeshLab, Blender and Open3D read), vn, vt
// and faces "f v/vt/vn"; for a textured mesh also `name.mtl` (one material,
// map_Kd) and the texture as `name.png` beside it. Each file is written
// atomically, the OBJ last, so an OBJ on disk always has its MTL and PNG.
// Numbers are written with the shortest text that reads back to the same
// float, so positions, normals and colours round-trip exactly. The first
// line records the counts ("# studio4d obj v=8 vt=0 vn=8 f=12"): OBJ has no
// header, and these let the reader tell a truncated file from a short one.
//
// UVs: OBJ's v axis points up from the image's bottom, glTF's (and
// Mesh::corner_uvs') down from its top; the writer and reader convert (1 - v,
// exact up to float rounding). Identical corner UVs share one vt line.
//
// Reader: v (with optional r g b), vt, vn, f with any of the forms v, v/vt,
// v//vn, v/vt/vn (negative indices count from the end), polygons split into
// a fan of triangles, mtllib/usemtl with map_Kd for the texture. A Mesh has
// one normal per vertex, so a vertex used with different normals is split
// into copies; files we write read back with the same vertex order. Other
// OBJ statements (o, g, s, l, p, curves, ...) are ignored; an unknown one
// means the file is not an OBJ. Problems are InputErrors naming the file
// and line.
#pragma once

#include <filesystem>

#include "studio4d/mesh/mesh.h"

namespace studio4d::mesh {

struct ObjWriteOptions {
  // Write vn lines when the mesh has normals (default true).
  bool write_normals = true;
  // Write vertex colours (v x y z r g b) when the mesh has them (default true).
  bool write_colors = true;
  // Write vt lines when the mesh has corner UVs, and the MTL and the PNG
  // when it also has a texture image (default true).
  bool write_texture = true;

  // Booleans cannot be wrong; here so that every options struct reads alike.
  void Check() const {}
};

// Writes `mesh` (which must pass Mesh::Check) to `path` (e.g. frame.obj),
// plus frame.mtl and frame.png beside it when it is textured.
void WriteObj(const std::filesystem::path& path, const Mesh& mesh,
              const ObjWriteOptions& options = {});

// Reads an OBJ (and its MTL and texture, if any); the result passes
// Mesh::Check. InputError naming the file on any problem.
Mesh ReadObj(const std::filesystem::path& path);

}  // namespace studio4d::mesh
