// Tests of the chessboard detector on rendered images with exact corner truth.
#include "studio4d/calib/chessboard.h"

#include <random>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "studio4d/calib/board_test_util.h"
#include "studio4d/core/camera.h"

namespace studio4d::calib {
namespace {

using testing::ProjectCorners;
using testing::RenderBoard;
using testing::TestCamera;

double RmsError(const std::vector<Eigen::Vector2d>& a,
                const std::vector<Eigen::Vector2d>& b) {
  double sum = 0;
  for (size_t k = 0; k < a.size(); ++k) sum += (a[k] - b[k]).squaredNorm();
  return std::sqrt(sum / a.size());
}

TEST(Chessboard, SubPixelCornersInCanonicalOrderOverRandomPoses) {
  const core::Camera camera = TestCamera();
  const Board board{9, 6, 0.04};
  std::mt19937 rng(7);
  double sum_sq = 0;
  int n = 0, found = 0;
  for (int view = 0; view < 12; ++view) {
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    testing::RandomBoardPose(camera, board, 0.75, 50, &rng, &R, &t);
    // Every other view turned by 180 degrees about the board normal: the
    // detector must still number the corners from the dark square.
    if (view % 2) {
      const Eigen::Matrix3d flip =
          core::RotationFromAngleAxis(Eigen::Vector3d(0, 0, M_PI));
      const Eigen::Vector3d c = board.Centre();
      t = t + R * c - R * flip * c;
      R = R * flip;
    }
    testing::RenderOptions render;
    render.seed = view + 1;
    const cv::Mat image = RenderBoard(camera, R, t, board, render);
    const Detection d = DetectChessboard(image, board);
    if (!d.found) continue;
    ++found;
    const auto truth = ProjectCorners(camera, R, t, board);
    // Order: corner 0 must be the true corner 0, not one of the other three.
    EXPECT_LT((d.corners[0] - truth[0]).norm(), 1.0) << "view " << view;
    EXPECT_LT((d.corners.back() - truth.back()).norm(), 1.0) << "view " << view;
    for (size_t k = 0; k < truth.size(); ++k)
      sum_sq += (d.corners[k] - truth[k]).squaredNorm();
    n += static_cast<int>(truth.size());
  }
  EXPECT_GE(found, 11);
  const double rms = std::sqrt(sum_sq / n);
  RecordProperty("corner_rms_px", std::to_string(rms));
  // Measured 0.03-0.05 px with blur 0.6 px and noise 2 grey levels.
  EXPECT_LT(rms, 0.1);
}

TEST(Chessboard, RejectsPartialBoard) {
  const core::Camera camera = TestCamera();
  const Board board{9, 6, 0.04};
  // Board centre pushed to the right edge: some corners fall outside.
  const Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  const Eigen::Vector3d t = Eigen::Vector3d(0.35, 0.0, 0.7) - board.Centre();
  const cv::Mat image = RenderBoard(camera, R, t, board);
  const Detection d = DetectChessboard(image, board);
  EXPECT_FALSE(d.found);
  EXPECT_FALSE(d.reason.empty());
}

TEST(Chessboard, NoBoardInEmptyImage) {
  cv::Mat image(600, 800, CV_8U, cv::Scalar(120));
  cv::randn(image, 120, 10);
  const Detection d = DetectChessboard(image, Board{9, 6, 0.04});
  EXPECT_FALSE(d.found);
  EXPECT_EQ(d.reason, "no board");
}

TEST(Chessboard, WrongBoardSizeIsNotFound) {
  const core::Camera camera = TestCamera();
  const Board board{9, 6, 0.04};
  const Eigen::Vector3d t = Eigen::Vector3d(0, 0, 0.7) - board.Centre();
  const cv::Mat image = RenderBoard(camera, Eigen::Matrix3d::Identity(), t, board);
  EXPECT_TRUE(DetectChessboard(image, board).found);
  EXPECT_FALSE(DetectChessboard(image, Board{7, 5, 0.04}).found);
}

TEST(Chessboard, LowContrastIsAmbiguous) {
  const core::Camera camera = TestCamera();
  const Board board{9, 6, 0.04};
  const Eigen::Vector3d t = Eigen::Vector3d(0, 0, 0.7) - board.Centre();
  const cv::Mat image = RenderBoard(camera, Eigen::Matrix3d::Identity(), t, board);
  const Detection d = DetectChessboard(image, board);
  ASSERT_TRUE(d.found);
  // The same corners with a contrast threshold above the image's contrast.
  DetectorOptions strict;
  strict.min_contrast = 255;
  std::vector<Eigen::Vector2d> corners = d.corners;
  std::string reason;
  EXPECT_FALSE(CanonicalizeCorners(image, board, strict, &corners, &reason));
  EXPECT_EQ(reason, "ambiguous colour");
}

TEST(Chessboard, CanonicalOrderUndoesAnyOfTheFourOrders) {
  const core::Camera camera = TestCamera();
  const Board board{9, 6, 0.04};
  const Eigen::Matrix3d R = core::RotationFromAngleAxis(Eigen::Vector3d(0.3, -0.2, 0.4));
  const Eigen::Vector3d t = Eigen::Vector3d(0, 0, 0.8) - R * board.Centre();
  const cv::Mat image = RenderBoard(camera, R, t, board);
  const auto truth = ProjectCorners(camera, R, t, board);
  for (int order = 0; order < 4; ++order) {
    std::vector<Eigen::Vector2d> c = truth;
    if (order & 1) std::reverse(c.begin(), c.end());
    if (order & 2) {
      for (int j = 0; j < board.rows; ++j) {
        std::reverse(c.begin() + j * board.cols, c.begin() + (j + 1) * board.cols);
      }
    }
    std::string reason;
    ASSERT_TRUE(CanonicalizeCorners(image, board, DetectorOptions{}, &c, &reason))
        << reason;
    EXPECT_LT(RmsError(c, truth), 1e-9) << "order " << order;
  }
}

}  // namespace
}  // namespace studio4d::calib
