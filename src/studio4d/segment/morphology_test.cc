// Mask cleaning against the naive reference (reference.h) and on cases whose
// answer is known by construction.
#include "studio4d/segment/morphology.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/error.h"
#include "studio4d/segment/reference.h"

namespace studio4d::segment {
namespace {

TEST(Morphology, DiscKernels) {
  EXPECT_EQ(cv::countNonZero(DiscKernel(0)), 1);
  EXPECT_EQ(cv::countNonZero(DiscKernel(1)), 9);   // r^2 + r = 2: the 3x3 square
  EXPECT_EQ(cv::countNonZero(DiscKernel(2)), 21);  // 5x5 without its corners
  EXPECT_EQ(DiscKernel(2).at<uint8_t>(0, 0), 0);
  EXPECT_EQ(DiscKernel(2).at<uint8_t>(0, 1), 1);
}

TEST(Morphology, RandomMasksMatchTheReference) {
  cv::RNG rng(3);
  for (int trial = 0; trial < 4; ++trial) {
    // Blobs of all sizes, speckle, and holes, some touching the border.
    cv::Mat mask = cv::Mat::zeros(90, 130, CV_8U);
    for (int i = 0; i < 25; ++i) {
      cv::circle(mask, cv::Point(rng.uniform(-5, 135), rng.uniform(-5, 95)),
                 rng.uniform(1, 14), rng.uniform(0, 3) ? 255 : 0, cv::FILLED);
    }
    for (int i = 0; i < 300; ++i) {
      mask.at<uint8_t>(rng.uniform(0, 90), rng.uniform(0, 130)) ^= 255;
    }
    CleanOptions options;
    options.open_radius = trial % 3;
    options.close_radius = (trial + 1) % 3;
    options.min_blob_fraction = 0.004;  // 47 px
    options.max_hole_fraction = 0.003;
    cv::Mat fast = mask.clone();
    CleanMask(options, &fast);
    const cv::Mat ref = reference::Clean(mask, options);
    EXPECT_EQ(cv::countNonZero(fast != ref), 0) << "trial " << trial;
  }
}

TEST(Morphology, SmallBlobsGoSmallHolesFillBorderBackgroundStays) {
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8U);
  cv::rectangle(mask, cv::Rect(20, 20, 40, 40), 255, cv::FILLED);
  cv::rectangle(mask, cv::Rect(30, 30, 3, 3), 0, cv::FILLED);    // small hole: filled
  cv::rectangle(mask, cv::Rect(40, 40, 12, 12), 0, cv::FILLED);  // big hole: kept
  cv::rectangle(mask, cv::Rect(80, 80, 3, 3), 255, cv::FILLED);  // speck: removed
  cv::rectangle(mask, cv::Rect(0, 0, 100, 2), 255, cv::FILLED);  // border band: kept
  CleanOptions options;
  options.open_radius = 0;
  options.close_radius = 0;
  options.min_blob_fraction = 0.002;  // 20 px
  options.max_hole_fraction = 0.01;   // 100 px
  CleanMask(options, &mask);
  EXPECT_EQ(cv::countNonZero(mask(cv::Rect(30, 30, 3, 3))), 9);
  EXPECT_EQ(cv::countNonZero(mask(cv::Rect(40, 40, 12, 12))), 0);
  EXPECT_EQ(cv::countNonZero(mask(cv::Rect(80, 80, 3, 3))), 0);
  EXPECT_EQ(cv::countNonZero(mask(cv::Rect(0, 0, 100, 2))), 200);
  EXPECT_EQ(cv::countNonZero(mask), 200 + 40 * 40 - 144);
}

TEST(Morphology, EmptyAndFullMasksAreDefined) {
  CleanOptions options;
  cv::Mat empty = cv::Mat::zeros(50, 60, CV_8U);
  CleanMask(options, &empty);
  EXPECT_EQ(cv::countNonZero(empty), 0);
  cv::Mat full(50, 60, CV_8U, cv::Scalar(255));
  CleanMask(options, &full);
  EXPECT_EQ(cv::countNonZero(full), 50 * 60);
}

TEST(Morphology, OptionsCheckNamesTheField) {
  CleanOptions o;
  o.close_radius = -1;
  try {
    o.Check();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("close_radius"), std::string::npos);
  }
}

}  // namespace
}  // namespace studio4d::segment
