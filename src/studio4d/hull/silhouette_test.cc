// Silhouette tests: the float point test agrees with the double camera model,
// the cell verdicts are conservative (checked by sampling points inside random
// cells), and the lens polynomial's fold cannot bring far points into view.
#include "studio4d/hull/silhouette.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace studio4d::hull {
namespace {

core::Camera TestCamera(double k1, double k2) {
  core::Camera cam;
  cam.name = "cam";
  cam.width = 320;
  cam.height = 240;
  cam.K << 210, 0, 159.5, 0, 210, 119.5, 0, 0, 1;
  cam.dist = {k1, k2, 0.001, -0.002, 0};
  const Eigen::Vector3d centre(2.0, 0.5, 1.2);
  cam.R = core::LookAtRotation(centre, Eigen::Vector3d(0, 0, 0.8));
  cam.t = -cam.R * centre;
  return cam;
}

cv::Mat BlobMask(int width, int height, uint32_t seed) {
  cv::Mat mask(height, width, CV_8UC1, cv::Scalar(0));
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> x(0, width - 1), y(0, height - 1), r(3, 40);
  for (int i = 0; i < 25; ++i)
    cv::circle(mask, {x(rng), y(rng)}, r(rng), cv::Scalar(255), -1);
  return mask;
}

TEST(SilhouetteTest, PointTestMatchesCameraModel) {
  const core::Camera cam = TestCamera(-0.15, 0.02);
  const cv::Mat mask = BlobMask(cam.width, cam.height, 3);
  CameraSilhouette s(cam);
  s.SetMask(mask);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> coord(-1.5, 1.5);
  int seen = 0, fg = 0;
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3d p(coord(rng), coord(rng), coord(rng) + 0.8);
    Eigen::Vector2d px;
    PointView expected = PointView::kUnseen;
    if (cam.Project(p, &px) && cam.InImage(px)) {
      const int ix = static_cast<int>(std::floor(px.x() + 0.5));
      const int iy = static_cast<int>(std::floor(px.y() + 0.5));
      // Skip points within float noise of a pixel boundary.
      if (std::abs(px.x() + 0.5 - std::round(px.x() + 0.5)) < 1e-3 ||
          std::abs(px.y() + 0.5 - std::round(px.y() + 0.5)) < 1e-3) {
        continue;
      }
      expected = mask.at<uint8_t>(iy, ix) > 127 ? PointView::kForeground
                                                : PointView::kBackground;
    }
    const PointView got = s.TestPoint(p.cast<float>());
    EXPECT_EQ(static_cast<int>(got), static_cast<int>(expected)) << p.transpose();
    seen += expected != PointView::kUnseen;
    fg += expected == PointView::kForeground;
  }
  EXPECT_GT(seen, 2000);
  EXPECT_GT(fg, 200);
}

// The vectorised lattice projection agrees with the scalar point test.
TEST(SilhouetteTest, LatticeMatchesPointTest) {
  const core::Camera cam = TestCamera(-0.2, 0.03);
  CameraSilhouette s(cam);
  s.SetMask(BlobMask(cam.width, cam.height, 8));
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> coord(-2.0f, 2.0f);
  int differing = 0, seen = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3f origin(coord(rng), coord(rng), coord(rng) + 0.8f);
    const float step = 0.05f;
    Lattice lattice;
    s.ProjectLattice(origin, step, 2, &lattice);
    for (int p = 0; p < 27; ++p) {
      const Eigen::Vector3f q =
          origin + step * Eigen::Vector3f(p % 3, (p / 3) % 3, p / 9);
      const PointView a = s.TestLatticePoint(lattice, p), b = s.TestPoint(q);
      differing += a != b;  // only at float ties on a pixel border
      seen += b != PointView::kUnseen;
    }
  }
  EXPECT_LE(differing, 2);
  EXPECT_GT(seen, 5000);
}

