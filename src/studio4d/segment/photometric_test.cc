// Tests of the per-channel gain estimate and the compensation: a textured
// background seen with another exposure and white balance, highlights that
// clip, and an actor covering a fifth of the image.
#include "studio4d/segment/photometric.h"

#include <algorithm>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace studio4d::segment {
namespace {

cv::Mat Background() {
  cv::Mat b(240, 320, CV_8UC3);
  cv::theRNG().state = 5;
  cv::randu(b, cv::Scalar::all(30), cv::Scalar::all(200));
  b(cv::Rect(0, 0, 60, 60)).setTo(cv::Scalar(245, 248, 250));  // a white wall
  return b;
}

cv::Mat Expose(const cv::Mat& background, const cv::Vec3d& gains) {
  cv::Mat f(background.size(), CV_8UC3);
  for (int y = 0; y < f.rows; ++y) {
    for (int x = 0; x < f.cols; ++x) {
      for (int c = 0; c < 3; ++c) {
        f.at<cv::Vec3b>(y, x)[c] =
            cv::saturate_cast<uint8_t>(background.at<cv::Vec3b>(y, x)[c] * gains[c]);
      }
    }
  }
  return f;
}

TEST(Photometric, EstimatesTheGainsDespiteTheActorAndUndoesThem) {
  const cv::Mat background = Background();
  const cv::Vec3d truth(0.92, 1.2, 1.28);  // brighter, warmer
  cv::Mat frame = Expose(background, truth);
  const cv::Rect actor(150, 60, 110, 140);  // 20% of the image
  frame(actor).setTo(cv::Scalar(40, 90, 160));
  const ChannelGains gains = EstimateChannelGains(frame, background);
  EXPECT_GT(gains.samples, 5000);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(gains.bgr[c], truth[c], 0.01) << c;
  cv::Mat compensated;
  CompensateFrame(frame, background, gains, &compensated);
  cv::Mat diff;
  cv::absdiff(compensated, background, diff);
  diff(actor).setTo(cv::Scalar::all(0));
  double worst = 0;
  cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
  // Rounding twice (exposure, then compensation) costs at most a level or
  // two; the clipped white wall comes back as the background, not as 199.
  EXPECT_LE(worst, 2.0);
  EXPECT_EQ(compensated.at<cv::Vec3b>(10, 10), background.at<cv::Vec3b>(10, 10));
  // Without the clipping rule the wall would differ by ~50 levels.
  EXPECT_LT(frame.at<cv::Vec3b>(10, 10)[2] / gains.bgr[2], 200.0);
}

TEST(Photometric, OnlyCameraLikeGainsArePlausible) {
  EXPECT_TRUE(PlausibleCameraGains({{0.92, 1.2, 1.28}, 1000}));
  EXPECT_TRUE(PlausibleCameraGains({{0.8 * 0.94, 0.8, 0.8 * 1.06}, 1000}));
  // Someone in front of the lens, skin against a green room.
  EXPECT_FALSE(PlausibleCameraGains({{3.0, 0.94, 4.1}, 1000}));
  EXPECT_FALSE(PlausibleCameraGains({{0.3, 0.3, 0.3}, 1000}));  // lights off
}

TEST(Photometric, UnchangedFramesAndTooFewPixelsGiveUnitGains) {
  const cv::Mat background = Background();
  const ChannelGains same = EstimateChannelGains(background, background);
  for (double g : same.bgr) EXPECT_DOUBLE_EQ(g, 1.0);
  const cv::Mat black(240, 320, CV_8UC3, cv::Scalar::all(0));
  const ChannelGains none = EstimateChannelGains(black, background);
  EXPECT_EQ(none.samples, 0);
  for (double g : none.bgr) EXPECT_DOUBLE_EQ(g, 1.0);
}

TEST(Photometric, MedianOfRatiosIsNthElementsMedian) {
  std::mt19937 rng(7);
  std::normal_distribution<float> near_one(1.0f, 0.03f);
  std::uniform_real_distribution<float> anywhere(0.0f, 20.0f);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<float> values(1 + trial * 37);
    for (size_t i = 0; i < values.size(); ++i) {
      // Mostly a camera's gain, some foreground, some beyond the histogram.
      values[i] = i % 5 == 0 ? anywhere(rng) : near_one(rng);
      if (trial % 7 == 0) values[i] = 1.25f;  // all alike
    }
    std::vector<float> sorted = values;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    ASSERT_EQ(MedianOfRatios(values), sorted[sorted.size() / 2]) << "trial " << trial;
  }
}

}  // namespace
}  // namespace studio4d::segment
