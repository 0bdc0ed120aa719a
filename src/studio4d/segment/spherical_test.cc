// The fast spherical kernel against the double-precision reference
// (reference.h): every 8-bit colour, random images, painted scenes; and the
// behaviour the paper's method is chosen for (shadows, dark pixels).
#include "studio4d/segment/spherical.h"

#include <random>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "studio4d/core/error.h"
#include "studio4d/segment/reference.h"
#include "studio4d/segment/segmenter.h"
#include "studio4d/segment/test_scene.h"

namespace studio4d::segment {
namespace {

TEST(Spherical, EveryColourMatchesEquationOne) {
  // All 2^24 colours: the tables and the exact fallback never round
  // differently from the formula.
  int64_t mismatches = 0;
  for (int r = 0; r < 256; ++r) {
    for (int g = 0; g < 256; ++g) {
      for (int b = 0; b < 256; ++b) {
        const SphericalLevels fast = ToSphericalLevels(r, g, b);
        const reference::Levels ref = reference::SphericalOf(r, g, b);
        if (fast.rho != ref.rho || fast.theta != ref.theta || fast.phi != ref.phi) {
          if (++mismatches < 5) {
            ADD_FAILURE() << "RGB " << r << "," << g << "," << b << ": fast " << fast.rho
                          << "," << fast.theta << "," << fast.phi << " reference "
                          << ref.rho << "," << ref.theta << "," << ref.phi;
          }
        }
      }
    }
  }
  EXPECT_EQ(mismatches, 0);
}

TEST(Spherical, EveryColourThroughTheRowKernel) {
  // All 2^24 colours as one 4096x4096 image through ToSpherical, whose row
  // kernel computes the angles in float and settles those near a rounding
  // edge from the tables: the same levels as the scalar path, which the
  // test above holds to the formula.
  cv::Mat image(4096, 4096, CV_8UC3);
  for (int y = 0; y < 4096; ++y) {
    cv::Vec3b* row = image.ptr<cv::Vec3b>(y);
    for (int x = 0; x < 4096; ++x) {
      const int colour = y * 4096 + x;
      row[x] = cv::Vec3b(colour & 255, (colour >> 8) & 255, colour >> 16);
    }
  }
  SphericalPlanes planes;
  ToSpherical(image, &planes);
  int64_t mismatches = 0;
  for (int y = 0; y < 4096; ++y) {
    const cv::Vec3b* row = image.ptr<cv::Vec3b>(y);
    for (int x = 0; x < 4096; ++x) {
      const cv::Vec3b bgr = row[x];
      const SphericalLevels levels = ToSphericalLevels(bgr[2], bgr[1], bgr[0]);
      const uint16_t rho = planes.rho.at<uint16_t>(y, x),
                     theta = planes.theta.at<uint16_t>(y, x),
                     phi = planes.phi.at<uint16_t>(y, x);
      if (rho != levels.rho || theta != levels.theta || phi != levels.phi) {
        if (++mismatches < 5) {
          ADD_FAILURE() << "BGR " << int(bgr[0]) << "," << int(bgr[1]) << ","
                        << int(bgr[2]) << ": row kernel " << rho << "," << theta << ","
                        << phi << ", scalar " << levels.rho << "," << levels.theta << ","
                        << levels.phi;
        }
      }
    }
  }
  EXPECT_EQ(mismatches, 0);
}

TEST(Spherical, LevelsSpanTheNormalisedRange) {
  EXPECT_EQ(ToSphericalLevels(255, 255, 255).rho, kSphericalLevels);
  EXPECT_EQ(ToSphericalLevels(0, 0, 0).rho, 0);
  EXPECT_EQ(ToSphericalLevels(0, 200, 0).theta, kSphericalLevels);  // pure green: pi/2
  EXPECT_EQ(ToSphericalLevels(200, 0, 0).theta, 0);
  EXPECT_EQ(ToSphericalLevels(0, 0, 200).phi, 0);  // pure blue
  EXPECT_EQ(ToSphericalLevels(90, 40, 0).phi, kSphericalLevels);
  // Scaling a colour keeps its angles (the point of the representation).
  const SphericalLevels a = ToSphericalLevels(60, 180, 40),
                        b = ToSphericalLevels(30, 90, 20);
  EXPECT_EQ(a.theta, b.theta);
  EXPECT_EQ(a.phi, b.phi);
  EXPECT_GT(a.rho, b.rho);
}

cv::Mat RandomImage(cv::Size size, uint32_t seed) {
  cv::Mat m(size, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

void ExpectSameAsReference(const cv::Mat& frame, const cv::Mat& background,
                           const SphericalOptions& options, const CleanOptions& clean) {
  SphericalPlanes f;
  ToSpherical(frame, &f);
  const SphericalBackground b = MakeSphericalBackground(background);
  cv::Mat diff;
  SphericalDifference(f, b, options, &diff);
  cv::Mat fused;  // steps 1 and 2 in one pass: the same image
  std::vector<uint32_t> histogram;
  SphericalDifference(frame, b, options, &fused, &histogram);
  ASSERT_EQ(cv::countNonZero(fused != diff), 0);
  const cv::Mat ref_diff = reference::Difference(frame, background, options);
  cv::Mat diff32;
  diff.convertTo(diff32, CV_32S);
  ASSERT_EQ(cv::countNonZero(diff32 != ref_diff), 0);

  const RobustThreshold fast = ComputeRobustThreshold(diff, options);
  const RobustThreshold from_histogram = RobustThresholdFromHistogram(histogram, options);
  EXPECT_EQ(from_histogram.threshold, fast.threshold);
  RobustThreshold ref;
  const cv::Mat ref_mask =
      reference::SegmentSpherical(frame, background, options, clean, &ref);
  EXPECT_EQ(fast.median, ref.median);
  EXPECT_EQ(fast.scale, ref.scale);
  EXPECT_EQ(fast.positives, ref.positives);
  EXPECT_EQ(fast.threshold, ref.threshold);
  EXPECT_EQ(fast.fallback, ref.fallback);

  cv::Mat mask;
  ThresholdDifference(diff, fast.threshold, &mask);
  CleanMask(clean, &mask);
  EXPECT_EQ(cv::countNonZero(mask != ref_mask), 0);
}

TEST(Spherical, RandomImagesMatchTheReference) {
  SphericalOptions options;
  CleanOptions clean;
  clean.min_blob_fraction = 2e-3;
  clean.max_hole_fraction = 2e-3;
  for (uint32_t seed = 1; seed <= 3; ++seed) {
    const cv::Mat background = RandomImage({97, 61}, seed);
    // Half the frame a noisy copy of the background, half unrelated.
    cv::Mat frame = RandomImage({97, 61}, seed + 100);
    cv::Mat noise(frame.size(), CV_16SC3);
    cv::randn(noise, 0, 3);
    cv::Mat near;
    background.convertTo(near, CV_16SC3);
    near += noise;
    near.convertTo(near, CV_8UC3);
    near(cv::Rect(0, 0, 97, 40)).copyTo(frame(cv::Rect(0, 0, 97, 40)));
    ExpectSameAsReference(frame, background, options, clean);
  }
}

TEST(Spherical, PaintedScenesMatchTheReferenceForSeveralOptions) {
  testing::SceneOptions so;
  so.width = 160;
  so.height = 120;
  const testing::Scene scene = testing::MakeScene(so);
  const cv::Mat background = scene.background[0];
  SphericalOptions a;
  SphericalOptions b;
  b.rho_weight = 0.6;
  b.theta_weight = 1.3;
  b.phi_weight = 0.5;
  b.dark_rho = 0.0;
  b.k = 3.5;
  b.rho_relative_to_background = false;
  SphericalOptions c;
  c.max_background_median = 0.5;  // falls back: the absolute threshold
  for (const SphericalOptions& options : {a, b, c}) {
    ExpectSameAsReference(scene.frame, background, options, CleanOptions{});
  }
}

TEST(Spherical, ShadowIsBackgroundAndFigureIsForeground) {
  const testing::Scene scene = testing::MakeScene({});
  SegmentOptions options;
  auto segmenter = MakeSegmenter(scene.background, options);
  const cv::Mat mask = segmenter->Segment(scene.frame);
  // The shadow lies right of the feet, outside the truth: no foreground there.
  cv::Mat false_positive = mask & ~scene.truth;
  EXPECT_LT(cv::countNonZero(false_positive), 0.01 * cv::countNonZero(scene.truth));
  cv::Mat missed = scene.truth & ~mask;
  EXPECT_LT(cv::countNonZero(missed), 0.03 * cv::countNonZero(scene.truth));
}

TEST(Spherical, DarkPixelsAreComparedByBrightnessOnly) {
  // Background: near-black with a random hue; frame: another random hue,
  // just as dark. The angles differ wildly, the colours do not.
  cv::Mat background(64, 64, CV_8UC3), frame(64, 64, CV_8UC3);
  cv::RNG rng(5);
  rng.fill(background, cv::RNG::UNIFORM, 0, 4);
  rng.fill(frame, cv::RNG::UNIFORM, 0, 4);
  // A black object on a mid-grey-green patch must still be found (through rho).
  background(cv::Rect(0, 0, 64, 32)).setTo(cv::Scalar(60, 140, 60));
  frame(cv::Rect(0, 0, 64, 32)).setTo(cv::Scalar(60, 140, 60));
  frame(cv::Rect(10, 5, 20, 20)).setTo(cv::Scalar(3, 2, 1));
  SphericalOptions options;
  SphericalPlanes f;
  ToSpherical(frame, &f);
  const SphericalBackground b = MakeSphericalBackground(background);
  cv::Mat diff, mask;
  SphericalDifference(f, b, options, &diff);
  const RobustThreshold t = ComputeRobustThreshold(diff, options);
  ThresholdDifference(diff, t.threshold, &mask);
  EXPECT_EQ(cv::countNonZero(mask(cv::Rect(0, 32, 64, 32))), 0);
  EXPECT_EQ(cv::countNonZero(mask(cv::Rect(10, 5, 20, 20))), 400);
  // Without the dark-pixel handling the noise-level hues flood the dark half.
  options.dark_rho = 0;
  SphericalDifference(f, b, options, &diff);
  const RobustThreshold u = ComputeRobustThreshold(diff, options);
  ThresholdDifference(diff, u.threshold, &mask);
  EXPECT_GT(cv::countNonZero(mask(cv::Rect(0, 32, 64, 32))), 200);
}

TEST(Spherical, OptionsCheckNamesTheField) {
  SphericalOptions o;
  o.k = -1;
  try {
    o.Check();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("k must be"), std::string::npos);
  }
  SphericalOptions w;
  w.rho_weight = w.theta_weight = w.phi_weight = 0;
  EXPECT_THROW(w.Check(), Error);
}

}  // namespace
}  // namespace studio4d::segment
