// A result folder as `studio4d run` leaves it, reduced to what the scene
// readers open: sequence.json listing `frames` GLBs of a small cube.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

#include "studio4d/mesh/gltf.h"
#include "studio4d/mesh/test_meshes.h"

namespace studio4d::fuzz {

inline void WriteResultFolder(const std::filesystem::path& dir, int frames) {
  std::filesystem::create_directories(dir / "meshes");
  std::string list;
  for (int i = 0; i < frames; ++i) {
    const std::string file = "meshes/00000" + std::to_string(i) + ".glb";
    mesh::WriteGlb(dir / file, mesh::testing::MakeCube());
    list += (i ? ", " : "") + std::string("{\"index\": ") + std::to_string(i) +
            ", \"file\": \"" + file + "\"}";
  }
  std::ofstream(dir / "sequence.json")
      << "{\"format\": \"studio4d-sequence\", \"version\": 1, \"fps\": 25, \"frames\": ["
      << list << "]}\n";
}

}  // namespace studio4d::fuzz
