// Tests of the camera model against OpenCV's calib3d on random cameras.
#include "studio4d/core/camera.h"

#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/rig.h"

namespace studio4d::core {
namespace {

Camera RandomCamera(std::mt19937& rng, bool with_skew = false) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Camera c;
  c.name = "random";
  c.width = 1624;
  c.height = 1236;
  // A wide-angle lens like the studio's: ~78 degrees across, strong barrel,
  // still monotone over the whole image (k2 > 0 keeps the fold outside).
  const double f = 1100 + 100 * u(rng);
  c.K << f * (1 + 0.01 * u(rng)), with_skew ? 5 * u(rng) : 0.0, 812 + 20 * u(rng), 0,
      f * (1 + 0.01 * u(rng)), 618 + 20 * u(rng), 0, 0, 1;
  c.dist = {-0.25 + 0.05 * u(rng), 0.1 + 0.02 * u(rng), 0.001 * u(rng), 0.001 * u(rng),
            0.002 * u(rng)};
  c.R = RotationFromAngleAxis(Eigen::Vector3d(u(rng), u(rng), u(rng)));
  c.t = Eigen::Vector3d(u(rng), u(rng), 3.0 + u(rng));
  return c;
}

// Points in front of the camera whose projections fall inside the image.
std::vector<Eigen::Vector3d> RandomVisiblePoints(const Camera& c, std::mt19937& rng,
                                                 int n) {
  std::uniform_real_distribution<double> u(-0.55, 0.55), depth(1.0, 6.0);
  std::vector<Eigen::Vector3d> points;
  while (static_cast<int>(points.size()) < n) {
    const Eigen::Vector3d in_cam(u(rng), u(rng) * 0.76, 1.0);
    const Eigen::Vector3d p_world = c.R.transpose() * (in_cam * depth(rng) - c.t);
    if (c.Sees(p_world)) points.push_back(p_world);
  }
  return points;
}

TEST(Camera, ProjectMatchesOpenCvProjectPoints) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const Camera c = RandomCamera(rng);
    const auto points = RandomVisiblePoints(c, rng, 200);
    std::vector<cv::Point3d> cv_points;
    for (const auto& p : points) cv_points.emplace_back(p.x(), p.y(), p.z());
    cv::Mat k, r;
    cv::eigen2cv(c.K, k);
    cv::eigen2cv(c.R, r);
    cv::Mat rvec;
    cv::Rodrigues(r, rvec);
    const cv::Mat tvec = (cv::Mat_<double>(3, 1) << c.t.x(), c.t.y(), c.t.z());
    const cv::Mat dist(1, 5, CV_64F, const_cast<double*>(c.dist.data()));
    std::vector<cv::Point2d> projected;
    cv::projectPoints(cv_points, rvec, tvec, k, dist, projected);
    for (size_t i = 0; i < points.size(); ++i) {
      Eigen::Vector2d pixel;
      ASSERT_TRUE(c.Project(points[i], &pixel));
      EXPECT_NEAR(pixel.x(), projected[i].x, 1e-6);
      EXPECT_NEAR(pixel.y(), projected[i].y, 1e-6);
    }
  }
}

