// Format dispatch by file extension.
#include "studio4d/mesh/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <string>

#include "studio4d/core/error.h"
#include "studio4d/mesh/gltf.h"
#include "studio4d/mesh/obj.h"
#include "studio4d/mesh/ply.h"

namespace studio4d::mesh {

namespace {

std::string LowerExtension(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension;
}

}  // namespace

Mesh ReadMeshFile(const std::filesystem::path& path) {
  const std::string extension = LowerExtension(path);
  if (extension == ".ply") return ReadPly(path);
  if (extension == ".obj") return ReadObj(path);
  if (extension == ".glb" || extension == ".gltf") return ReadGltf(path);
  ThrowInputError("{}: unknown mesh format '{}'; use .ply, .obj, .glb or .gltf",
                  path.string(), extension);
}

void WriteMeshFile(const std::filesystem::path& path, const Mesh& mesh) {
  const std::string extension = LowerExtension(path);
  if (extension == ".ply") return WritePly(path, mesh);
  if (extension == ".obj") return WriteObj(path, mesh);
  if (extension == ".glb") return WriteGlb(path, mesh);
  ThrowInputError("{}: cannot write mesh format '{}'; use .ply, .obj or .glb",
                  path.string(), extension);
}

}  // namespace studio4d::mesh
