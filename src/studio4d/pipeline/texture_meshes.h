// `studio4d texture` as a library function: texture the meshes of an earlier
// reconstruction (PLY or GLB per frame) from the capture's frame images,
// frame by frame (one after another with temporal stability, in parallel
// otherwise), writing OUT/meshes/NNNNNN.glb with the atlas as JPEG.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "studio4d/texture/texturer.h"

namespace studio4d::pipeline {

struct TextureMeshesOptions {
  std::filesystem::path capture_dir;
  std::filesystem::path calib_path;
  // Folder of NNNNNN.glb or NNNNNN.ply (or its meshes/ subfolder).
  std::filesystem::path meshes_dir;
  std::filesystem::path out_dir;
  // Optional masks: <camera>/NNNNNN.png; otherwise each mesh's own
  // silhouette limits the footprints.
  std::filesystem::path masks_dir;
  std::string frames;
  texture::TextureOptions texture;
  int jpeg_quality = 90;
  void Check() const;
};

struct TexturedFrame {
  int index = 0;
  texture::TextureSummary summary;
  int64_t bytes = 0;
  double read_ms = 0, write_ms = 0;
};

using TextureProgress =
    std::function<void(const TexturedFrame& frame, int done, int total)>;

// InputError on a missing capture, calibration or mesh folder, a mesh or
// image that cannot be read, or a mask of the wrong size.
std::vector<TexturedFrame> TextureMeshes(const TextureMeshesOptions& options,
                                         const TextureProgress& progress = nullptr);

}  // namespace studio4d::pipeline
