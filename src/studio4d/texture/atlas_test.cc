// Shelf packing, texel coverage and padding of the texture atlas.
#include "studio4d/texture/atlas.h"

#include <random>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace studio4d::texture {
namespace {

TEST(AtlasTest, PackedRectanglesStayInsideAndNeverOverlap) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> side(1, 60);
  std::vector<cv::Size> sizes;
  for (int i = 0; i < 300; ++i) sizes.emplace_back(side(rng), side(rng));
  int height = 0;
  const std::vector<cv::Point> corners = PackShelves(sizes, 256, &height);
  cv::Mat used(height, 256, CV_8U, cv::Scalar(0));
  int64_t area = 0;
  for (size_t i = 0; i < sizes.size(); ++i) {
    const cv::Rect r(corners[i], sizes[i]);
    ASSERT_GE(r.x, 0);
    ASSERT_LE(r.x + r.width, 256);
    ASSERT_LE(r.y + r.height, height);
    EXPECT_EQ(cv::countNonZero(used(r)), 0) << "rectangle " << i << " overlaps";
    used(r).setTo(1);
    area += r.area();
  }
  // Shelves waste some space, but not most of it.
  EXPECT_GT(static_cast<double>(area) / (256.0 * height), 0.6);
}

TEST(AtlasTest, TexelsOfATriangleAreTheOnesWhoseCentreIsInside) {
  const Eigen::Vector2f corner[3] = {{1.0f, 1.0f}, {9.0f, 1.0f}, {1.0f, 9.0f}};
  cv::Mat hit(12, 12, CV_8U, cv::Scalar(0));
  ForEachTexel(corner, 12, 12, [&](int x, int y, const Eigen::Vector3f& bary) {
    hit.at<uint8_t>(y, x) = 1;
    EXPECT_NEAR(bary.sum(), 1.0f, 1e-5f);
    EXPECT_GE(bary.minCoeff(), -1e-5f);
  });
  for (int y = 0; y < 12; ++y) {
    for (int x = 0; x < 12; ++x) {
      const float cx = x + 0.5f, cy = y + 0.5f;
      const bool inside = cx >= 1 && cy >= 1 && cx + cy <= 10;
      const bool corner_texel =
          (x == 1 && y == 1) || (x == 9 && y == 1) || (x == 1 && y == 9);
      EXPECT_EQ(hit.at<uint8_t>(y, x) != 0, inside || corner_texel) << x << "," << y;
    }
  }
  // A triangle inside one texel still owns it.
  const Eigen::Vector2f tiny[3] = {{3.1f, 3.1f}, {3.3f, 3.1f}, {3.1f, 3.3f}};
  int count = 0;
  ForEachTexel(tiny, 12, 12, [&](int x, int y, const Eigen::Vector3f&) {
    EXPECT_EQ(x, 3);
    EXPECT_EQ(y, 3);
    ++count;
  });
  EXPECT_GT(count, 0);
}

TEST(AtlasTest, PaddingCopiesTheChartsBorderOutward) {
  cv::Mat atlas(20, 20, CV_8UC3, cv::Scalar(0, 255, 0));  // "background"
  cv::Mat covered(20, 20, CV_8U, cv::Scalar(0));
  atlas(cv::Rect(8, 8, 4, 4)).setTo(cv::Scalar(10, 20, 200));
  covered(cv::Rect(8, 8, 4, 4)).setTo(255);
  FillPadding(&atlas, &covered, cv::Rect(2, 2, 16, 16), 2);
  // Two rings around the chart take its colour, and so does the rest of the
  // rectangle (its mean); outside the rectangle nothing changes.
  EXPECT_EQ(atlas.at<cv::Vec3b>(6, 6), cv::Vec3b(10, 20, 200));
  EXPECT_EQ(atlas.at<cv::Vec3b>(13, 10), cv::Vec3b(10, 20, 200));
  EXPECT_EQ(atlas.at<cv::Vec3b>(2, 2), cv::Vec3b(10, 20, 200));
  EXPECT_EQ(atlas.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 255, 0));
  EXPECT_EQ(cv::countNonZero(covered(cv::Rect(6, 6, 8, 8))), 64);
}

}  // namespace
}  // namespace studio4d::texture
