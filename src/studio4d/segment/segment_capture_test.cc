// Whole-capture segmentation on a small painted capture folder: masks on
// disk, the truth report, and the errors a user can cause.
#include "studio4d/segment/segment_capture.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"
#include "studio4d/segment/mask_metrics.h"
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

TEST(SegmentCapture, AnUnreadableImageNamesTheCameraAndTheFrame) {
  const core::TempDir dir;
  WritePaintedCapture(dir.path());
  core::WriteFileAtomic(dir.path() / "frames" / "cam01" / "000001.png", "not a png");
  capture::OpenCaptureOptions open;
  open.check_all_sizes = false;  // else the capture itself is refused
  const capture::CaptureInfo info = capture::OpenCapture(dir.path(), open);
  SegmentCaptureOptions options;
  options.parallel = false;
  core::ExpectInputError([&] { SegmentCapture(info, options, dir.path() / "out"); },
                         "frame 1: cam01");
}

// The same take as one video per camera: frames read through the same
// FrameSource as `run`, so `segment` takes videos too. `ext` picks the codec.
// Returns the report; the masks are in `out`.
SegmentCaptureReport SegmentAsVideos(const fs::path& png, const fs::path& root,
                                     const std::string& ext, const fs::path& out) {
  fs::copy(png, root, fs::copy_options::recursive);
  for (const std::string name : {"cam00", "cam01"}) {
    std::vector<fs::path> images;
    for (int f = 0; f < 3; ++f)
      images.push_back(png / "frames" / name / fmt::format("{:06d}.png", f));
    fs::remove_all(root / "frames" / name);
    capture::WriteVideo(root / "frames" / (name + ext), images, 25);
  }
  const capture::CaptureInfo info = capture::OpenCapture(root);
  EXPECT_EQ(info.frame_videos.size(), 2u);
  return SegmentCapture(info, {}, out);
}

TEST(SegmentCapture, AVideoTakeGivesTheMasksOfItsImages) {
  const core::TempDir dir;
  const fs::path png = dir.path() / "png";
  WritePaintedCapture(png);
  const SegmentCaptureReport from_png =
      SegmentCapture(capture::OpenCapture(png), {}, dir.path() / "png_out");
  // FFV1 (.mkv) is lossless: the very same masks.
  const SegmentCaptureReport lossless =
      SegmentAsVideos(png, dir.path() / "mkv", ".mkv", dir.path() / "mkv_out");
  EXPECT_EQ(lossless.num_frames, 3);
  // Motion JPEG (.avi) moves pixels by a few levels against PNG background
  // plates. Measured: 0.988-0.989 F1 against the PNG take's masks, 0.987
  // mean F1 against the truth (PNG: 0.9987).
  const SegmentCaptureReport lossy =
      SegmentAsVideos(png, dir.path() / "avi", ".avi", dir.path() / "avi_out");
  for (const std::string name : {"cam00", "cam01"}) {
    for (int f = 0; f < 3; ++f) {
      const cv::Mat reference =
          core::ReadGrayImage(MaskPath(dir.path() / "png_out", name, f));
      EXPECT_EQ(cv::countNonZero(core::ReadGrayImage(MaskPath(dir.path() / "mkv_out",
                                                              name, f)) != reference),
                0)
          << name << " frame " << f;
      const MaskScore s = CompareMasks(
          core::ReadGrayImage(MaskPath(dir.path() / "avi_out", name, f)), reference);
      EXPECT_GE(s.f1, 0.98) << name << " frame " << f;
    }
  }
  EXPECT_DOUBLE_EQ(lossless.mean_f1, from_png.mean_f1);
  ASSERT_TRUE(lossy.scored);
  EXPECT_GE(lossy.mean_f1, 0.98);
  EXPECT_NEAR(lossy.mean_f1, from_png.mean_f1, 0.02);
}

}  // namespace
}  // namespace studio4d::segment
