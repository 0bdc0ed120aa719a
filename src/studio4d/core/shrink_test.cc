// Block-mean shrinking: each pixel the rounded mean of its block, parts made
// alone equal to the whole, and OpenCV's area resize to within its rounding.
#include "studio4d/core/shrink.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/error.h"

namespace studio4d::core {
namespace {

cv::Mat Noise(int rows, int cols, int type, uint64_t seed) {
  cv::Mat image(rows, cols, type);
  cv::RNG rng(seed);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  return image;
}

TEST(Shrink, EachPixelIsItsBlocksRoundedMean) {
  for (int factor : {2, 3}) {
    for (int type : {CV_8UC1, CV_8UC3, CV_8UC4}) {
      SCOPED_TRACE(::testing::Message() << "factor " << factor << " type " << type);
      const cv::Mat image = Noise(6 * factor, 10 * factor, type, 7);
      const cv::Mat shrunk = ShrinkByBlocks(image, factor);
      ASSERT_EQ(shrunk.size(), cv::Size(10, 6));
      ASSERT_EQ(shrunk.type(), type);
      const int cn = image.channels(), area = factor * factor;
      for (int y = 0; y < shrunk.rows; ++y) {
        for (int x = 0; x < shrunk.cols; ++x) {
          for (int c = 0; c < cn; ++c) {
            int sum = 0;
            for (int dy = 0; dy < factor; ++dy) {
              for (int dx = 0; dx < factor; ++dx)
                sum += image.ptr<uint8_t>(factor * y + dy)[cn * (factor * x + dx) + c];
            }
            // Halves round up: 2 * sum / area rounded down, plus one, halved.
            const int expected = (2 * sum + area) / (2 * area);
            ASSERT_EQ(shrunk.ptr<uint8_t>(y)[cn * x + c], expected)
                << "at " << x << "," << y << " channel " << c;
          }
        }
      }
    }
  }
}

TEST(Shrink, APartMadeAloneIsThatPartOfTheWhole) {
  const cv::Mat image = Noise(1236, 1624, CV_8UC3, 3);
  const cv::Mat whole = ShrinkByBlocks(image, 2);
  // Odd offsets and widths, a single row, the last column.
  cv::Mat parts(whole.size(), whole.type(), cv::Scalar::all(17));
  const cv::Rect rects[] = {
      {101, 37, 333, 211}, {0, 404, whole.cols, 1}, {811, 0, 1, 618}};
  cv::Mat made = cv::Mat::zeros(whole.size(), CV_8UC1);
  for (const cv::Rect& r : rects) {
    ShrinkByBlocks(image, 2, r, &parts);
    made(r).setTo(255);
  }
  for (const cv::Rect& r : rects)
    EXPECT_EQ(cv::norm(parts(r), whole(r), cv::NORM_INF), 0);
  // Nothing else was written.
  cv::Mat untouched;
  cv::compare(made, 0, untouched, cv::CMP_EQ);
  cv::Mat other;
  parts.copyTo(other);
  EXPECT_EQ(cv::norm(other, cv::Mat(whole.size(), whole.type(), cv::Scalar::all(17)),
                     cv::NORM_INF, untouched),
            0);
}

TEST(Shrink, HalvesAsOpenCvsAreaResizeDoes) {
  // Large grey parts are OpenCV's, colour parts and rows are ours: the two
  // must agree to the bit, at the studio's size and at widths whose vector
  // loops leave tails.
  for (const cv::Size half : {cv::Size(812, 618), cv::Size(401, 37), cv::Size(7, 9)}) {
    SCOPED_TRACE(::testing::Message() << half.width << "x" << half.height);
    for (int type : {CV_8UC1, CV_8UC3}) {
      const cv::Mat image = Noise(2 * half.height, 2 * half.width, type, 5);
      cv::Mat theirs;
      cv::resize(image, theirs, half, 0, 0, cv::INTER_AREA);
      cv::Mat rows(half, type);
      for (int y = 0; y < half.height; ++y)
        ShrinkByBlocks(image, 2, cv::Rect(0, y, half.width, 1), &rows);
      EXPECT_EQ(cv::norm(rows, theirs, cv::NORM_INF), 0);
      EXPECT_EQ(cv::norm(ShrinkByBlocks(image, 2), theirs, cv::NORM_INF), 0);
    }
  }
}

TEST(Shrink, EveryStepThRowIsMadeAndNothingElse) {
  for (int type : {CV_8UC1, CV_8UC3}) {
    SCOPED_TRACE(::testing::Message() << "type " << type);
    const cv::Mat image = Noise(1236, 1624, type, 11);
    const cv::Mat whole = ShrinkByBlocks(image, 2);
    for (const int step : {1, 2, 15}) {
      SCOPED_TRACE(::testing::Message() << "step " << step);
      cv::Mat parts(whole.size(), whole.type(), cv::Scalar::all(17));
      const cv::Rect rect(3, 7, whole.cols - 5, 400);
      ShrinkByBlocks(image, 2, rect, &parts, step);
      for (int y = 0; y < whole.rows; ++y) {
        const bool made = y >= rect.y && y < rect.br().y && (y - rect.y) % step == 0;
        const cv::Rect row(rect.x, y, rect.width, 1);
        if (made) {
          ASSERT_EQ(cv::norm(parts(row), whole(row), cv::NORM_INF), 0) << "row " << y;
        } else {
          const cv::Mat untouched(1, whole.cols, whole.type(), cv::Scalar::all(17));
          ASSERT_EQ(cv::norm(parts.row(y), untouched, cv::NORM_INF), 0)
              << "row " << y << " was written";
        }
      }
    }
  }
}

TEST(Shrink, EachRggbQuadIsOnePixel) {
  // Widths whose vector loops leave tails, and the studio's half size.
  for (const cv::Size half : {cv::Size(812, 618), cv::Size(37, 5), cv::Size(1, 1)}) {
    SCOPED_TRACE(::testing::Message() << half.width << "x" << half.height);
    const cv::Mat mosaic = Noise(2 * half.height, 2 * half.width, CV_8UC1, 13);
    const cv::Mat bgr = HalveRggb(mosaic);
    ASSERT_EQ(bgr.size(), half);
    ASSERT_EQ(bgr.type(), CV_8UC3);
    for (int y = 0; y < half.height; ++y) {
      const uint8_t* r0 = mosaic.ptr<uint8_t>(2 * y);
      const uint8_t* r1 = mosaic.ptr<uint8_t>(2 * y + 1);
      for (int x = 0; x < half.width; ++x) {
        const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
        ASSERT_EQ(p[0], r1[2 * x + 1]) << "B at " << x << "," << y;
        ASSERT_EQ(p[1], (r0[2 * x + 1] + r1[2 * x] + 1) / 2) << "G at " << x << "," << y;
        ASSERT_EQ(p[2], r0[2 * x]) << "R at " << x << "," << y;
      }
    }
  }
}

TEST(Shrink, AnRggbPartIsThatPartOfTheWholeAndNothingElseIsWritten) {
  const cv::Mat mosaic = Noise(1236, 1624, CV_8UC1, 17);
  const cv::Mat whole = HalveRggb(mosaic);
  for (const int step : {1, 15}) {
    SCOPED_TRACE(::testing::Message() << "step " << step);
    cv::Mat parts(whole.size(), CV_8UC3, cv::Scalar::all(17));
    const cv::Rect rect(101, 37, 333, 211);
    HalveRggb(mosaic, rect, &parts, step);
    for (int y = 0; y < whole.rows; ++y) {
      const bool made = y >= rect.y && y < rect.br().y && (y - rect.y) % step == 0;
      cv::Mat expected = cv::Mat(1, whole.cols, CV_8UC3, cv::Scalar::all(17));
      if (made)
        whole.row(y)(cv::Rect(rect.x, 0, rect.width, 1))
            .copyTo(expected(cv::Rect(rect.x, 0, rect.width, 1)));
      ASSERT_EQ(cv::norm(parts.row(y), expected, cv::NORM_INF), 0) << "row " << y;
    }
  }
}

TEST(Shrink, RggbQuadsTakeTheWhiteBalancesGainsRoundedAndSaturated) {
  const cv::Mat mosaic = Noise(40, 74, CV_8UC1, 19);
  cv::Mat plain = HalveRggb(mosaic), gained(plain.size(), CV_8UC3);
  const cv::Vec3f gains(1.5f, 1.0f, 0.75f);  // B, G, R
  HalveRggb(mosaic, cv::Rect(0, 0, plain.cols, plain.rows), &gained, 1, gains);
  int saturated = 0;
  for (int y = 0; y < plain.rows; ++y) {
    for (int x = 0; x < plain.cols; ++x) {
      for (int c = 0; c < 3; ++c) {
        const double v = plain.at<cv::Vec3b>(y, x)[c] * static_cast<double>(gains[c]);
        const int expected = std::min(255, static_cast<int>(std::floor(v + 0.5)));
        saturated += v > 255;
        ASSERT_EQ(gained.at<cv::Vec3b>(y, x)[c], expected)
            << "at " << x << "," << y << " channel " << c;
      }
    }
  }
  EXPECT_GT(saturated, 0);  // the noise reaches 255 / 1.5
}

TEST(Shrink, RefusesMosaicsThatAreNotWholeQuads) {
  EXPECT_THROW(HalveRggb(cv::Mat(11, 10, CV_8UC1, cv::Scalar(0))), CheckError);
  EXPECT_THROW(HalveRggb(cv::Mat(10, 10, CV_8UC3, cv::Scalar(0))), CheckError);
}

TEST(Shrink, RefusesImagesThatAreNotWholeBlocks) {
  const cv::Mat image(11, 10, CV_8UC1, cv::Scalar(0));
  EXPECT_FALSE(ShrinksByBlocks(image.size(), 2));
  EXPECT_TRUE(ShrinksByBlocks(image.size(), 1));
  EXPECT_THROW(ShrinkByBlocks(image, 2), CheckError);
  EXPECT_EQ(ShrinkByBlocks(image, 1).data, image.data);
}

}  // namespace
}  // namespace studio4d::core
