// Test and benchmark helpers of calib (header-only, not part of the library):
// a chessboard renderer with exact corner truth, and random rigs of cameras
// looking at boards. The renderer inverse-maps every sub-sample of a pixel
// through the camera model (distortion included) onto the board plane, so the
// true corner positions are the model's projections, which is what Zhang 2000
// and the bundle adjustment assume.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include <fmt/format.h>
#include <Eigen/Dense>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/calib/bundle.h"
#include "studio4d/calib/chessboard.h"
#include "studio4d/core/camera.h"

namespace studio4d::calib::testing {

struct RenderOptions {
  int supersample = 4;       // sub-samples per pixel along each axis
  double blur_sigma = 0.6;   // optics, pixels (0 = none)
  double noise_sigma = 2.0;  // grey levels
  int dark = 30, light = 220, background = 120;
  double margin_squares = 0.8;  // white border around the outer squares
  unsigned seed = 1;
};

// Renders `board` seen by `camera` (its own pose ignored) with board pose
// cam_from_board = (R, t). Square (0, 0) (corners 0, 1, cols, cols + 1) is dark.
inline cv::Mat RenderBoard(const core::Camera& camera, const Eigen::Matrix3d& R,
                           const Eigen::Vector3d& t, const Board& board,
                           const RenderOptions& options = {}) {
  cv::Mat image(camera.height, camera.width, CV_32F, cv::Scalar(options.background));
  const double s = board.square;
  const double x_lo = -(1 + options.margin_squares) * s,
               x_hi = (board.cols + options.margin_squares) * s;
  const double y_lo = -(1 + options.margin_squares) * s,
               y_hi = (board.rows + options.margin_squares) * s;
  // Bounding box of the board in the image (from its outline, densely sampled).
  double u0 = camera.width, u1 = -1, v0 = camera.height, v1 = -1;
  for (int e = 0; e <= 200; ++e) {
    const double a = e / 200.0;
    const Eigen::Vector3d outline[4] = {{x_lo + a * (x_hi - x_lo), y_lo, 0},
                                        {x_lo + a * (x_hi - x_lo), y_hi, 0},
                                        {x_lo, y_lo + a * (y_hi - y_lo), 0},
                                        {x_hi, y_lo + a * (y_hi - y_lo), 0}};
    for (const auto& p : outline) {
      Eigen::Vector2d px;
      if (!camera.ProjectFromCam(R * p + t, &px)) continue;
      u0 = std::min(u0, px.x()), u1 = std::max(u1, px.x());
      v0 = std::min(v0, px.y()), v1 = std::max(v1, px.y());
    }
  }
  const int ui0 = std::max(0, static_cast<int>(u0) - 2),
            ui1 = std::min(camera.width - 1, static_cast<int>(u1) + 2);
  const int vi0 = std::max(0, static_cast<int>(v0) - 2),
            vi1 = std::min(camera.height - 1, static_cast<int>(v1) + 2);
  const int ss = options.supersample;
  Eigen::Matrix3d A;
  A.col(0) = R.col(0);
  A.col(1) = R.col(1);
  for (int v = vi0; v <= vi1; ++v) {
    float* row = image.ptr<float>(v);
    for (int u = ui0; u <= ui1; ++u) {
      double acc = 0;
      for (int sy = 0; sy < ss; ++sy) {
        for (int sx = 0; sx < ss; ++sx) {
          const Eigen::Vector2d px(u - 0.5 + (sx + 0.5) / ss, v - 0.5 + (sy + 0.5) / ss);
          const auto n = camera.PixelToUndistorted(px);
          double value = options.background;
          if (n) {
            A.col(2) = -Eigen::Vector3d(n->x(), n->y(), 1.0);
            const Eigen::Vector3d sol = A.partialPivLu().solve(-t);
            if (sol.z() > 0) {
              const double X = sol.x(), Y = sol.y();
              if (X >= x_lo && X < x_hi && Y >= y_lo && Y < y_hi) {
                const int i = static_cast<int>(std::floor(X / s));
                const int j = static_cast<int>(std::floor(Y / s));
                const bool inside =
                    i >= -1 && i < board.cols && j >= -1 && j < board.rows;
                value =
                    inside && ((i + j) % 2 + 2) % 2 == 0 ? options.dark : options.light;
              }
            }
          }
          acc += value;
        }
      }
      row[u] = static_cast<float>(acc / (ss * ss));
    }
  }
  if (options.blur_sigma > 0)
    cv::GaussianBlur(image, image, cv::Size(0, 0), options.blur_sigma);
  if (options.noise_sigma > 0) {
    std::mt19937 rng(options.seed);
    std::normal_distribution<float> noise(0.0f, static_cast<float>(options.noise_sigma));
    for (int v = 0; v < image.rows; ++v) {
      float* row = image.ptr<float>(v);
      for (int u = 0; u < image.cols; ++u) row[u] += noise(rng);
    }
  }
  cv::Mat out;
  image.convertTo(out, CV_8U);
  return out;
}

// True projections of the board corners, canonical order.
inline std::vector<Eigen::Vector2d> ProjectCorners(const core::Camera& camera,
                                                   const Eigen::Matrix3d& R,
                                                   const Eigen::Vector3d& t,
                                                   const Board& board) {
  std::vector<Eigen::Vector2d> out(board.num_corners());
  for (int k = 0; k < board.num_corners(); ++k) {
    camera.ProjectFromCam(R * board.Corner(k) + t, &out[k]);
  }
  return out;
}

// A wide-angle-ish test camera.
inline core::Camera TestCamera(int width = 800, int height = 600, double f = 620) {
  core::Camera c;
  c.name = "test";
  c.width = width;
  c.height = height;
  c.K << f, 0, width / 2.0 + 7.3, 0, f * 1.002, height / 2.0 - 5.1, 0, 0, 1;
  c.dist = {-0.21, 0.06, 0.0007, -0.0005, -0.006};
  return c;
}

// A random board pose in front of the camera: centre at `distance` along a
// direction within `spread` of the axis, tilted by up to `max_tilt_deg`.
inline void RandomBoardPose(const core::Camera& camera, const Board& board,
                            double distance, double max_tilt_deg, std::mt19937* rng,
                            Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const Eigen::Vector3d axis(uni(*rng), uni(*rng), 0.3 * uni(*rng));
    const double tilt = max_tilt_deg * M_PI / 180.0 * std::abs(uni(*rng));
    const double roll = M_PI * uni(*rng) * 0.25;
    *R = core::RotationFromAngleAxis(axis.normalized() * tilt) *
         core::RotationFromAngleAxis(Eigen::Vector3d(0, 0, roll));
    const Eigen::Vector3d centre(0.35 * distance * uni(*rng), 0.25 * distance * uni(*rng),
                                 distance * (1.0 + 0.2 * uni(*rng)));
    *t = centre - *R * board.Centre();
    bool all_in = true;
    for (int k = 0; k < board.num_corners() && all_in; ++k) {
      Eigen::Vector2d px;
      all_in = camera.ProjectFromCam(*R * board.Corner(k) + *t, &px) && px.x() > 30 &&
               px.y() > 30 && px.x() < camera.width - 31 && px.y() < camera.height - 31;
    }
    if (all_in) return;
  }
}

}  // namespace studio4d::calib::testing

