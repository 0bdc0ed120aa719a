// Real photographs: OpenCV's sample chessboard images (left01..14.jpg and
// right01..14.jpg, a 9x6 board seen by a stereo pair at 640x480, shipped by
// Debian's opencv-doc package). Our detector plus Zhang calibration must do at
// least as well as OpenCV 4.6's own pipeline (findChessboardCorners +
// cornerSubPix + calibrateCamera, as in its calibration sample): lower or
// equal RMS and a focal length within 1% of its.
#include <filesystem>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/calib/calibrate.h"
#include "studio4d/calib/chessboard.h"
#include "studio4d/calib/intrinsics.h"

namespace studio4d::calib {
namespace {

namespace fs = std::filesystem;

const fs::path kData = "/usr/share/doc/opencv-doc/examples/data";

std::vector<fs::path> Images(const std::string& side) {
  std::vector<fs::path> out;
  for (int i = 1; i <= 14; ++i) {
    const fs::path p = kData / fmt::format("{}{:02d}.jpg", side, i);
    if (fs::exists(p)) out.push_back(p);
  }
  return out;
}

struct Figures {
  double rms = 0, fx = 0, fy = 0;
  int views = 0;
};

// OpenCV's calibration sample, step by step (samples/cpp/calibration.cpp):
// 11x11 cornerSubPix window, 30 iterations or 1e-4 px.
Figures OpenCvPipeline(const std::vector<fs::path>& files, bool sector_based) {
  std::vector<std::vector<cv::Point2f>> image_points;
  cv::Size size;
  for (const auto& f : files) {
    const cv::Mat gray = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
    size = gray.size();
    std::vector<cv::Point2f> corners;
    bool found;
    if (sector_based) {
      found = cv::findChessboardCornersSB(
          gray, cv::Size(9, 6), corners,
          cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
    } else {
      found = cv::findChessboardCorners(
          gray, cv::Size(9, 6), corners,
          cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
      if (found) {
        cv::cornerSubPix(
            gray, corners, cv::Size(11, 11), cv::Size(-1, -1),
            cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 1e-4));
      }
    }
    if (found) image_points.push_back(corners);
  }
  std::vector<cv::Point3f> board;
  for (int j = 0; j < 6; ++j) {
    for (int i = 0; i < 9; ++i) board.emplace_back(0.025f * i, 0.025f * j, 0.0f);
  }
  std::vector<std::vector<cv::Point3f>> object_points(image_points.size(), board);
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  Figures out;
  out.rms =
      cv::calibrateCamera(object_points, image_points, size, K, dist, rvecs, tvecs, 0);
  out.fx = K.at<double>(0, 0);
  out.fy = K.at<double>(1, 1);
  out.views = static_cast<int>(image_points.size());
  return out;
}

Figures Ours(const std::vector<fs::path>& files) {
  const Board board{9, 6, 0.025};
  IntrinsicsInput input;
  input.camera = "real";
  for (const auto& f : files) {
    const cv::Mat gray = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
    input.width = gray.cols;
    input.height = gray.rows;
    input.views.push_back(DetectChessboard(gray, board).corners);
    input.view_names.push_back(f.stem().string());
  }
  const IntrinsicsResult r = CalibrateIntrinsics(board, input);
  return {r.rms_px, r.camera.fx(), r.camera.fy(), r.views_used};
}

class RealImages : public ::testing::TestWithParam<std::string> {};

TEST_P(RealImages, AtLeastAsGoodAsOpenCvPipeline) {
  const auto files = Images(GetParam());
  if (files.size() < 10)
    GTEST_SKIP() << "opencv-doc sample images not installed in " << kData;
  const Figures ocv = OpenCvPipeline(files, false);
  const Figures ours = Ours(files);
  RecordProperty("opencv_rms_px", std::to_string(ocv.rms));
  RecordProperty("ours_rms_px", std::to_string(ours.rms));
  std::printf(
      "%s: OpenCV %d views RMS %.4f fx %.2f fy %.2f | ours %d views RMS %.4f fx %.2f fy "
      "%.2f\n",
      GetParam().c_str(), ocv.views, ocv.rms, ocv.fx, ocv.fy, ours.views, ours.rms,
      ours.fx, ours.fy);
  EXPECT_EQ(ours.views, ocv.views);
  EXPECT_LE(ours.rms, ocv.rms);
  EXPECT_NEAR(ours.fx, ocv.fx, 0.01 * ocv.fx);
  EXPECT_NEAR(ours.fy, ocv.fy, 0.01 * ocv.fy);
}

INSTANTIATE_TEST_SUITE_P(OpenCvSamples, RealImages, ::testing::Values("left", "right"));

TEST(RealImagesSectorBased, BeatsFindChessboardCornersSB) {
  const auto files = Images("left");
  if (files.size() < 10)
    GTEST_SKIP() << "opencv-doc sample images not installed in " << kData;
  const Figures sb = OpenCvPipeline(files, true);
  const Figures ours = Ours(files);
  std::printf("left: OpenCV SB %d views RMS %.4f fx %.2f | ours RMS %.4f fx %.2f\n",
              sb.views, sb.rms, sb.fx, ours.rms, ours.fx);
  EXPECT_LE(ours.rms, sb.rms);
}

TEST(RealImagesStereo, TwoCameraRig) {
  const auto left = Images("left"), right = Images("right");
  if (left.size() < 10 || right.size() != left.size()) {
    GTEST_SKIP() << "opencv-doc sample images not installed in " << kData;
  }
  CalibrationImages images;
  images.board = Board{9, 6, 0.025};
  images.cameras = {{"left", left}, {"right", right}};
  for (const auto& f : left) images.view_names.push_back(f.stem().string().substr(4));
  CalibrateOptions options;
  options.world.kind = WorldFrameOptions::Kind::kCamera;
  options.world.camera = "left";
  const CalibrationResult r = Calibrate(images, options);
  std::printf("%s\n", r.summary.Table().c_str());
  // One rigid stereo pair: joint RMS close to each camera's own.
  for (const auto& c : r.summary.cameras)
    EXPECT_LT(c.rms_px, 1.3 * c.intrinsics_rms_px) << c.name;
  // The pair is side by side: baseline mostly along x, cameras nearly parallel.
  const Eigen::Vector3d baseline = r.rig.cameras[1].CentreInWorld();
  EXPECT_GT(std::abs(baseline.x()), 3 * std::abs(baseline.z()));
  EXPECT_LT(core::RotationAngleDeg(r.rig.cameras[1].R, Eigen::Matrix3d::Identity()), 5.0);
}

}  // namespace
}  // namespace studio4d::calib
