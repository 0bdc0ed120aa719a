// Tests of the OpenCV YAML and COLMAP exports.
#include "studio4d/calib/export.h"

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "studio4d/calib/board_test_util.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/rig_formats.h"
#include "studio4d/core/test_util.h"

namespace studio4d::calib {
namespace {

core::Rig TestRig() {
  core::Rig rig;
  rig.cameras = testing::StudioRig(3, true, 1624, 1236, 1000, 5);
  rig.cameras[1].dist[4] = 0;  // OPENCV model for this one
  for (auto& c : rig.cameras) c.rms_px = 0.1;
  return rig;
}

TEST(Export, OpenCvYamlReadsBack) {
  const core::Rig rig = TestRig();
  core::TempDir dir;
  WriteOpenCvYaml(rig, dir.path());
  for (const auto& c : rig.cameras) {
    const core::Camera back =
        core::ReadOpenCvYaml(dir.path() / (c.name + ".yml"), c.name);
    EXPECT_EQ(back.width, c.width);
    EXPECT_LT((back.K - c.K).norm(), 1e-9);
    for (int i = 0; i < 5; ++i) EXPECT_NEAR(back.dist[i], c.dist[i], 1e-12);
    EXPECT_LT((back.R - c.R).norm(), 1e-9);
    EXPECT_LT((back.t - c.t).norm(), 1e-9);
  }
}

TEST(Export, ColmapModelHasPosesAndHalfPixelShift) {
  const core::Rig rig = TestRig();
  core::TempDir dir;
  WriteColmapText(rig, dir.path());
  std::istringstream cams(core::ReadTextFile(dir.path() / "cameras.txt"));
  std::istringstream imgs(core::ReadTextFile(dir.path() / "images.txt"));
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "points3D.txt"));
  std::string line;
  int seen = 0;
  while (std::getline(cams, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in(line);
    int id, w, h;
    std::string model;
    double fx, fy, cx, cy, k1;
    in >> id >> model >> w >> h >> fx >> fy >> cx >> cy >> k1;
    const core::Camera& c = rig.cameras[id - 1];
    EXPECT_EQ(model, c.dist[4] == 0 ? "OPENCV" : "FULL_OPENCV");
    EXPECT_NEAR(fx, c.fx(), 1e-9);
    EXPECT_NEAR(cx, c.cx() + 0.5, 1e-9);
    EXPECT_NEAR(cy, c.cy() + 0.5, 1e-9);
    EXPECT_NEAR(k1, c.dist[0], 1e-12);
    ++seen;
  }
  EXPECT_EQ(seen, rig.size());
  seen = 0;
  while (std::getline(imgs, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in(line);
    int id, cam;
    double qw, qx, qy, qz, tx, ty, tz;
    std::string name;
    in >> id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> cam >> name;
    const core::Camera& c = rig.cameras[cam - 1];
    const Eigen::Matrix3d R = Eigen::Quaterniond(qw, qx, qy, qz).toRotationMatrix();
    EXPECT_LT((R - c.R).norm(), 1e-9);
    EXPECT_LT((Eigen::Vector3d(tx, ty, tz) - c.t).norm(), 1e-9);
    EXPECT_EQ(name, c.name + ".png");
    ++seen;
  }
  EXPECT_EQ(seen, rig.size());
}

// The COLMAP reader (core/rig_formats.h) is the inverse of the export: every
// camera comes back to 1e-9, through both camera models the export writes.
TEST(Export, ColmapModelRoundTripsThroughTheImporter) {
  core::Rig rig = TestRig();
  ASSERT_NE(rig.cameras[0].dist[4], 0);  // FULL_OPENCV
  ASSERT_EQ(rig.cameras[1].dist[4], 0);  // OPENCV
  core::TempDir dir;
  WriteColmapText(rig, dir.path());
  const core::CalibImport back = core::ImportCalibration({dir.path()}, {});
  EXPECT_EQ(back.format, core::CalibFormat::kColmap);
  ASSERT_EQ(back.rig.size(), rig.size());
  for (int i = 0; i < rig.size(); ++i) {
    const core::Camera& a = rig.cameras[i];
    const core::Camera& b = back.rig.cameras[i];
    EXPECT_EQ(b.name, a.name);
    EXPECT_EQ(b.width, a.width);
    EXPECT_EQ(b.height, a.height);
    EXPECT_LT((b.K - a.K).cwiseAbs().maxCoeff(), 1e-9) << a.name;
    for (int k = 0; k < 5; ++k) EXPECT_NEAR(b.dist[k], a.dist[k], 1e-9) << a.name;
    EXPECT_LT((b.R - a.R).cwiseAbs().maxCoeff(), 1e-9) << a.name;
    EXPECT_LT((b.t - a.t).cwiseAbs().maxCoeff(), 1e-9) << a.name;
  }
}

}  // namespace
}  // namespace studio4d::calib
