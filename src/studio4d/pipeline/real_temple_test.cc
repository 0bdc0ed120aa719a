// Texturing real photographs: Middlebury's templeSparseRing (16 views, K R t
// per image, black cloth background; ../shared/data), taken from its files
// to a watertight mesh as docs/real-data.md does (import, make-capture,
// segment --method dark, reconstruct), then textured with one view left out
// and rendered into it: PSNR and SSIM on that view's mask.
#include <cstdio>

#include <gtest/gtest.h>

#include "studio4d/capture/frame_source.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"
#include "studio4d/eval/image_metrics.h"
#include "studio4d/mesh/ply.h"
#include "studio4d/pipeline/temple_test_util.h"
#include "studio4d/texture/texturer.h"

namespace fs = std::filesystem;

namespace studio4d::texture {
namespace {

TEST(RealTempleTest, LeaveOneOutPsnrOnRealPhotographs) {
  const fs::path data = core::SharedDataDir();
  if (data.empty()) GTEST_SKIP() << "../shared/data not present";
  const fs::path temple = data / "middlebury_temple";
  const core::TempDir dir;
  // The dark method's masks lose shaded flutes of the columns in some views;
  // with the exact hull (--max-missing 0) a column breaks wherever one view
  // lost it.
  const pipeline::testing::TempleRun run =
      pipeline::testing::ReconstructTemple(temple, dir.path(), /*max_missing=*/2);
  const core::Rig& rig = run.rig;
  const capture::CaptureInfo& capture = run.capture;
  const mesh::Mesh mesh = mesh::ReadPly(run.out_dir / "meshes" / "000000.ply");

  // The rig in the capture's order, its images and the dark-method masks.
  core::Rig ordered;
  for (const std::string& name : capture.cameras)
    ordered.cameras.push_back(rig.Get(name));
  const capture::FrameSet frame =
      capture::ImageFolderSource(capture, capture::FrameKind::kTake).Read(0);
  ASSERT_EQ(frame.num_missing(), 0);
  std::vector<cv::Mat> masks;
  for (const std::string& name : capture.cameras) {
    masks.push_back(core::ReadGrayImage(run.out_dir / "masks" / name / "000000.png"));
  }
  TextureOptions texture_options;
  texture_options.depth_tolerance_m = 0.002;  // the temple is 16 cm tall
  const Texturer texturer(ordered, texture_options);
  double psnr = 0, ssim = 0;
  const std::vector<int> held = {0, 4, 8, 12};
  for (int c : held) {
    const eval::LeaveOneOutResult r =
        eval::LeaveOneOut(texturer, mesh, frame.images, masks, c, masks[c]);
    psnr += r.psnr_db / held.size();
    ssim += r.ssim / held.size();
  }
  std::printf("temple leave-one-out over %zu of 16 views: PSNR %.2f dB, SSIM %.4f\n",
              held.size(), psnr, ssim);
  // Measured: 18.42 dB, SSIM 0.438 (with the exact hull, --max-missing 0,
  // the broken columns gave 14.7 dB).
  EXPECT_GT(psnr, 17.5);
}

}  // namespace
}  // namespace studio4d::texture
