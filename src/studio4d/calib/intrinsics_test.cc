// Tests of Zhang's closed form and the intrinsic refinement on projected
// corners with known truth.
#include "studio4d/calib/intrinsics.h"

#include <random>

#include <gtest/gtest.h>

#include "studio4d/calib/board_test_util.h"
#include "studio4d/core/test_util.h"

namespace studio4d::calib {
namespace {

struct Views {
  IntrinsicsInput input;
  std::vector<Pose> truth;
};

Views MakeViews(const core::Camera& camera, const Board& board, int n, double noise_px,
                double max_tilt_deg, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  Views out;
  out.input.camera = "cam";
  out.input.width = camera.width;
  out.input.height = camera.height;
  for (int v = 0; v < n; ++v) {
    Pose p;
    testing::RandomBoardPose(camera, board, 0.8, max_tilt_deg, &rng, &p.R, &p.t);
    auto corners = testing::ProjectCorners(camera, p.R, p.t, board);
    for (auto& c : corners) c += Eigen::Vector2d(noise(rng), noise(rng));
    out.input.views.push_back(corners);
    out.input.view_names.push_back(fmt::format("{:06d}", v));
    out.truth.push_back(p);
  }
  return out;
}

TEST(Intrinsics, ZhangClosedFormIsExactWithoutDistortionOrNoise) {
  core::Camera camera = testing::TestCamera();
  camera.dist = {0, 0, 0, 0, 0};
  const Board board{9, 6, 0.04};
  const Views views = MakeViews(camera, board, 6, 0.0, 45, 3);
  std::vector<Eigen::Matrix3d> hs;
  for (const auto& v : views.input.views) hs.push_back(BoardHomography(board, v));
  Eigen::Matrix3d K;
  ASSERT_TRUE(ZhangClosedForm(hs, &K));
  EXPECT_NEAR(K(0, 0), camera.fx(), 1e-4 * camera.fx());
  EXPECT_NEAR(K(1, 1), camera.fy(), 1e-4 * camera.fy());
  EXPECT_NEAR(K(0, 2), camera.cx(), 0.05);
  EXPECT_NEAR(K(1, 2), camera.cy(), 0.05);
  const Pose p = PoseFromHomography(K, hs[0]);
  EXPECT_LT(core::RotationAngleDeg(p.R, views.truth[0].R), 0.01);
  EXPECT_LT((p.t - views.truth[0].t).norm(), 1e-4);
}

TEST(Intrinsics, RefinementRecoversDistortedCamera) {
  const core::Camera camera = testing::TestCamera();
  const Board board{9, 6, 0.04};
  const double noise = 0.15;  // per coordinate
  const int n = 30;
  const Views views = MakeViews(camera, board, n, noise, 50, 5);
  const IntrinsicsResult r = CalibrateIntrinsics(board, views.input);
  EXPECT_EQ(r.views_used, n);
  EXPECT_NEAR(r.camera.fx(), camera.fx(), 0.002 * camera.fx());
  EXPECT_NEAR(r.camera.fy(), camera.fy(), 0.002 * camera.fy());
  EXPECT_NEAR(r.camera.cx(), camera.cx(), 1.0);
  EXPECT_NEAR(r.camera.cy(), camera.cy(), 1.0);
  EXPECT_NEAR(r.camera.dist[0], camera.dist[0], 0.01);
  // RMS per corner (as OpenCV's) of a least-squares fit: the 2D noise
  // sqrt(2) * sigma times sqrt(1 - parameters / residuals).
  const double expected =
      std::sqrt(2.0) * noise * std::sqrt(1.0 - (9.0 + 6 * n) / (108.0 * n));
  EXPECT_NEAR(r.rms_px, expected, 0.05 * expected);
  for (int v = 0; v < n; ++v) {
    EXPECT_LT(core::RotationAngleDeg(r.cam_from_board[v].R, views.truth[v].R), 0.5);
  }
}

TEST(Intrinsics, DropsOutlierViewAndNamesIt) {
  const core::Camera camera = testing::TestCamera();
  const Board board{9, 6, 0.04};
  Views views = MakeViews(camera, board, 12, 0.1, 50, 8);
  // View 4: two corners swapped, as a mis-detection would.
  std::swap(views.input.views[4][10], views.input.views[4][20]);
  const IntrinsicsResult r = CalibrateIntrinsics(board, views.input);
  ASSERT_EQ(r.dropped.size(), 1u);
  EXPECT_EQ(r.dropped[0], "000004");
  EXPECT_FALSE(r.used[4]);
  EXPECT_EQ(r.views_used, 11);
  EXPECT_NEAR(r.camera.fx(), camera.fx(), 0.002 * camera.fx());
}

TEST(Intrinsics, TooFewViewsIsAnInputErrorNamingCameraAndCount) {
  const core::Camera camera = testing::TestCamera();
  const Board board{9, 6, 0.04};
  Views views = MakeViews(camera, board, 5, 0.1, 50, 9);
  for (int v = 2; v < 5; ++v) views.input.views[v].clear();
  core::ExpectInputError(
      [&] { CalibrateIntrinsics(board, views.input); },
      "camera cam: the 9x6 board was found in 2 of 5 images; at least 3");
}

TEST(Intrinsics, FrontoParallelViewsAreDegenerate) {
  const core::Camera camera = testing::TestCamera();
  const Board board{9, 6, 0.04};
  // Tilted by at most 2 degrees: focal length and distance are confounded.
  const Views views = MakeViews(camera, board, 10, 0.1, 2, 10);
  core::ExpectInputError([&] { CalibrateIntrinsics(board, views.input); },
                         "degenerate views");
}

}  // namespace
}  // namespace studio4d::calib
