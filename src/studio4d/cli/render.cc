// `studio4d render`: one mesh seen from one calibrated camera, by the CPU
// rasterizer, as a PNG — to check what a viewer or another tool shows.
#include <cctype>
#include <filesystem>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>

#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/rig.h"
#include "studio4d/mesh/mesh_io.h"
#include "studio4d/render/rasterizer.h"

namespace studio4d::cli {

int RunRender(int argc, char** argv) {
  CLI::App app(
      "Render a mesh (.glb, .gltf, .ply, .obj) from one camera of a calib.json with the "
      "CPU rasterizer: texture or vertex colours as they are (unshaded), or grey shaded "
      "by "
      "a light at the camera when the mesh has neither. Lens distortion included unless "
      "--no-distortion.",
      "render");
  std::string mesh_path, calib_path, camera_name, out;
  bool mask = false, no_distortion = false;
  app.add_option("--mesh", mesh_path, "mesh file")->required();
  app.add_option("--calib", calib_path, "calib.json of the rig")->required();
  app.add_option("--camera", camera_name, "camera name in calib.json, e.g. cam00")
      ->required();
  app.add_option("--out", out, "image to write (.png or .jpg)")->required();
  app.add_flag("--mask", mask, "write the silhouette (255 on the mesh, 0 elsewhere)");
  app.add_flag("--no-distortion", no_distortion,
               "ignore the lens distortion (a pinhole camera with the same K, as the web "
               "viewer draws it)");
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  std::string ext = std::filesystem::path(out).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".png" && ext != ".jpg" && ext != ".jpeg") {
    ThrowInputError("--out {}: write a .png or .jpg", out);
  }
  const core::Rig rig = core::ReadCalibJson(calib_path);
  core::Camera camera = rig.Get(camera_name);
  if (no_distortion) camera.dist = {0, 0, 0, 0, 0};
  const mesh::Mesh mesh = mesh::ReadMeshFile(mesh_path);
  render::RenderOptions options;
  options.shade = !mask;
  if (!mesh.has_colors() && !mesh.has_texture()) {
    // A headlight: every visible face lit, so the shape reads without colours.
    options.lights.push_back({camera.CentreInWorld().cast<float>(), 0.65f});
  }
  const render::Rasterizer rasterizer(camera);
  const render::RenderResult result = rasterizer.Render(mesh, options);
  const cv::Mat image = mask ? result.Mask() : result.color;
  core::WriteImage(out, image);
  spdlog::info("wrote {} ({}x{}, {} of {} px covered)", out, image.cols, image.rows,
               cv::countNonZero(result.Mask()), image.total());
  return 0;
}

}  // namespace studio4d::cli
