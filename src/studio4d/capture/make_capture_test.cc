// Tests of MakeCapture: a capture folder from one image per camera and masks
// under the data set's own names.
#include "studio4d/capture/make_capture.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/rig.h"
#include "studio4d/core/test_util.h"

namespace fs = std::filesystem;

namespace studio4d::capture {
namespace {

// A data set as found on the web: view_a.ppm ... and mask_000.png ...
struct DataSet {
  core::TempDir dir;
  std::vector<std::string> names = {"view_a", "view_b", "view_c"};
  DataSet() {
    core::Rig rig;
    for (const auto& name : names) {
      core::Camera c;
      c.name = name;
      c.width = 32;
      c.height = 24;
      c.K << 30, 0, 16, 0, 30, 12, 0, 0, 1;
      c.t = Eigen::Vector3d(0, 0, 1);
      rig.cameras.push_back(c);
    }
    core::WriteCalibJson(rig, dir.path() / "calib.json");
    for (size_t i = 0; i < names.size(); ++i) {
      core::WriteImage(dir.path() / "images" / (names[i] + ".ppm"),
                       cv::Mat(24, 32, CV_8UC3, cv::Scalar(10, 20, 30 + i)));
      cv::Mat mask(24, 32, CV_8UC1, cv::Scalar(0));
      mask(cv::Rect(4, 4, 10 + i, 8)) = 1;  // a 0/1 mask
      core::WriteImage(dir.path() / "masks" / fmt::format("mask_{:03d}.png", i), mask);
    }
  }
  MakeCaptureOptions Options() const {
    MakeCaptureOptions o;
    o.images_dir = dir.path() / "images";
    o.calib_path = dir.path() / "calib.json";
    o.masks_dir = dir.path() / "masks";
    o.mask_pattern = "mask_{index:03d}.png";
    o.out_dir = dir.path() / "capture";
    return o;
  }
};

TEST(MakeCapture, WritesACaptureThatOpensWithFramesAndMasks) {
  const DataSet data;
  const MakeCaptureReport report = MakeCapture(data.Options());
  EXPECT_EQ(report.cameras, data.names);
  const CaptureInfo capture = OpenCapture(data.dir.path() / "capture");
  EXPECT_EQ(capture.cameras, data.names);
  EXPECT_EQ(capture.frame_indices, std::vector<int>{0});
  EXPECT_TRUE(capture.background_indices.empty());
  EXPECT_TRUE(fs::is_symlink(capture.FramePath(1, 0)));
  EXPECT_EQ(ReadFrame(capture, 2, 0).at<cv::Vec3b>(0, 0), cv::Vec3b(10, 20, 32));
  const cv::Mat mask =
      core::ReadGrayImage(data.dir.path() / "capture/masks/view_b/000000.png");
  EXPECT_EQ(cv::countNonZero(mask == 255), 11 * 8);  // 0/1 became 0/255
  EXPECT_EQ(cv::countNonZero(mask), 11 * 8);
  EXPECT_EQ(IndexCameraFolders(data.dir.path() / "capture/masks/", data.names),
            std::vector<int>{0});
  // Again over its own output, with copies: replaced, not refused.
  MakeCaptureOptions copy = data.Options();
  copy.copy = true;
  MakeCapture(copy);
  EXPECT_FALSE(fs::is_symlink(OpenCapture(copy.out_dir).FramePath(0, 0)));
}

TEST(MakeCapture, NamesTheCameraWhoseFileIsMissingAndLeavesNothing) {
  const DataSet data;
  MakeCaptureOptions o = data.Options();
  o.mask_pattern.clear();  // default: masks named like the cameras, which they are not
  core::ExpectInputError([&] { MakeCapture(o); }, "camera 'view_a': no mask named");
  EXPECT_FALSE(fs::exists(o.out_dir));
  o = data.Options();
  o.mask_pattern = "mask_{index1:03d}.png";  // 1-based: the third has none
  core::ExpectInputError([&] { MakeCapture(o); }, "camera 'view_c': mask");
  o.mask_pattern = "mask_{nope}.png";
  core::ExpectInputError([&] { MakeCapture(o); }, "not a valid pattern");
  fs::remove(data.dir.path() / "images/view_b.ppm");
  core::ExpectInputError([&] { MakeCapture(data.Options()); }, "camera 'view_b'");
  core::WriteImage(data.dir.path() / "images/view_b.png", cv::Mat(10, 10, CV_8UC3));
  core::ExpectInputError([&] { MakeCapture(data.Options()); },
                         "is 10x10 but the calibration says 32x24");
  EXPECT_FALSE(fs::exists(o.out_dir));
  for (const auto& entry : fs::directory_iterator(data.dir.path())) {
    EXPECT_EQ(entry.path().filename().string().find("partial"), std::string::npos);
  }
  fs::create_directories(o.out_dir);
  core::WriteFileAtomic(o.out_dir / "notes.txt", "mine");
  core::WriteImage(data.dir.path() / "images/view_b.png", cv::Mat(24, 32, CV_8UC3));
  core::ExpectInputError([&] { MakeCapture(data.Options()); }, "not a capture made");
  EXPECT_TRUE(fs::exists(o.out_dir / "notes.txt"));
}

}  // namespace
}  // namespace studio4d::capture