TEST(Camera, UndistortMatchesOpenCvAndInvertsDistort) {
  std::mt19937 rng(2);
  for (int trial = 0; trial < 20; ++trial) {
    const Camera c = RandomCamera(rng);
    std::uniform_real_distribution<double> ux(0, c.width - 1), uy(0, c.height - 1);
    std::vector<cv::Point2d> pixels;
    for (int i = 0; i < 200; ++i) pixels.emplace_back(ux(rng), uy(rng));
    cv::Mat k;
    cv::eigen2cv(c.K, k);
    const cv::Mat dist(1, 5, CV_64F, const_cast<double*>(c.dist.data()));
    std::vector<cv::Point2d> undistorted;
    // OpenCV's default 5 fixed-point iterations are not converged for k1 near
    // -0.3 at the corners; ask it for a converged answer to compare with.
    cv::undistortPoints(
        pixels, undistorted, k, dist, cv::noArray(), cv::noArray(),
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 1000, 1e-15));
    for (size_t i = 0; i < pixels.size(); ++i) {
      const auto ours = c.PixelToUndistorted({pixels[i].x, pixels[i].y});
      ASSERT_TRUE(ours.has_value());
      // Compare in pixels: map both back through the focal length.
      EXPECT_NEAR(ours->x() * c.fx(), undistorted[i].x * c.fx(), 1e-6);
      EXPECT_NEAR(ours->y() * c.fy(), undistorted[i].y * c.fy(), 1e-6);
      // And the round trip reproduces the pixel.
      const Eigen::Vector2d back = c.NormalizedToPixel(c.Distort(*ours));
      EXPECT_NEAR(back.x(), pixels[i].x, 1e-6);
      EXPECT_NEAR(back.y(), pixels[i].y, 1e-6);
    }
  }
}

TEST(Camera, BackProjectedRayProjectsToThePixel) {
  std::mt19937 rng(3);
  const Camera c = RandomCamera(rng, /*with_skew=*/true);
  for (const Eigen::Vector2d& pixel :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(812, 618), Eigen::Vector2d(1623, 1235),
        Eigen::Vector2d(100, 1200)}) {
    const auto ray = c.BackProject(pixel);
    ASSERT_TRUE(ray.has_value());
    EXPECT_NEAR((ray->origin - c.CentreInWorld()).norm(), 0.0, 1e-12);
    Eigen::Vector2d reprojected;
    ASSERT_TRUE(c.Project(ray->origin + 2.5 * ray->direction, &reprojected));
    EXPECT_NEAR((reprojected - pixel).norm(), 0.0, 1e-6);
  }
}

TEST(Camera, UndistortReportsNonConvergenceInsteadOfAWrongAnswer) {
  Camera c;
  c.name = "fisheye-ish";
  c.width = 100;
  c.height = 100;
  c.K << 50, 0, 50, 0, 50, 50, 0, 0, 1;
  c.dist = {-0.6, 0, 0, 0, 0};
  // distort(r) = r (1 - 0.6 r^2) peaks at r = 0.745 with value 0.497: a distorted
  // radius of 0.8 has no preimage.
  EXPECT_FALSE(c.Undistort({0.8, 0.0}).has_value());
  const auto ok = c.Undistort({0.3, 0.0});
  ASSERT_TRUE(ok.has_value());
  EXPECT_NEAR(c.Distort(*ok).x(), 0.3, 1e-12);
}

TEST(Camera, ProjectRejectsPointsBehind) {
  Camera c;
  c.name = "c";
  c.width = c.height = 10;
  Eigen::Vector2d pixel(-7, -7);
  EXPECT_FALSE(c.Project({0, 0, -1}, &pixel));
  EXPECT_FALSE(c.Project({0, 0, 0}, &pixel));
  EXPECT_EQ(pixel, Eigen::Vector2d(-7, -7));
}

TEST(Camera, CheckNamesTheBadField) {
  Camera c;
  c.name = "bad";
  c.width = 10;
  c.height = 10;
  c.K(0, 0) = -1;
  try {
    c.Check();
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("focal"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("camera.cc"), std::string::npos) << e.what();
  }
  c.K(0, 0) = 1;
  c.R(0, 0) = -1;  // a reflection
  EXPECT_THROW(c.Check(), Error);
}

