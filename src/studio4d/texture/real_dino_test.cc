// Texturing real photographs: the Oxford dinosaur (36 turntable views,
// 720x576, P-matrix cameras, rough heuristic masks; ../shared/data). The
// hull from the masks is textured with one view left out and rendered into
// it; PSNR on the view's mask over several held-out views.
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "studio4d/core/file_io.h"
#include "studio4d/core/rig.h"
#include "studio4d/core/test_util.h"
#include "studio4d/eval/image_metrics.h"
#include "studio4d/hull/visual_hull.h"
#include "studio4d/texture/texturer.h"

namespace fs = std::filesystem;

namespace studio4d::texture {
namespace {

TEST(RealDinoTest, LeaveOneOutPsnrOnRealPhotographs) {
  const fs::path shared = core::SharedDataDir();
  if (shared.empty()) GTEST_SKIP() << "../shared/data not present";
  const fs::path data = shared / "oxford_dino";
  core::PMatrixImportOptions import;
  import.width = 720;
  import.height = 576;
  const core::Rig rig = core::ReadPMatrixList(data / "dino_Ps.txt", import).rig;
  std::vector<cv::Mat> images, masks;
  for (int i = 0; i < rig.size(); ++i) {
    images.push_back(core::ReadColorImage(data / fmt::format("viff.{:03d}.ppm", i)));
    masks.push_back(core::ReadGrayImage(data / "masks_heuristic" /
                                        fmt::format("mask_{:03d}.png", i)));
  }
  // SOURCE.txt's carving box (its units, not metres; the object is ~0.1
  // across), mirrored in x like the imported cameras; rough masks: one
  // camera may disagree.
  hull::HullOptions hull_options;
  hull_options.bbox =
      hull::Box{Eigen::Vector3d(-0.12, -0.12, -0.85), Eigen::Vector3d(0.12, 0.12, -0.45)};
  hull_options.voxel_size = 0.002;
  hull_options.max_missing = 1;
  const mesh::Mesh hull = hull::ComputeVisualHull(rig, masks, hull_options).mesh;
  ASSERT_GT(hull.num_triangles(), 10000);
  // Mean leave-one-out PSNR / SSIM over five views around the turntable.
  auto score = [&](TextureOptions options) {
    options.depth_tolerance_m = 0.002;  // one voxel in the data set's units
    const Texturer texturer(rig, options);
    std::pair<double, double> mean{0, 0};
    const std::vector<int> held = {0, 7, 14, 21, 28};
    for (int c : held) {
      const eval::LeaveOneOutResult r =
          eval::LeaveOneOut(texturer, hull, images, masks, c, masks[c]);
      mean.first += r.psnr_db / held.size();
      mean.second += r.ssim / held.size();
    }
    return mean;
  };
  const auto graph_cut = score(TextureOptions());
  TextureOptions vertex;
  vertex.mode = Mode::kVertex;
  vertex.visibility_downscale = 1;
  const auto averaged = score(vertex);
  std::printf(
      "dino leave-one-out over 5 views: graph cut + levelling PSNR %.2f dB, SSIM %.4f; "
      "vertex average %.2f dB, %.4f\n",
      graph_cut.first, graph_cut.second, averaged.first, averaged.second);
  // Measured: 16.8 dB (the hull of 36 views at 2 mm misplaces the toy's
  // bumpy skin by a pixel or two, which PSNR punishes; rendered next to
  // the photograph the views line up).
  EXPECT_GT(graph_cut.first, 15.5);
  EXPECT_GT(graph_cut.second, averaged.second);
}

}  // namespace
}  // namespace studio4d::texture