namespace studio4d::calib::testing {

// A studio-like rig: `ring` cameras on a circle of radius 2.5 m at 2 m height
// looking at (0, 0, 1), plus one on top at 3.5 m looking down (if `top`).
inline std::vector<core::Camera> StudioRig(int ring, bool top, int width, int height,
                                           double f, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-1.0, 1.0);
  std::vector<core::Camera> cams;
  const int n = ring + (top ? 1 : 0);
  for (int i = 0; i < n; ++i) {
    core::Camera c;
    c.name = fmt::format("cam{:02d}", i);
    c.width = width;
    c.height = height;
    const double fi = f * (1.0 + 0.03 * jitter(rng));
    c.K << fi, 0, width / 2.0 + 6 * jitter(rng), 0, fi * (1 + 0.001 * jitter(rng)),
        height / 2.0 + 6 * jitter(rng), 0, 0, 1;
    c.dist = {-0.22 + 0.02 * jitter(rng), 0.07 + 0.01 * jitter(rng), 0.0005 * jitter(rng),
              0.0005 * jitter(rng), -0.008};
    Eigen::Vector3d centre, target(0, 0, 1.0);
    if (i < ring) {
      const double a = 2 * M_PI * i / ring;
      centre =
          Eigen::Vector3d(2.5 * std::cos(a), 2.5 * std::sin(a), 2.0 + 0.05 * jitter(rng));
    } else {
      centre = Eigen::Vector3d(0.02, -0.03, 3.5);
      target = Eigen::Vector3d(0, 0, 0);
    }
    c.R = core::LookAtRotation(
        centre, target, i < ring ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitY());
    c.t = -c.R * centre;
    cams.push_back(c);
  }
  return cams;
}