// The pixel codes of ProjectCorners() give the lattice point test's verdict,
// on both lattice sizes, also where points leave the image or the mask's
// foreground box.
TEST(SilhouetteTest, CornerCodesMatchTheLatticeTest) {
  const core::Camera cam = TestCamera(-0.2, 0.03);
  CameraSilhouette s(cam);
  s.SetMask(BlobMask(cam.width, cam.height, 8));
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> coord(-2.0f, 2.0f);
  for (int n : {2, 4}) {
    int seen = 0, fg = 0;
    for (int trial = 0; trial < 1000; ++trial) {
      const Eigen::Vector3f origin(coord(rng), coord(rng), coord(rng) + 0.8f);
      const float step = 0.05f;
      Lattice codes;
      s.ProjectCorners(origin, step, n, &codes);
      const int side = n + 1;
      for (int p = 0; p < side * side * side; ++p) {
        const PointView v = s.TestLatticePoint(codes, p);
        ASSERT_EQ(s.LatticeSeen(codes, p), v != PointView::kUnseen) << n << " " << p;
        if (v == PointView::kUnseen) continue;
        ASSERT_EQ(s.LatticeForeground(codes, p), v == PointView::kForeground)
            << n << " " << p;
        ++seen;
        fg += v == PointView::kForeground;
        // And the lattice is the one asked for.
        const Eigen::Vector3f q =
            origin +
            step * Eigen::Vector3f(p % side, (p / side) % side, p / (side * side));
        EXPECT_NEAR(codes.z[p], (cam.R.cast<float>() * q + cam.t.cast<float>()).z(),
                    1e-4f);
      }
    }
    EXPECT_GT(seen, 5000) << n;
    EXPECT_GT(fg, 200) << n;
  }
  // Without foreground every seen point is background.
  s.SetMask(cv::Mat(cam.height, cam.width, CV_8UC1, cv::Scalar(0)));
  Lattice codes;
  s.ProjectCorners(Eigen::Vector3f(-0.1f, -0.1f, 1.5f), 0.05f, 4, &codes);
  int seen = 0;
  for (int p = 0; p < 125; ++p) {
    seen += s.LatticeSeen(codes, p);
    EXPECT_EQ(s.LatticeForeground(codes, p), 0);
  }
  EXPECT_EQ(seen, 125);
}

// Every verdict must hold for every point of the cell.
TEST(SilhouetteTest, CellVerdictsAreConservative) {
  for (double k1 : {0.0, -0.25, 0.15}) {
    const core::Camera cam = TestCamera(k1, k1 < 0 ? 0.05 : 0.0);
    CameraSilhouette s(cam);
    const cv::Mat mask = BlobMask(cam.width, cam.height, 11);
    s.SetMask(mask);
    std::mt19937 rng(17);
    std::uniform_real_distribution<float> coord(-1.6f, 1.6f), unit(0.0f, 1.0f);
    std::uniform_int_distribution<int> size_exp(0, 6);
    std::array<int, 6> verdicts{};
    for (int trial = 0; trial < 3000; ++trial) {
      const Eigen::Vector3f origin(coord(rng), coord(rng), coord(rng) + 0.8f);
      const float size = 0.01f * static_cast<float>(1 << size_exp(rng));
      Lattice lattice;
      s.ProjectLattice(origin, size, 1, &lattice);
      const int corners[8] = {0, 1, 2, 3, 4, 5, 6, 7};
      const CellView verdict = s.TestCell(lattice, corners);
      ++verdicts[static_cast<int>(verdict)];
      if (verdict == CellView::kMixed) continue;
      for (int i = 0; i < 300; ++i) {
        const Eigen::Vector3f p =
            origin + size * Eigen::Vector3f(unit(rng), unit(rng), unit(rng));
        const PointView v = s.TestPoint(p);
        switch (verdict) {
          case CellView::kCarve:
            ASSERT_EQ(static_cast<int>(v), static_cast<int>(PointView::kBackground));
            break;
          case CellView::kKeepSeen:
            ASSERT_EQ(static_cast<int>(v), static_cast<int>(PointView::kForeground));
            break;
          case CellView::kUnseen:
            ASSERT_EQ(static_cast<int>(v), static_cast<int>(PointView::kUnseen));
            break;
          case CellView::kKeepPartial:
            ASSERT_NE(static_cast<int>(v), static_cast<int>(PointView::kBackground));
            break;
          case CellView::kCarvePartial:
            ASSERT_NE(static_cast<int>(v), static_cast<int>(PointView::kForeground));
            break;
          case CellView::kMixed:
            break;
        }
      }
    }
    // The test exercises every verdict.
    for (int v = 0; v < 4; ++v)
      EXPECT_GT(verdicts[v], 10) << "k1 " << k1 << " verdict " << v;
  }
}

