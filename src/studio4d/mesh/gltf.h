// GLB (binary glTF 2.0) writing and reading: the per-frame output format of
// studio4d, which the web viewer (three.js) and most 3D tools open.
//
// Writer (no third-party glTF code; the JSON via nlohmann): one scene, one
// node, one mesh with one indexed triangle primitive and a PBR material
// (metallic 0, roughness 1: a diffuse look that shows the captured colours as
// they are). Attributes: POSITION (float, with the min/max the spec
// requires), NORMAL, COLOR_0 and TEXCOORD_0 when the mesh has them, and the
// texture as a PNG inside the binary chunk, referenced as baseColorTexture.
// Chunks and bufferViews start on 4-byte boundaries.
//
// UVs: a Mesh stores UVs per triangle corner, glTF per vertex. The writer
// therefore splits a vertex into one copy per distinct UV among its corners
// (seams of a texture atlas); positions, normals and colours are copied. A
// GLB read back has these split vertices, so its vertex count can exceed the
// original's, while its triangles and corner UVs describe the same surface.
//
// Colours: Mesh::colors hold sRGB-encoded values (what camera images give);
// glTF defines COLOR_0 as linear, so the writer converts and the reader
// converts back (switch off with colors_are_srgb = false).
//
// Axes: glTF is Y-up, the studio Z-up; the writer puts the mesh under a node
// rotating one into the other and the reader undoes it (see y_up, to_z_up).
//
// Reader (tinygltf): .glb and also .gltf with embedded data; the triangle
// primitives of all meshes in the default scene, with node transforms
// applied, joined into one Mesh. Normals, colours and UVs are kept when every
// primitive has them; one texture (the baseColorTexture) at most. Problems
// are InputErrors naming the file.
#pragma once

#include <filesystem>
#include <string>

#include "studio4d/mesh/mesh.h"

namespace studio4d::mesh {

struct GlbWriteOptions {
  // Write NORMAL when the mesh has normals (default true).
  bool write_normals = true;
  // Write COLOR_0 when the mesh has colours (default true).
  bool write_colors = true;
  // Write TEXCOORD_0 and the texture when the mesh has them (default true).
  bool write_texture = true;
  // Mesh colours are sRGB and are linearised for COLOR_0 (default true).
  bool colors_are_srgb = true;
  // Off by default (default false): every attribute as 32-bit float, exact
  // and readable by any glTF 2.0 loader. On: normals as normalized int8
  // (KHR_mesh_quantization, listed as required), UVs as normalized uint16
  // (UVs must lie in [0, 1]) and colours as normalized uint8; positions
  // stay float so that the bounds stay exact and no dequantisation transform
  // is needed.
  bool quantize = false;
  // zlib level of the embedded PNG, 0 (fastest, largest) to 9 (default 1: a
  // sequence writes thousands of frames; on a 1024x1024 test texture level 1
  // took a third less time than 3 and a fifth of 9's, for files 0.6% larger;
  // see docs/BENCHMARKS.md).
  int png_compression = 1;
  // The texture's codec inside the GLB. PNG (default) is lossless; JPEG
  // makes a camera-photo atlas several times smaller, which a sequence of
  // thousands of frames streamed to a browser wants (the texture command
  // and the pipeline write JPEG).
  enum class TextureCodec { kPng, kJpeg };
  TextureCodec texture_codec = TextureCodec::kPng;
  // JPEG quality, 1 to 100 (default 90).
  int jpeg_quality = 90;
  // Name of the node and mesh (e.g. "frame_000042"; default "studio4d").
  std::string name = "studio4d";
  // Render both faces (default false: our meshes are closed surfaces).
  bool double_sided = false;
  // glTF's world is Y-up, the studio's Z-up. On (default true), the node
  // carries a -90 degree rotation about x, so every glTF viewer shows the
  // actor standing, while the vertex data (and POSITION min/max, which are
  // in the node's frame) stay in studio coordinates. Off: no rotation.
  bool y_up = true;

  // Throws studio4d::Error naming the bad field.
  void Check() const;
};

// Writes `mesh` (which must pass Mesh::Check) to `path` as GLB, atomically.
// With quantize on, UVs outside [0, 1] are an InputError.
void WriteGlb(const std::filesystem::path& path, const Mesh& mesh,
              const GlbWriteOptions& options = {});

// The GLB bytes WriteGlb would write (for streaming to a viewer without a
// file).
std::string EncodeGlb(const Mesh& mesh, const GlbWriteOptions& options = {});

struct GltfReadOptions {
  // Mesh colours should be sRGB: convert COLOR_0 from linear (default true).
  bool colors_to_srgb = true;
  // Convert glTF's Y-up world into the studio's Z-up (default true): a file
  // written with y_up reads back in studio coordinates.
  bool to_z_up = true;

  // Booleans cannot be wrong; here so that every options struct reads alike.
  void Check() const {}
};

// Reads a .glb (or .gltf with embedded buffers) into one Mesh; the result
// passes Mesh::Check. InputError naming the file on any problem.
Mesh ReadGltf(const std::filesystem::path& path, const GltfReadOptions& options = {});

}  // namespace studio4d::mesh
