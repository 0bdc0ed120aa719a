// Whole-capture segmentation on a small painted capture folder: masks on
// disk, the truth report, and the errors a user can cause.
#include "studio4d/segment/segment_capture.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"
#include "studio4d/segment/test_scene.h"

namespace fs = std::filesystem;

namespace studio4d::segment {
namespace {

// Two cameras, three frames each, truth masks.
void WritePaintedCapture(const fs::path& root, int frames = 3) {
  capture::WriteCaptureJson(root, {"cam00", "cam01"}, 25, {});
  for (int cam = 0; cam < 2; ++cam) {
    const std::string name = cam == 0 ? "cam00" : "cam01";
    for (int f = 0; f < frames; ++f) {
      testing::SceneOptions so;
      so.width = 160;
      so.height = 120;
      so.seed = 10 * cam + 1;  // one studio per camera; frames alike
      testing::Scene scene = testing::MakeScene(so);
      if (f == 0) {
        for (size_t i = 0; i < scene.background.size(); ++i) {
          core::WriteImage(root / "background" / name / fmt::format("{:06d}.png", i),
                           scene.background[i]);
        }
      }
      core::WriteImage(root / "frames" / name / fmt::format("{:06d}.png", f),
                       scene.frame);
      core::WriteImage(root / "truth" / "masks" / name / fmt::format("{:06d}.png", f),
                       scene.truth);
    }
  }
}

TEST(SegmentCapture, WritesMasksAndScoresTruth) {
  const core::TempDir dir;
  WritePaintedCapture(dir.path() / "capture");
  const capture::CaptureInfo info = capture::OpenCapture(dir.path() / "capture");
  ASSERT_TRUE(info.has_truth);
  SegmentCaptureOptions options;
  options.frames = "1:";
  const SegmentCaptureReport report = SegmentCapture(info, options, dir.path() / "out");
  EXPECT_EQ(report.num_cameras, 2);
  EXPECT_EQ(report.num_frames, 2);
  ASSERT_TRUE(report.scored);
  EXPECT_GE(report.mean_f1, 0.97);
  EXPECT_EQ(report.camera_mean_f1.size(), 2u);
  EXPECT_FALSE(fs::exists(MaskPath(dir.path() / "out", "cam00", 0)));
  const cv::Mat mask = core::ReadGrayImage(MaskPath(dir.path() / "out", "cam01", 2));
  EXPECT_EQ(mask.size(), cv::Size(160, 120));
  double lo, hi;
  cv::minMaxLoc(mask, &lo, &hi);
  EXPECT_EQ(lo, 0);
  EXPECT_EQ(hi, 255);
  EXPECT_EQ(cv::countNonZero((mask != 0) & (mask != 255)), 0);
}

TEST(SegmentCapture, NoBackgroundFramesIsAnInputError) {
  const core::TempDir dir;
  WritePaintedCapture(dir.path(), 1);
  fs::remove_all(dir.path() / "background");
  capture::CaptureInfo info = capture::OpenCapture(dir.path());
  core::ExpectInputError([&] { SegmentCapture(info, {}, dir.path() / "out"); },
                         "no background frames");
}

TEST(SegmentCapture, EmptyFrameRangeIsAnInputError) {
  const core::TempDir dir;
  WritePaintedCapture(dir.path(), 1);
  const capture::CaptureInfo info = capture::OpenCapture(dir.path());
  SegmentCaptureOptions options;
  options.frames = "5:9";
  core::ExpectInputError([&] { SegmentCapture(info, options, dir.path() / "out"); },
                         "selects none");
}

}  // namespace
}  // namespace studio4d::segment
