// Tests of the rig calibration on projected corners with known truth (the
// bars of issue 4), and of its errors on bad input.
#include "studio4d/calib/calibrate.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "studio4d/calib/board_test_util.h"
#include "studio4d/core/test_util.h"

namespace studio4d::calib {
namespace {

struct Scene {
  std::vector<core::Camera> cameras;
  std::vector<Pose> boards;  // world_from_board; the last lies on the floor
  RigDetections detections;
};

Scene MakeScene(int ring, bool top, int views, double noise_px, unsigned seed) {
  Scene s;
  const Board board{9, 6, 0.06};
  s.cameras = testing::StudioRig(ring, top, 1624, 1236, 1050, seed);
  s.boards = testing::RandomVolumeBoards(board, views, seed + 1);
  s.boards.push_back(testing::FloorBoardPose(board));
  std::mt19937 rng(seed + 2);
  std::normal_distribution<double> noise(0.0, noise_px);
  s.detections.board = board;
  for (size_t v = 0; v < s.boards.size(); ++v)
    s.detections.view_names.push_back(fmt::format("{:06d}", v));
  for (const auto& cam : s.cameras) {
    CameraDetections d;
    d.name = cam.name;
    d.width = cam.width;
    d.height = cam.height;
    for (const auto& b : s.boards) {
      std::vector<Eigen::Vector2d> corners;
      if (testing::SeesBoard(cam, b, board)) {
        for (int k = 0; k < board.num_corners(); ++k) {
          Eigen::Vector2d px;
          cam.Project(b * board.Corner(k), &px);
          corners.push_back(px + Eigen::Vector2d(noise(rng), noise(rng)));
        }
      }
      d.views.push_back(corners);
      d.rejections.push_back(corners.empty() ? "no board" : "");
    }
    s.detections.cameras.push_back(d);
  }
  return s;
}

void ExpectBars(const Scene& s, const CalibrationResult& r, double noise_px) {
  ASSERT_EQ(r.rig.size(), static_cast<int>(s.cameras.size()));
  for (size_t c = 0; c < s.cameras.size(); ++c) {
    const core::Camera& truth = s.cameras[c];
    const core::Camera& got = r.rig.cameras[c];
    EXPECT_NEAR(got.fx(), truth.fx(), 0.002 * truth.fx()) << truth.name;
    EXPECT_NEAR(got.fy(), truth.fy(), 0.002 * truth.fy()) << truth.name;
    EXPECT_NEAR(got.cx(), truth.cx(), 1.0) << truth.name;
    EXPECT_NEAR(got.cy(), truth.cy(), 1.0) << truth.name;
    EXPECT_LT((got.CentreInWorld() - truth.CentreInWorld()).norm(), 0.005) << truth.name;
    EXPECT_LT(core::RotationAngleDeg(got.R, truth.R), 0.05) << truth.name;
  }
  // Overall RMS within 10% of the corner noise (per corner, as OpenCV's RMS).
  const double noise_rms = std::sqrt(2.0) * noise_px;
  EXPECT_NEAR(r.summary.rms_px, noise_rms, 0.1 * noise_rms);
}

TEST(Calibrate, RingAndTopCameraMeetTheBars) {
  // Corner noise per coordinate: above the 0.03-0.05 px the detector shows on
  // rendered boards (chessboard_test), so the bars hold with a margin.
  const double noise = 0.08;
  const Scene s = MakeScene(12, true, 40, noise, 11);
  const CalibrationResult r = CalibrateRig(s.detections, CalibrateOptions{});
  ExpectBars(s, r, noise);
  // The same optimum as an adjustment started from the truth: what is left is
  // the noise, not the initialisation.
  BundleProblem oracle;
  oracle.board = s.detections.board;
  oracle.cameras = s.cameras;
  oracle.boards = s.boards;
  oracle.board_fixed.assign(s.boards.size(), 0);
  oracle.board_fixed.back() = 1;
  for (int c = 0; c < static_cast<int>(s.cameras.size()); ++c) {
    for (int v = 0; v < static_cast<int>(s.boards.size()); ++v) {
      const auto& corners = s.detections.cameras[c].views[v];
      if (!corners.empty()) oracle.observations.push_back({c, v, corners});
    }
  }
  SolveBundle(BundleOptions{}, &oracle);
  // The same rule as the pipeline for a k3 that folds the lens model.
  if (const std::vector<int> folded = FoldedCameras(oracle.cameras); !folded.empty()) {
    for (int c : folded) oracle.cameras[c].dist[4] = 0.0;
    oracle.fix_k3 = true;
    SolveBundle(BundleOptions{}, &oracle);
  }
  for (int c = 0; c < static_cast<int>(s.cameras.size()); ++c) {
    EXPECT_NEAR(r.rig.cameras[c].fx(), oracle.cameras[c].fx(), 1e-3);
    EXPECT_LT(
        (r.rig.cameras[c].CentreInWorld() - oracle.cameras[c].CentreInWorld()).norm(),
        1e-5);
  }
  EXPECT_NE(r.summary.world_frame.find("view 000040"), std::string::npos)
      << r.summary.world_frame;
  EXPECT_NE(r.summary.Table().find("cam12"), std::string::npos);
  // Cameras on opposite sides of the ring share no view: some must have been
  // reached through others, not from the root directly.
  std::string root;
  for (const auto& c : r.summary.cameras) {
    if (c.parent.empty()) root = c.name;
  }
  int indirect = 0;
  for (const auto& c : r.summary.cameras)
    indirect += !c.parent.empty() && c.parent != root;
  EXPECT_GE(indirect, 3);
}

TEST(Calibrate, WorldFrameFromACamera) {
  const double noise = 0.08;
  Scene s = MakeScene(6, false, 40, noise, 21);
  CalibrateOptions options;
  options.world.kind = WorldFrameOptions::Kind::kCamera;
  options.world.camera = "cam02";
  const CalibrationResult r = CalibrateRig(s.detections, options);
  // Truth re-expressed in cam02's frame.
  const Pose world_from_ref{s.cameras[2].R.transpose(), s.cameras[2].CentreInWorld()};
  for (auto& cam : s.cameras) {
    cam.t = cam.R * world_from_ref.t + cam.t;
    cam.R = cam.R * world_from_ref.R;
  }
  EXPECT_LT(core::RotationAngleDeg(r.rig.cameras[2].R, Eigen::Matrix3d::Identity()),
            1e-9);
  ExpectBars(s, r, noise);
}

// An adjustment cut short is said, not hidden: the rig (its RMS near the
// noise: the per-camera start is close) with `converged` false, in the
// report and as a warning.
TEST(Calibrate, AnAdjustmentThatDoesNotConvergeIsSaid) {
  const double noise = 0.08;
  Scene s = MakeScene(6, false, 40, noise, 21);
  CalibrateOptions options;
  const CalibrationResult full = CalibrateRig(s.detections, options);
  EXPECT_TRUE(full.summary.converged);
  options.bundle.max_iterations = 1;
  const CalibrationResult cut = CalibrateRig(s.detections, options);
  EXPECT_FALSE(cut.summary.converged);
  EXPECT_NE(cut.summary.FullReport().find("stopped before converging"),
            std::string::npos);
  EXPECT_LT(cut.summary.rms_px, 2 * full.summary.rms_px);
}

TEST(Calibrate, SingleCameraIsPlainIntrinsics) {
  Scene s = MakeScene(6, false, 30, 0.1, 31);
  s.detections.cameras.resize(1);
  const CalibrationResult r = CalibrateRig(s.detections, CalibrateOptions{});
  ASSERT_EQ(r.rig.size(), 1);
  EXPECT_NEAR(r.rig.cameras[0].fx(), s.cameras[0].fx(), 0.002 * s.cameras[0].fx());
  EXPECT_LT(core::RotationAngleDeg(r.rig.cameras[0].R, Eigen::Matrix3d::Identity()),
            1e-9);
}

TEST(Calibrate, OutlierObservationIsDroppedAndNamed) {
  Scene s = MakeScene(6, false, 40, 0.08, 41);
  // Find a view of cam03 that others see too, and corrupt it.
  int view = -1;
  for (int v = 0; v < 30 && view < 0; ++v) {
    if (!s.detections.cameras[3].views[v].empty() &&
        !s.detections.cameras[2].views[v].empty())
      view = v;
  }
  ASSERT_GE(view, 0);
  // A mis-detection: two rows of corners swapped.
  auto& corners = s.detections.cameras[3].views[view];
  std::swap_ranges(corners.begin() + 9, corners.begin() + 18, corners.begin() + 18);
  const CalibrationResult r = CalibrateRig(s.detections, CalibrateOptions{});
  const auto& dropped = r.summary.cameras[3].dropped;
  EXPECT_NE(std::find(dropped.begin(), dropped.end(), fmt::format("{:06d}", view)),
            dropped.end());
  ExpectBars(s, r, 0.08);
}

TEST(Calibrate, CameraWithoutBoardIsNamed) {
  Scene s = MakeScene(6, false, 20, 0.1, 51);
  for (auto& v : s.detections.cameras[4].views) v.clear();
  core::ExpectInputError(
      [&] { CalibrateRig(s.detections, CalibrateOptions{}); },
      "camera cam04: the 9x6 board was found in 0 of 21 images; at least 3");
}

TEST(Calibrate, DisconnectedCameraIsAnError) {
  Scene s = MakeScene(6, false, 30, 0.1, 61);
  // cam05 keeps only views no other camera saw: give it its own boards.
  const Scene other = MakeScene(6, false, 30, 0.1, 62);
  s.detections.view_names.resize(62);
  for (int v = 31; v < 62; ++v) s.detections.view_names[v] = fmt::format("{:06d}", v);
  for (int c = 0; c < 6; ++c) {
    auto& views = s.detections.cameras[c].views;
    views.resize(62);
    if (c == 5) {
      for (int v = 0; v < 31; ++v) views[v].clear();
      for (int v = 0; v < 31; ++v) views[31 + v] = other.detections.cameras[5].views[v];
    }
  }
  core::ExpectInputError([&] { CalibrateRig(s.detections, CalibrateOptions{}); },
                         "camera cam05 is not connected to the others");
}

TEST(Calibrate, MissingFloorViewIsAnErrorNotAGuess) {
  Scene s = MakeScene(6, false, 30, 0.08, 81);
  for (auto& c : s.detections.cameras) c.views.back().clear();
  core::ExpectInputError([&] { CalibrateRig(s.detections, CalibrateOptions{}); },
                         "no view shows the board lying on the floor");
}

TEST(Calibrate, SymmetricBoardIsRefusedForARig) {
  Scene s = MakeScene(3, false, 10, 0.1, 71);
  s.detections.board = Board{8, 6, 0.06};
  core::ExpectInputError([&] { CalibrateRig(s.detections, CalibrateOptions{}); },
                         "looks the same turned by 180 degrees");
}

TEST(Calibrate, ImagesOfDifferentSizesInOneCamera) {
  core::TempDir dir;
  cv::imwrite((dir.path() / "a.png").string(), cv::Mat(48, 64, CV_8U, cv::Scalar(100)));
  cv::imwrite((dir.path() / "b.png").string(), cv::Mat(40, 64, CV_8U, cv::Scalar(100)));
  const CalibrationImages images =
      ImagesFromGlobs(Board{9, 6, 0.05}, {{"left", (dir.path() / "*.png").string()}});
  ASSERT_EQ(images.cameras[0].images.size(), 2u);
  core::ExpectInputError([&] { DetectRig(images, DetectorOptions{}); },
                         "camera left: images of different sizes");
}

TEST(Calibrate, GlobsMustMatchAndAgree) {
  core::TempDir dir;
  cv::imwrite((dir.path() / "a1.png").string(), cv::Mat(48, 64, CV_8U, cv::Scalar(100)));
  cv::imwrite((dir.path() / "b1.png").string(), cv::Mat(48, 64, CV_8U, cv::Scalar(100)));
  cv::imwrite((dir.path() / "b2.png").string(), cv::Mat(48, 64, CV_8U, cv::Scalar(100)));
  const Board board{9, 6, 0.05};
  core::ExpectInputError(
      [&] {
        ImagesFromGlobs(board, {{"x", (dir.path() / "none*.png").string()}});
      },
      "camera x: no image matches");
  core::ExpectInputError(
      [&] {
        ImagesFromGlobs(board, {{"a", (dir.path() / "a*.png").string()},
                                {"b", (dir.path() / "b*.png").string()}});
      },
      "camera b has 2 images but camera a has 1");
}

}  // namespace
}  // namespace studio4d::calib
