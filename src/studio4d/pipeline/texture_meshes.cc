// Texturing of stored meshes (see texture_meshes.h).
#include "studio4d/pipeline/texture_meshes.h"

#include <chrono>
#include <mutex>

#include <tbb/parallel_for.h>

#include "studio4d/capture/frame_source.h"
#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/mesh/gltf.h"
#include "studio4d/mesh/mesh_io.h"
#include "studio4d/pipeline/workspace.h"

namespace fs = std::filesystem;

namespace studio4d::pipeline {

namespace {
using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// The mesh file of a frame: NNNNNN.glb or .ply, in the folder or its meshes/.
fs::path FindMesh(const fs::path& dir, int index) {
  const std::string stem = Workspace::FrameStem(index);
  for (const fs::path& folder : {dir, dir / "meshes"}) {
    for (const char* ext : {".glb", ".ply", ".obj"}) {
      const fs::path p = folder / (stem + ext);
      if (fs::exists(p)) return p;
    }
  }
  return {};
}
}  // namespace

void TextureMeshesOptions::Check() const {
  if (capture_dir.empty()) ThrowInputError("--capture is required");
  if (calib_path.empty()) ThrowInputError("--calib is required");
  if (meshes_dir.empty()) ThrowInputError("--meshes is required");
  if (out_dir.empty()) ThrowInputError("--out is required");
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    ThrowInputError("--jpeg-quality must be in [1, 100], got {}", jpeg_quality);
  }
  texture.Check();
}

std::vector<TexturedFrame> TextureMeshes(const TextureMeshesOptions& options,
                                         const TextureProgress& progress) {
  options.Check();
  capture::OpenCaptureOptions open;
  open.check_all_sizes = false;
  const capture::CaptureInfo capture = capture::OpenCapture(options.capture_dir, open);
  const core::Rig calib = core::ReadCalibJson(options.calib_path);
  core::Rig rig;
  for (const std::string& name : capture.cameras) rig.cameras.push_back(calib.Get(name));
  if (!fs::is_directory(options.meshes_dir)) {
    ThrowInputError("{}: mesh folder not found (--meshes)", options.meshes_dir.string());
  }
  // Frames: those of the capture that have a mesh.
  std::vector<int> frames;
  for (int index : capture::SelectFrames(capture.frame_indices, options.frames)) {
    if (!FindMesh(options.meshes_dir, index).empty()) frames.push_back(index);
  }
  if (frames.empty()) {
    ThrowInputError("{}: no NNNNNN.glb or .ply mesh for any selected frame of {}",
                    options.meshes_dir.string(), capture.root.string());
  }
  const Workspace workspace(options.out_dir);
  workspace.Create();
  const texture::Texturer texturer(rig, options.texture);
  const capture::ImageFolderSource source(capture, capture::FrameKind::kTake);
  mesh::GlbWriteOptions glb;
  glb.texture_codec = mesh::GlbWriteOptions::TextureCodec::kJpeg;
  glb.jpeg_quality = options.jpeg_quality;

  std::vector<TexturedFrame> results(frames.size());
  std::mutex mutex;
  int done = 0;
  texture::TemporalState previous;
  auto one = [&](size_t f) {
    TexturedFrame& r = results[f];
    r.index = frames[f];
    const auto read_start = Clock::now();
    const mesh::Mesh mesh = mesh::ReadMeshFile(FindMesh(options.meshes_dir, r.index));
    const capture::FrameSet set = source.Read(r.index);
    std::vector<cv::Mat> masks;
    if (!options.masks_dir.empty()) {
      for (const std::string& name : capture.cameras) {
        const fs::path path =
            options.masks_dir / name / (Workspace::FrameStem(r.index) + ".png");
        if (!fs::exists(path)) {
          ThrowInputError("mask of camera '{}' for frame {} not found: {}", name, r.index,
                          path.string());
        }
        masks.push_back(core::ReadGrayImage(path));
      }
    }
    r.read_ms = MsSince(read_start);
    texture::TextureResult textured = texturer.Texture(
        mesh, set.images, masks,
        options.texture.temporal_weight > 0 && !previous.empty() ? &previous : nullptr);
    r.summary = textured.summary;
    if (set.num_missing() > 0) {
      r.summary.warnings.push_back(set.MissingSummary(capture.cameras));
    }
    const auto write_start = Clock::now();
    mesh::GlbWriteOptions frame_glb = glb;
    frame_glb.name = "frame_" + Workspace::FrameStem(r.index);
    mesh::WriteGlb(workspace.MeshPath(r.index), textured.mesh, frame_glb);
    r.bytes = static_cast<int64_t>(fs::file_size(workspace.MeshPath(r.index)));
    r.write_ms = MsSince(write_start);
    if (options.texture.temporal_weight > 0) previous = textured.NextState();
    std::lock_guard<std::mutex> lock(mutex);
    ++done;
    if (progress) progress(r, done, static_cast<int>(frames.size()));
  };
  if (options.texture.temporal_weight > 0) {
    for (size_t f = 0; f < frames.size(); ++f) one(f);
  } else {
    tbb::parallel_for(size_t{0}, frames.size(), one);
  }
  return results;
}

}  // namespace studio4d::pipeline
