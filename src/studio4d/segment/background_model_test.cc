// Background model: medians, noise estimate, refusal of bad frame sets.
#include "studio4d/segment/background_model.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "studio4d/core/test_util.h"

namespace studio4d::segment {
namespace {

cv::Mat Uniform(int rows, int cols, cv::Scalar bgr) {
  return cv::Mat(rows, cols, CV_8UC3, bgr);
}

TEST(BackgroundModel, MedianIgnoresAnOutlierFrame) {
  std::vector<cv::Mat> frames = {
      Uniform(4, 5, {10, 100, 20}), Uniform(4, 5, {12, 101, 21}),
      Uniform(4, 5, {255, 0, 255}), Uniform(4, 5, {11, 99, 22}),
      Uniform(4, 5, {13, 102, 19})};
  const BackgroundModel m = BackgroundModel::FromFrames(frames);
  EXPECT_EQ(m.num_frames(), 5);
  EXPECT_EQ(m.median().at<cv::Vec3b>(2, 3), cv::Vec3b(12, 100, 21));
  // Deviations of the largest channel: 2 1 255 1 2 -> median 2.
  EXPECT_FLOAT_EQ(m.noise().at<float>(0, 0), 1.4826f * 2);
}

TEST(BackgroundModel, EvenCountAveragesTheMiddlePair) {
  const BackgroundModel m =
      BackgroundModel::FromFrames({Uniform(2, 2, {10, 0, 0}), Uniform(2, 2, {13, 0, 0})});
  EXPECT_EQ(m.median().at<cv::Vec3b>(0, 0)[0], 12);  // (10 + 13 + 1) / 2
  EXPECT_EQ(cv::countNonZero(m.noise()), 0);         // N < 3: no spread estimate
}

TEST(BackgroundModel, BadFrameSetsAreInputErrors) {
  core::ExpectInputError([] { BackgroundModel::FromFrames({}); }, "no background frames");
  core::ExpectInputError(
      [] {
        BackgroundModel::FromFrames({Uniform(4, 4, {}), Uniform(4, 5, {})});
      },
      "background frame 1 is 5x4");
  core::ExpectInputError([] { BackgroundModel::FromFrames({cv::Mat()}); }, "empty");
  core::ExpectInputError(
      [] { BackgroundModel::FromFrames({cv::Mat(3, 3, CV_8UC1, cv::Scalar(0))}); },
      "not an 8-bit BGR");
}

TEST(BackgroundModel, FrameOfAnotherSizeIsAnInputError) {
  const BackgroundModel m = BackgroundModel::FromFrames({Uniform(4, 6, {})});
  core::ExpectInputError(
      [&] { CheckFrameMatchesBackground(Uniform(6, 4, {}), m, "frame 3"); },
      "frame 3 is 4x6 but the background of its camera is 6x4");
  EXPECT_NO_THROW(CheckFrameMatchesBackground(Uniform(4, 6, {}), m, "frame 3"));
}

}  // namespace
}  // namespace studio4d::segment