// world_from_board of the board lying on the floor that defines the world
// frame (calibrate.h): centre at the origin, X along columns, Z up.
inline Pose FloorBoardPose(const Board& board) {
  Pose p;
  p.R = Eigen::Vector3d(1, -1, -1).asDiagonal();
  p.t = -(p.R * board.Centre());
  return p;
}

// Random board poses in the capture volume, printed face towards a random
// azimuth and tilted up by 0-70 degrees.
inline std::vector<Pose> RandomVolumeBoards(const Board& board, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<Pose> out;
  for (int i = 0; i < n; ++i) {
    const double az = 2 * M_PI * uni(rng), elev = 70.0 * M_PI / 180.0 * uni(rng);
    // Viewing direction (from the board towards its viewers).
    const Eigen::Vector3d front(std::cos(az) * std::cos(elev),
                                std::sin(az) * std::cos(elev), std::sin(elev));
    // Board Z points into the board, away from the viewers.
    const Eigen::Vector3d z = -front;
    Eigen::Vector3d x = Eigen::Vector3d::UnitZ().cross(z);
    if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
    x.normalize();
    const double roll = (uni(rng) - 0.5) * 1.0;
    x = core::RotationFromAngleAxis(z * roll) * x;
    Pose p;
    p.R.col(0) = x;
    p.R.col(1) = z.cross(x);
    p.R.col(2) = z;
    const Eigen::Vector3d centre(1.6 * uni(rng) - 0.8, 1.6 * uni(rng) - 0.8,
                                 0.4 + 1.4 * uni(rng));
    p.t = centre - p.R * board.Centre();
    out.push_back(p);
  }
  return out;
}

// Board poses as an operator shows them (and as synth does): in turn to each
// pair of neighbouring ring cameras and to the top camera (the last camera),
// 1.2-1.8 m in front of them, facing them, tilted by up to ~25 degrees.
inline std::vector<Pose> ShownToPairs(const std::vector<core::Camera>& cameras,
                                      const Board& board, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int ring = static_cast<int>(cameras.size()) - 1;
  std::vector<Pose> out;
  for (int i = 0; i < n; ++i) {
    const int slot = i % (ring + 1);
    const Eigen::Vector3d eye =
        slot < ring ? Eigen::Vector3d(0.5 * (cameras[slot].CentreInWorld() +
                                             cameras[(slot + 1) % ring].CentreInWorld()))
                    : cameras[ring].CentreInWorld();
    const Eigen::Vector3d target =
        slot < ring ? Eigen::Vector3d(0, 0, 1.1) : Eigen::Vector3d(0, 0, 0);
    const Eigen::Vector3d inward = (target - eye).normalized();
    Eigen::Vector3d centre = eye + (1.5 + 0.3 * u(rng)) * inward +
                             Eigen::Vector3d(0.15 * u(rng), 0.15 * u(rng), 0.15 * u(rng));
    centre.z() = std::clamp(centre.z(), 0.5, 2.3);
    Eigen::Vector3d front = (eye - centre).normalized();
    front = core::RotationFromAngleAxis(
                Eigen::Vector3d(0.4 * u(rng), 0.4 * u(rng), 0.4 * u(rng))) *
            front;
    const Eigen::Vector3d z = -front;  // into the board
    const Eigen::Vector3d ref =
        std::abs(z.z()) > 0.9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
    Eigen::Vector3d x = ref.cross(z).normalized();
    x = core::RotationFromAngleAxis(z * (0.5 * u(rng))) * x;
    Pose p;
    p.R.col(0) = x;
    p.R.col(1) = z.cross(x);
    p.R.col(2) = z;
    p.t = centre - p.R * board.Centre();
    out.push_back(p);
  }
  return out;
}

// True when every corner of the board is seen by the camera, well inside the
// image, from the front.
inline bool SeesBoard(const core::Camera& camera, const Pose& world_from_board,
                      const Board& board, double margin_px = 20) {
  const Eigen::Vector3d centre = world_from_board * board.Centre();
  const Eigen::Vector3d to_camera = (camera.CentreInWorld() - centre).normalized();
  if (-world_from_board.R.col(2).dot(to_camera) < 0.25)
    return false;  // grazing or behind
  for (int k = 0; k < board.num_corners(); ++k) {
    Eigen::Vector2d px;
    if (!camera.Project(world_from_board * board.Corner(k), &px)) return false;
    if (px.x() < margin_px || px.y() < margin_px ||
        px.x() > camera.width - 1 - margin_px || px.y() > camera.height - 1 - margin_px) {
      return false;
    }
  }
  return true;
}

}  // namespace studio4d::calib::testing
