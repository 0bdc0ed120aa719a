// OpenCV YAML and COLMAP text exports of a rig (see export.h).
#include "studio4d/calib/export.h"

#include <fmt/format.h>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"

namespace studio4d::calib {

namespace fs = std::filesystem;

void ColmapExportOptions::Check() const {
  S4D_CHECK(image_name.find("{camera}") != std::string::npos,
            "ColmapExportOptions::image_name must contain {{camera}}, got '{}'",
            image_name);
}

void WriteOpenCvYaml(const core::Rig& rig, const fs::path& dir) {
  rig.Check();
  fs::create_directories(dir);
  for (const auto& c : rig.cameras) {
    // Written to memory first, then atomically to the file.
    cv::FileStorage out(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    cv::Mat K(3, 3, CV_64F), dist(1, 5, CV_64F), R(3, 3, CV_64F), t(3, 1, CV_64F);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        K.at<double>(i, j) = c.K(i, j);
        R.at<double>(i, j) = c.R(i, j);
      }
      t.at<double>(i) = c.t(i);
    }
    for (int i = 0; i < 5; ++i) dist.at<double>(i) = c.dist[i];
    out << "camera_name" << c.name << "image_width" << c.width << "image_height"
        << c.height << "camera_matrix" << K << "distortion_coefficients" << dist << "R"
        << R << "t" << t << "rms_px" << c.rms_px;
    core::WriteFileAtomic(dir / (c.name + ".yml"), out.releaseAndGetString());
  }
}

void WriteColmapText(const core::Rig& rig, const fs::path& dir,
                     const ColmapExportOptions& options) {
  rig.Check();
  options.Check();
  std::string cameras =
      "# Camera list with one line of data per camera:\n"
      "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n";
  cameras += fmt::format("# Number of cameras: {}\n", rig.size());
  std::string images =
      "# Image list with two lines of data per image:\n"
      "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
      "#   POINTS2D[] as (X, Y, POINT3D_ID)\n";
  images +=
      fmt::format("# Number of images: {}, mean observations per image: 0\n", rig.size());
  for (int i = 0; i < rig.size(); ++i) {
    const core::Camera& c = rig.cameras[i];
    if (c.skew() != 0) {
      ThrowInputError("camera {}: COLMAP's camera models have no skew; cannot export",
                      c.name);
    }
    // COLMAP's pixel centres are at half-integers.
    const double cx = c.cx() + 0.5, cy = c.cy() + 0.5;
    if (c.dist[4] == 0) {
      cameras += fmt::format(
          "{} OPENCV {} {} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} "
          "{:.17g}\n",
          i + 1, c.width, c.height, c.fx(), c.fy(), cx, cy, c.dist[0], c.dist[1],
          c.dist[2], c.dist[3]);
    } else {
      cameras += fmt::format(
          "{} FULL_OPENCV {} {} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} "
          "{:.17g} "
          "{:.17g} 0 0 0\n",
          i + 1, c.width, c.height, c.fx(), c.fy(), cx, cy, c.dist[0], c.dist[1],
          c.dist[2], c.dist[3], c.dist[4]);
    }
    const Eigen::Quaterniond q(c.R);
    std::string name = options.image_name;
    name.replace(name.find("{camera}"), 8, c.name);
    images += fmt::format(
        "{} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {} {}\n\n", i + 1,
        q.w(), q.x(), q.y(), q.z(), c.t.x(), c.t.y(), c.t.z(), i + 1, name);
  }
  core::WriteFileAtomic(dir / "cameras.txt", cameras);
  core::WriteFileAtomic(dir / "images.txt", images);
  core::WriteFileAtomic(
      dir / "points3D.txt",
      "# 3D point list with one line of data per point:\n"
      "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, ERROR)\n"
      "# Number of points: 0, mean track length: 0\n");
}

}  // namespace studio4d::calib