TEST(Camera, FrustumContainsWhatTheCameraSees) {
  std::mt19937 rng(4);
  for (int trial = 0; trial < 5; ++trial) {
    const Camera c = RandomCamera(rng);
    const Frustum frustum = ComputeFrustum(c, 0.5, 10.0);
    // Everything visible at a depth in range lies inside.
    for (const auto& p : RandomVisiblePoints(c, rng, 500)) {
      const double depth = c.CamFromWorld(p).z();
      if (depth > 0.5 && depth < 10.0) {
        EXPECT_TRUE(frustum.Contains(p));
      }
    }
    // Points well outside the field of view are rejected.
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d in_cam(3.0 + u(rng), u(rng), 2.0);  // ~70 deg off axis
      EXPECT_FALSE(frustum.Contains(c.R.transpose() * (in_cam - c.t)));
      EXPECT_FALSE(c.Sees(c.R.transpose() * (in_cam - c.t)));
    }
    // Behind the near plane and beyond the far plane.
    const Eigen::Vector3d near_point =
        c.R.transpose() * (Eigen::Vector3d(0, 0, 0.4) - c.t);
    const Eigen::Vector3d far_point = c.R.transpose() * (Eigen::Vector3d(0, 0, 11) - c.t);
    EXPECT_FALSE(frustum.Contains(near_point));
    EXPECT_FALSE(frustum.Contains(far_point));
  }
}

TEST(Camera, LookAtPutsTheTargetOnTheOpticalAxisWithUpUp) {
  const Eigen::Vector3d centre(2.5, 0, 2.3), target(0, 0, 1);
  Camera c;
  c.name = "look";
  c.width = 200;
  c.height = 100;
  c.K << 100, 0, 100, 0, 100, 50, 0, 0, 1;
  c.R = LookAtRotation(centre, target);
  c.t = -c.R * centre;
  c.Check();
  Eigen::Vector2d pixel, above;
  ASSERT_TRUE(c.Project(target, &pixel));
  EXPECT_NEAR((pixel - Eigen::Vector2d(100, 50)).norm(), 0, 1e-9);
  ASSERT_TRUE(c.Project(target + Eigen::Vector3d(0, 0, 0.1), &above));
  EXPECT_LT(above.y(), pixel.y());  // world up is image up
  // Straight down (the top camera) works too.
  const Eigen::Matrix3d down = LookAtRotation({0, 0, 3}, {0, 0, 0});
  EXPECT_NEAR(down.determinant(), 1.0, 1e-12);
  EXPECT_NEAR((down.row(2).transpose() - Eigen::Vector3d(0, 0, -1)).norm(), 0, 1e-12);
}

TEST(Camera, ProjectionMatrixDecompositionRoundTrips) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const Camera c = RandomCamera(rng, /*with_skew=*/true);
    const Eigen::Matrix<double, 3, 4> P = c.ProjectionMatrix() * (trial % 2 ? 3.7 : 0.01);
    const Camera d = CameraFromProjectionMatrix(P, c.width, c.height, "d");
    EXPECT_NEAR((d.K - c.K).norm(), 0, 1e-6);
    EXPECT_NEAR((d.R - c.R).norm(), 0, 1e-9);
    EXPECT_NEAR((d.t - c.t).norm(), 0, 1e-9);
    EXPECT_NO_THROW(d.Check());
  }
}

TEST(Camera, LeftHandedProjectionMatrixIsMirroredOnlyWhenAsked) {
  std::mt19937 rng(6);
  Camera c = RandomCamera(rng);
  c.dist = {0, 0, 0, 0, 0};
  Eigen::Matrix<double, 3, 4> P = c.ProjectionMatrix();
  P.col(0) = -P.col(0);  // a world with x mirrored: det(P[:, :3]) < 0
  EXPECT_THROW(CameraFromProjectionMatrix(P, c.width, c.height, "m"), InputError);
  const Camera m =
      CameraFromProjectionMatrix(P, c.width, c.height, "m", /*mirror_x=*/true);
  // Same pixels for X' = diag(-1,1,1) X.
  const Eigen::Vector3d x_world(0.1, 0.2, 0.3);
  const Eigen::Vector3d h = P * x_world.homogeneous();
  Eigen::Vector2d pixel;
  ASSERT_TRUE(m.Project(Eigen::Vector3d(-0.1, 0.2, 0.3), &pixel));
  EXPECT_GT(h.z(), 0);
  EXPECT_NEAR((pixel - h.hnormalized()).norm(), 0, 1e-8);
}

}  // namespace
}  // namespace studio4d::core
