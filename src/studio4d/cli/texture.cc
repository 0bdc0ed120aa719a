// `studio4d texture`: colour stored meshes from the capture's cameras; a
// thin wrapper over pipeline::TextureMeshes.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/cli/commands.h"
#include "studio4d/cli/stage_flags.h"
#include "studio4d/core/error.h"
#include "studio4d/pipeline/texture_meshes.h"

namespace studio4d::cli {

int RunTexture(int argc, char** argv) {
  CLI::App app(
      "Texture the meshes of a reconstruction from the capture's images: visibility with "
      "occlusion, graph-cut view selection, seam levelling, one atlas per frame (or "
      "per-vertex colours). Writes OUT/meshes/NNNNNN.glb.",
      "texture");
  pipeline::TextureMeshesOptions options;
  std::string capture, calib, meshes, out, masks, mode = "atlas";
  app.add_option("--capture", capture, "capture folder (capture.json, frames/)")
      ->required();
  app.add_option("--calib", calib, "calib.json of the rig")->required();
  app.add_option("--meshes", meshes, "folder of NNNNNN.glb or .ply meshes")->required();
  app.add_option("--out", out, "result folder; textured meshes go to OUT/meshes/")
      ->required();
  app.add_option("--masks", masks, "masks folder <camera>/NNNNNN.png (optional)");
  app.add_option("--frames", options.frames, "frame range A:B (B exclusive), A: or all");
  app.add_option("--mode", mode, "atlas (graph cut, one texture) or vertex (colours)")
      ->capture_default_str();
  app.add_option("--jpeg-quality", options.jpeg_quality, "JPEG quality of the atlas")
      ->capture_default_str();
  AddTextureFlags(app, &options.texture);
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  options.capture_dir = capture;
  options.calib_path = calib;
  options.meshes_dir = meshes;
  options.out_dir = out;
  options.masks_dir = masks;
  options.texture.mode = texture::ParseMode(mode);
  int64_t bytes = 0;
  double unseen = 0;
  const auto frames = pipeline::TextureMeshes(
      options, [&](const pipeline::TexturedFrame& f, int done, int total) {
        spdlog::info("texture {}/{}: frame {}: {}", done, total, f.index,
                     f.summary.ToString());
        for (const std::string& w : f.summary.warnings) {
          spdlog::warn("frame {}: {}", f.index, w);
        }
        bytes += f.bytes;
        unseen += f.summary.unseen_share();
      });
  spdlog::info(
      "textured {} frames -> {}/meshes ({:.2f} MB a frame, {:.2f}% of triangles "
      "unseen by any camera on average)",
      frames.size(), out, bytes / 1e6 / frames.size(), 100 * unseen / frames.size());
  return 0;
}

}  // namespace studio4d::cli
