// Tests of the rig file formats: calib.json, OpenCV YAML and P-matrix lists.
#include "studio4d/core/rig.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"

namespace fs = std::filesystem;

namespace studio4d::core {
namespace {

Rig TwoCameraRig() {
  Rig rig;
  for (int i = 0; i < 2; ++i) {
    Camera c;
    c.name = "cam0" + std::to_string(i);
    c.width = 1624;
    c.height = 1236;
    c.K << 1000.5 + i, 0, 811.25, 0, 1001.75, 617.5, 0, 0, 1;
    c.dist = {-0.25, 0.1, 0.001, -0.002, -0.01};
    c.R = RotationFromAngleAxis(Eigen::Vector3d(0.1 * i, 0.2, -0.3));
    c.t = Eigen::Vector3d(0.5, -0.25 * i, 3.0);
    c.rms_px = 0.12;
    rig.cameras.push_back(c);
  }
  rig.rms_px = 0.125;
  return rig;
}

TEST(Rig, CalibJsonRoundTripsExactly) {
  const TempDir dir;
  const Rig rig = TwoCameraRig();
  WriteCalibJson(rig, dir.path() / "calib.json");
  const Rig back = ReadCalibJson(dir.path() / "calib.json");
  ASSERT_EQ(back.size(), 2);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(back.cameras[i].name, rig.cameras[i].name);
    EXPECT_EQ(back.cameras[i].width, 1624);
    EXPECT_EQ(back.cameras[i].K, rig.cameras[i].K);
    EXPECT_EQ(back.cameras[i].dist, rig.cameras[i].dist);
    EXPECT_EQ(back.cameras[i].R, rig.cameras[i].R);
    EXPECT_EQ(back.cameras[i].t, rig.cameras[i].t);
  }
  EXPECT_EQ(back.rms_px, 0.125);
  EXPECT_EQ(back.Get("cam01").name, "cam01");
  ExpectInputError([&] { back.Get("cam07"); }, "cam00, cam01");
}

TEST(Rig, CalibJsonRefusesMalformedFiles) {
  const TempDir dir;
  const std::string good = CalibToJsonString(TwoCameraRig());
  const fs::path path = dir.path() / "calib.json";
  WriteFileAtomic(path, good.substr(0, good.size() / 2));
  ExpectInputError([&] { ReadCalibJson(path); }, "calib.json: not valid JSON");
  WriteFileAtomic(path, "\x01\x02garbage\xff");
  ExpectInputError([&] { ReadCalibJson(path); }, "calib.json");
  WriteFileAtomic(path, R"({"cameras": [{"name": "a", "width": 10}]})");
  ExpectInputError([&] { ReadCalibJson(path); }, "missing field \"height\"");
  WriteFileAtomic(path, R"({"cameras": []})");
  ExpectInputError([&] { ReadCalibJson(path); }, "non-empty array");
  Rig bad = TwoCameraRig();
  bad.cameras[1].R(0, 0) = 7;
  WriteFileAtomic(path, CalibToJsonString(bad));
  ExpectInputError([&] { ReadCalibJson(path); }, "rotation");
  ExpectInputError([&] { ReadCalibJson(dir.path() / "none.json"); }, "file not found");
}

TEST(Rig, ReadsOpenCvYamlIntrinsics) {
  const TempDir dir;
  const fs::path path = dir.path() / "cam.yml";
  {
    cv::FileStorage out(path.string(), cv::FileStorage::WRITE);
    out << "image_width" << 640 << "image_height" << 480;
    out << "camera_matrix"
        << (cv::Mat_<double>(3, 3) << 500, 0, 320, 0, 505, 240, 0, 0, 1);
    out << "distortion_coefficients"
        << (cv::Mat_<double>(1, 5) << -0.2, 0.05, 0.001, 0.002, 0);
  }
  const Camera c = ReadOpenCvYaml(path, "left");
  EXPECT_EQ(c.name, "left");
  EXPECT_EQ(c.width, 640);
  EXPECT_DOUBLE_EQ(c.fy(), 505);
  EXPECT_DOUBLE_EQ(c.dist[0], -0.2);
  EXPECT_DOUBLE_EQ(c.dist[3], 0.002);

  const std::string text = ReadTextFile(path);
  const fs::path truncated = dir.path() / "truncated.yml";
  WriteFileAtomic(truncated, text.substr(0, text.size() / 2));
  ExpectInputError([&] { ReadOpenCvYaml(truncated, "x"); }, "truncated.yml");
  const fs::path garbage = dir.path() / "garbage.yml";
  WriteFileAtomic(garbage, "]]]: {{{ not yaml \x01\x02");
  ExpectInputError([&] { ReadOpenCvYaml(garbage, "x"); }, "garbage.yml");
  // A matrix header claiming a huge size: refused before OpenCV allocates
  // it (fuzz/regressions/opencv_yaml_fuzz holds the input that asked for
  // 16 GiB).
  const fs::path huge = dir.path() / "huge.yml";
  WriteFileAtomic(huge,
                  "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
                  "camera_matrix: !!opencv-matrix\n   rows: 100000\n   cols: 100000\n"
                  "   dt: d\n   data: [ 1. ]\n");
  ExpectInputError([&] { ReadOpenCvYaml(huge, "x"); },
                   "huge.yml: field 'camera_matrix' is not a matrix (its rows and cols");
}

TEST(Rig, ReadsThePMatrixListOfTheDinoDataset) {
  const fs::path data = SharedDataDir();
  if (data.empty()) GTEST_SKIP() << "../shared/data not present";
  PMatrixImportOptions options;
  options.width = 720;
  options.height = 576;
  const PMatrixImport imported =
      ReadPMatrixList(data / "oxford_dino/dino_Ps.txt", options);
  ASSERT_EQ(imported.rig.size(), 36);
  EXPECT_TRUE(imported.mirrored_x);      // SOURCE.txt: det(P[:, :3]) < 0
  EXPECT_TRUE(imported.rig.mirrored_x);  // kept in calib.json for reconstruct
  EXPECT_EQ(imported.rig.cameras[0].name, "viff.000");
  // SOURCE.txt: camera centres on the unit circle in z = 0, view 0 at (-1, 0, 0)
  // (mirrored in x here: (1, 0, 0)); one shared, skewed K.
  for (const auto& c : imported.rig.cameras) {
    EXPECT_NO_THROW(c.Check());
    const Eigen::Vector3d centre = c.CentreInWorld();
    EXPECT_NEAR(centre.head<2>().norm(), 1.0, 2e-3) << c.name;
    EXPECT_NEAR(centre.z(), 0.0, 2e-3) << c.name;
    EXPECT_NEAR(c.fx(), 3217.33, 0.01);
    EXPECT_NEAR(c.skew(), -78.61, 0.01);
    // The object (on the z axis near z = -0.63) is in front of every camera.
    EXPECT_GT(c.CamFromWorld({0, 0, -0.63}).z(), 0) << c.name;
  }
  EXPECT_NEAR(imported.rig.cameras[0].CentreInWorld().x(), 1.0, 2e-3);
}

TEST(Rig, PMatrixListRefusesMalformedFiles) {
  const TempDir dir;
  PMatrixImportOptions options;
  options.width = 720;
  options.height = 576;
  const fs::path path = dir.path() / "ps.txt";
  WriteFileAtomic(path,
                  "2\nviff.000.ppm 1 0 0 0 0 1 0 0 0 0 1 5\nviff.001.ppm 1 0 0 0 0 1");
  ExpectInputError([&] { ReadPMatrixList(path, options); }, "viff.001.ppm");
  WriteFileAtomic(path, "garbage\x01\x02");
  ExpectInputError([&] { ReadPMatrixList(path, options); }, "number of cameras");
  WriteFileAtomic(path, "1\nsingular 0 0 0 0 0 0 0 0 0 0 0 1\n");
  ExpectInputError([&] { ReadPMatrixList(path, options); }, "singular");
}

TEST(Rig, NonFiniteNumbersInCalibJsonNameTheFile) {
  const TempDir dir;
  const fs::path path = dir.path() / "calib.json";
  std::string text = CalibToJsonString(TwoCameraRig());
  // JSON has no Inf or NaN: an overflowing number, or the bare words some
  // writers print, are the ways they show up.
  const std::string overflow = "1e999";
  std::string bad = text;
  bad.replace(bad.find("0.12"), 4, overflow);
  WriteFileAtomic(path, bad);
  ExpectInputError([&] { ReadCalibJson(path); }, "calib.json: not valid JSON");
  ExpectInputError([&] { ReadCalibJson(path); }, "1e999");
  for (const char* word : {"NaN", "Infinity", "-inf"}) {
    bad = text;
    bad.replace(bad.find("0.12"), 4, word);
    WriteFileAtomic(path, bad);
    ExpectInputError([&] { ReadCalibJson(path); }, "calib.json");
  }
}

TEST(Rig, AnUnknownCameraIsNamedOnOneShortLine) {
  Rig rig;
  for (int i = 0; i < 36; ++i) {
    Camera c;
    c.name = fmt::format("viff.{:03d}", i);
    rig.cameras.push_back(c);
  }
  try {
    rig.Get("cam99");
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_LT(what.size(), 200u) << what;
    EXPECT_NE(what.find("'cam99'"), std::string::npos) << what;
    EXPECT_NE(what.find("viff.000"), std::string::npos) << what;
    EXPECT_NE(what.find("36 in all"), std::string::npos) << what;
    EXPECT_EQ(what.find("viff.035"), std::string::npos) << what;
  }
}

TEST(Rig, PMatrixCountsAndEntriesMustAgreeWithTheFile) {
  const TempDir dir;
  PMatrixImportOptions options;
  options.width = 720;
  options.height = 576;
  const fs::path path = dir.path() / "ps.txt";
  const std::string a = "a 1 0 0 0 0 1 0 0 0 0 1 5\n", b = "b 1 0 0 0 0 1 0 0 0 0 1 6\n";
  WriteFileAtomic(path, "2\n" + a + b + "c 1 0 0 0 0 1 0 0 0 0 1 7\n");
  ExpectInputError([&] { ReadPMatrixList(path, options); }, "says 2 cameras but more");
  WriteFileAtomic(path, "2\n" + a + "b 1 0 nan 0 0 1 0 0 0 0 1 6\n");
  ExpectInputError([&] { ReadPMatrixList(path, options); }, "p13 is 'nan'");
  WriteFileAtomic(path, "2\n" + a + "b 1 0 0 0 0 1 0 0 0 0 inf 6\n");
  ExpectInputError([&] { ReadPMatrixList(path, options); }, "p33 is 'inf'");
  WriteFileAtomic(path, "2\n" + a + "a 1 0 0 0 0 1 0 0 0 0 1 6\n");
  ExpectInputError([&] { ReadPMatrixList(path, options); }, "'a' appears twice");
  WriteFileAtomic(path, "2\n" + a + b);
  EXPECT_EQ(ReadPMatrixList(path, options).rig.size(), 2);
}

}  // namespace
}  // namespace studio4d::core
