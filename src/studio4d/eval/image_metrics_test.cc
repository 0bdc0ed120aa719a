// PSNR and SSIM against hand-computed values.
#include "studio4d/eval/image_metrics.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/error.h"

namespace studio4d::eval {
namespace {

TEST(ImageMetricsTest, PsnrOfAKnownError) {
  cv::Mat a(20, 20, CV_8UC3, cv::Scalar(100, 100, 100));
  cv::Mat b = a.clone();
  b(cv::Rect(0, 0, 10, 20))
      .setTo(cv::Scalar(110, 110, 110));  // half the pixels off by 10
  cv::Mat mask(20, 20, CV_8U, cv::Scalar(255));
  EXPECT_NEAR(MaskedPsnr(a, b, mask), 10 * std::log10(255.0 * 255.0 / 50.0), 1e-9);
  // Only the unchanged half: identical.
  mask(cv::Rect(0, 0, 10, 20)).setTo(0);
  EXPECT_TRUE(std::isinf(MaskedPsnr(a, b, mask)));
  EXPECT_THROW(MaskedPsnr(a, b, cv::Mat(20, 20, CV_8U, cv::Scalar(0))), InputError);
}

TEST(ImageMetricsTest, SsimIsOneForIdenticalImagesAndLowerForNoise) {
  cv::Mat a(64, 64, CV_8UC3);
  cv::randu(a, 0, 255);
  cv::GaussianBlur(a, a, cv::Size(5, 5), 2);
  cv::Mat mask(64, 64, CV_8U, cv::Scalar(255));
  EXPECT_NEAR(MaskedSsim(a, a, mask), 1.0, 1e-6);
  cv::Mat noise(64, 64, CV_8UC3), b;
  cv::randn(noise, 0, 20);
  cv::add(a, noise, b);
  const double s = MaskedSsim(a, b, mask);
  EXPECT_LT(s, 0.95);
  EXPECT_GT(s, 0.0);
}

}  // namespace
}  // namespace studio4d::eval
