// Tests of the capture folder reader: layout, validation errors, Bayer.
#include "studio4d/capture/capture.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"

namespace fs = std::filesystem;

namespace studio4d::capture {
namespace {

using core::ExpectInputError;

void MakeCapture(const fs::path& root, int cameras, int frames) {
  std::vector<std::string> names;
  for (int c = 0; c < cameras; ++c) names.push_back(fmt::format("cam{:02d}", c));
  WriteCaptureJson(root, names, 25, BoardSpec{});
  const cv::Mat image(24, 32, CV_8UC3, cv::Scalar(0, 200, 0));
  for (const auto& name : names) {
    for (int f = 0; f < frames; ++f) {
      core::WriteImage(root / "frames" / name / fmt::format("{:06d}.png", f), image);
    }
    core::WriteImage(root / "background" / name / "000000.png", image);
  }
}

TEST(Capture, IndexesAValidCapture) {
  const core::TempDir dir;
  MakeCapture(dir.path(), 3, 4);
  const CaptureInfo info = OpenCapture(dir.path());
  EXPECT_EQ(info.num_cameras(), 3);
  EXPECT_EQ(info.frame_indices, (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(info.background_indices, (std::vector<int>{0}));
  EXPECT_TRUE(info.calibration_indices.empty());
  EXPECT_EQ(info.image_sizes[2], cv::Size(32, 24));
  EXPECT_EQ(info.CameraIndex("cam01"), 1);
  EXPECT_EQ(ReadFrame(info, 1, 2).size(), cv::Size(32, 24));
  EXPECT_EQ(SelectFrames(info.frame_indices, "1:3"), (std::vector<int>{1, 2}));
  EXPECT_EQ(SelectFrames(info.frame_indices, "2:"), (std::vector<int>{2, 3}));
  EXPECT_EQ(SelectFrames(info.frame_indices, "3"), (std::vector<int>{3}));
  ExpectInputError([&] { SelectFrames(info.frame_indices, "x:y"); }, "--frames");
  ExpectInputError([&] { SelectFrames(info.frame_indices, "10:20"); }, "selects none");
}

TEST(Capture, NamesTheCameraAndFrameThatDisagree) {
  const core::TempDir dir;
  MakeCapture(dir.path(), 3, 4);
  fs::remove(dir.path() / "frames/cam02/000003.png");
  ExpectInputError([&] { OpenCapture(dir.path()); },
                   "camera 'cam02' lacks frames frame 3");
  core::WriteImage(dir.path() / "frames/cam02/000003.png", cv::Mat(10, 10, CV_8UC3));
  ExpectInputError([&] { OpenCapture(dir.path()); }, "cam02");
  ExpectInputError([&] { OpenCapture(dir.path()); }, "one image size");
  fs::remove(dir.path() / "frames/cam02/000003.png");
  core::WriteImage(dir.path() / "frames/cam01/000007.png", cv::Mat(24, 32, CV_8UC3));
  ExpectInputError([&] { OpenCapture(dir.path()); }, "frame 7");
}

TEST(Capture, RefusesMalformedCaptureJson) {
  const core::TempDir dir;
  ExpectInputError([&] { OpenCapture(dir.path() / "none"); }, "not found");
  ExpectInputError([&] { OpenCapture(dir.path()); }, "no capture.json");
  core::WriteFileAtomic(dir.path() / "capture.json", "{\"cameras\": [\"a\", ");
  ExpectInputError([&] { OpenCapture(dir.path()); }, "not valid JSON");
  core::WriteFileAtomic(dir.path() / "capture.json", "\x01garbage");
  ExpectInputError([&] { OpenCapture(dir.path()); }, "capture.json");
  core::WriteFileAtomic(dir.path() / "capture.json", "{\"cameras\": [\"a\", \"a\"]}");
  ExpectInputError([&] { OpenCapture(dir.path()); }, "appears twice");
  core::WriteFileAtomic(dir.path() / "capture.json", "{\"cameras\": [\"a\"]}");
  fs::create_directories(dir.path() / "frames");
  ExpectInputError([&] { OpenCapture(dir.path()); }, "camera 'a' has no folder");
}

TEST(Capture, BayerMosaicRoundTripsColours) {
  // A smooth colour image survives mosaicking and debayering nearly unchanged,
  // and the channels are not swapped (red stays red).
  cv::Mat bgr(64, 64, CV_8UC3);
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(40, 90 + x, 200 - y);
  }
  const cv::Mat back = DebayerRggb(MosaicRggb(bgr));
  cv::Mat diff;
  cv::absdiff(bgr(cv::Rect(2, 2, 60, 60)), back(cv::Rect(2, 2, 60, 60)), diff);
  double max_diff = 0;
  cv::minMaxLoc(diff.reshape(1), nullptr, &max_diff);
  EXPECT_LE(max_diff, 3);
}

}  // namespace
}  // namespace studio4d::capture