// Every pixel of a decided cell's footprint agrees with the verdict: an
// exhaustive check of the packed rows and of the tile sums that let tall
// footprints skip the row scan (no lens, so the footprint is the rectangle
// around the projected corners).
TEST(SilhouetteTest, CellVerdictsHoldOverTheWholeFootprint) {
  const core::Camera cam = TestCamera(0.0, 0.0);
  for (uint32_t seed : {3u, 5u, 8u}) {
    CameraSilhouette s(cam);
    const cv::Mat mask = BlobMask(cam.width, cam.height, seed);
    s.SetMask(mask);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> coord(-1.2f, 1.2f);
    std::uniform_int_distribution<int> size_exp(0, 6);
    std::array<int, 6> verdicts{};
    for (int trial = 0; trial < 2000; ++trial) {
      const Eigen::Vector3f origin(coord(rng), coord(rng), coord(rng) + 0.8f);
      const float size = 0.005f * static_cast<float>(1 << size_exp(rng));
      Lattice lattice;
      s.ProjectLattice(origin, size, 1, &lattice);
      const int corners[8] = {0, 1, 2, 3, 4, 5, 6, 7};
      const CellView verdict = s.TestCell(lattice, corners);
      ++verdicts[static_cast<int>(verdict)];
      if (verdict != CellView::kCarve && verdict != CellView::kKeepSeen) continue;
      const float u0 = *std::min_element(lattice.u, lattice.u + 8);
      const float u1 = *std::max_element(lattice.u, lattice.u + 8);
      const float v0 = *std::min_element(lattice.v, lattice.v + 8);
      const float v1 = *std::max_element(lattice.v, lattice.v + 8);
      const int x0 = static_cast<int>(std::floor(u0 + 0.5f));
      const int x1 = static_cast<int>(std::floor(u1 + 0.5f));
      const int y0 = static_cast<int>(std::floor(v0 + 0.5f));
      const int y1 = static_cast<int>(std::floor(v1 + 0.5f));
      const uint8_t want = verdict == CellView::kKeepSeen ? 255 : 0;
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          ASSERT_EQ(mask.at<uint8_t>(y, x), want)
              << "seed " << seed << " trial " << trial << " pixel " << x << "," << y;
        }
      }
    }
    EXPECT_GT(verdicts[static_cast<int>(CellView::kCarve)], 50);
    EXPECT_GT(verdicts[static_cast<int>(CellView::kKeepSeen)], 20);
  }
}

TEST(SilhouetteTest, FarPointsDoNotFoldIntoTheImage) {
  core::Camera cam = TestCamera(-0.1, 0.0);
  cam.R = Eigen::Matrix3d::Identity();
  cam.t = Eigen::Vector3d::Zero();
  CameraSilhouette s(cam);
  s.SetMask(cv::Mat(cam.height, cam.width, CV_8UC1, cv::Scalar(255)));
  // Normalised radius 3.3: 1 - 0.1 * 3.3^2 < 0, the polynomial mirrors it back.
  const Eigen::Vector3d far(3.3, 0.0, 1.0);
  Eigen::Vector2d px;
  ASSERT_TRUE(cam.Project(far, &px));
  ASSERT_TRUE(cam.InImage(px)) << "the test needs a point the raw polynomial folds back";
  EXPECT_EQ(static_cast<int>(s.TestPoint(far.cast<float>())),
            static_cast<int>(PointView::kUnseen));
  EXPECT_EQ(static_cast<int>(s.TestPoint(Eigen::Vector3f(0.1f, 0.1f, 1.0f))),
            static_cast<int>(PointView::kForeground));
  EXPECT_EQ(static_cast<int>(s.TestPoint(Eigen::Vector3f(0.1f, 0.1f, -1.0f))),
            static_cast<int>(PointView::kUnseen));
}

}  // namespace
}  // namespace studio4d::hull
