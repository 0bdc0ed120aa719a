// Reading and writing meshes by file name: the extension picks the format
// (.ply, .obj, .glb, .gltf), so tools and the pipeline take any of them
// without knowing which. Each format's own header says what it keeps.
#pragma once

#include <filesystem>

#include "studio4d/mesh/mesh.h"

namespace studio4d::mesh {

// Reads .ply, .obj, .glb or .gltf (case-insensitive extension). InputError
// naming the file for another extension or any problem in the file.
Mesh ReadMeshFile(const std::filesystem::path& path);

// Writes .ply, .obj (+ .mtl, .png) or .glb with each writer's default
// options, atomically. InputError for another extension (.gltf included:
// studio4d writes the binary form only).
void WriteMeshFile(const std::filesystem::path& path, const Mesh& mesh);

}  // namespace studio4d::mesh
