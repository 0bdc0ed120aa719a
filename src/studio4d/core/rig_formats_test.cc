// Tests of the importers of other tools' calibration files, the format
// sniffer, and the validation every user file goes through (rotations that
// are orthogonal only to their printed digits, bad fields named).
#include "studio4d/core/rig_formats.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"

namespace fs = std::filesystem;

namespace studio4d::core {
namespace {

Camera TestCamera(int i) {
  Camera c;
  c.name = "cam0" + std::to_string(i);
  c.width = 640;
  c.height = 480;
  c.K << 1520.4 + i, 0, 302.32, 0, 1525.9, 246.87, 0, 0, 1;
  c.R = RotationFromAngleAxis(Eigen::Vector3d(0.3 * i, -0.2, 0.7));
  c.t = Eigen::Vector3d(-0.07, 0.02 * i, 0.61);
  return c;
}

// Expects an InputError with `fragment` that points at data, not at code.
void ExpectUserError(const std::function<void()>& f, const std::string& fragment) {
  ExpectInputError(f, fragment);
  try {
    f();
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.find(".cc:"), std::string::npos) << message;
    EXPECT_EQ(message.find("check failed"), std::string::npos) << message;
  }
}

std::string ParLine(const Camera& c, int digits) {
  std::string line = c.name + ".png";
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) line += fmt::format(" {:.{}f}", c.K(r, k), digits);
  }
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) line += fmt::format(" {:.{}f}", c.R(r, k), digits);
  }
  for (int k = 0; k < 3; ++k) line += fmt::format(" {:.{}f}", c.t(k), digits);
  return line + "\n";
}

TEST(Validate, RepairsRotationsWithinTheToleranceAndRefusesBeyond) {
  for (double e : {1.5e-6, 2e-4}) {
    Camera c = TestCamera(1);
    const Eigen::Matrix3d truth = c.R;
    c.R(0, 1) += e;  // what printing to 6 digits does, or worse
    const CameraRepair repair = ValidateImportedCamera("f.txt", &c);
    EXPECT_TRUE(repair.rotation_repaired);
    EXPECT_GT(repair.rotation_deviation, 0.5 * e);
    EXPECT_LT((c.R * c.R.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_NEAR(c.R.determinant(), 1.0, 1e-12);
    // The nearest rotation moves by about the perturbation, not more.
    EXPECT_LT((c.R - truth).norm(), e);
    EXPECT_NO_THROW(c.Check());
  }
  Camera exact = TestCamera(2);
  const Eigen::Matrix3d before = exact.R;
  EXPECT_FALSE(ValidateImportedCamera("f.txt", &exact).rotation_repaired);
  EXPECT_EQ(exact.R, before);  // our own files stay bit for bit

  Camera far = TestCamera(1);
  far.R(0, 1) += 0.01;
  ExpectUserError([&] { ValidateImportedCamera("f.txt", &far); },
                  "f.txt: camera 'cam01': R is not a rotation: |R R^T - I| = 0.0");
  Camera mirrored = TestCamera(1);
  mirrored.R.row(0) *= -1;
  ExpectUserError([&] { ValidateImportedCamera("f.txt", &mirrored); }, "reflection");
}

TEST(Validate, NamesTheBadField) {
  Camera c = TestCamera(0);
  c.K(1, 1) = -3;
  ExpectUserError([&] { ValidateImportedCamera("a.json", &c); },
                  "a.json: camera 'cam00': focal length fy = K[1][1] = -3");
  c = TestCamera(0);
  c.K(0, 0) = 0;
  ExpectUserError([&] { ValidateImportedCamera("a.json", &c); }, "fx = K[0][0] = 0");
  c = TestCamera(0);
  c.t(2) = std::nan("");
  ExpectUserError([&] { ValidateImportedCamera("a.json", &c); }, "t[2] is nan");
  c = TestCamera(0);
  c.R(1, 2) = INFINITY;
  ExpectUserError([&] { ValidateImportedCamera("a.json", &c); }, "R[1][2] is inf");
  c = TestCamera(0);
  c.dist[3] = std::nan("");
  ExpectUserError([&] { ValidateImportedCamera("a.json", &c); }, "dist[3] is nan");
  c = TestCamera(0);
  c.width = 0;
  ExpectUserError([&] { ValidateImportedCamera("a.json", &c); }, "image size");
  c = TestCamera(0);
  c.K(2, 0) = 0.5;
  ExpectUserError([&] { ValidateImportedCamera("a.json", &c); }, "upper triangular");
  // A K scaled as a whole projects the same and is normalised.
  c = TestCamera(0);
  c.K *= 2.0;
  EXPECT_TRUE(ValidateImportedCamera("a.json", &c).k_rescaled);
  EXPECT_EQ(c.K, TestCamera(0).K);
}

TEST(Validate, CalibJsonWithRoundedRotationsLoadsAndBadOnesAreRefused) {
  const TempDir dir;
  Rig rig;
  rig.cameras = {TestCamera(0), TestCamera(1)};
  const fs::path path = dir.path() / "calib.json";
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      rig.cameras[1].R(r, k) = std::round(rig.cameras[1].R(r, k) * 1e6) / 1e6;
    }
  }
  WriteFileAtomic(path, CalibToJsonString(rig));
  const Rig back = ReadCalibJson(path);
  EXPECT_NO_THROW(back.Check());
  EXPECT_LT(RotationAngleDeg(back.cameras[1].R, TestCamera(1).R), 1e-4);
  rig.cameras[1].R(2, 2) += 0.05;
  WriteFileAtomic(path, CalibToJsonString(rig));
  ExpectUserError([&] { ReadCalibJson(path); }, "camera 'cam01': R is not a rotation");
}

TEST(Middlebury, ReadsKRtLinesWithTheImageSizeFromTheImages) {
  const TempDir dir;
  const fs::path par = dir.path() / "x_par.txt";
  WriteFileAtomic(par, "2\n" + ParLine(TestCamera(0), 8) + ParLine(TestCamera(1), 8));
  ExpectUserError([&] { ReadMiddleburyPar(par); }, "--size");
  const Rig sized = ReadMiddleburyPar(par, 320, 240);
  EXPECT_EQ(sized.cameras[1].width, 320);
  for (int i = 0; i < 2; ++i) {
    cv::imwrite((dir.path() / (TestCamera(i).name + ".png")).string(),
                cv::Mat(48, 64, CV_8UC3, cv::Scalar(0, 0, 0)));
  }
  const Rig rig = ReadMiddleburyPar(par);
  ASSERT_EQ(rig.size(), 2);
  for (int i = 0; i < 2; ++i) {
    const Camera& c = rig.cameras[i];
    EXPECT_EQ(c.name, TestCamera(i).name);
    EXPECT_EQ(c.width, 64);
    EXPECT_EQ(c.height, 48);
    EXPECT_LT((c.K - TestCamera(i).K).norm(), 1e-7);
    EXPECT_LT((c.t - TestCamera(i).t).norm(), 1e-7);
    EXPECT_LT(RotationAngleDeg(c.R, TestCamera(i).R), 1e-5);
  }
  EXPECT_EQ(SniffCalibFormat({par}), CalibFormat::kMiddlebury);

  WriteFileAtomic(par, "1\n" + ParLine(TestCamera(0), 8).substr(0, 40) + "\n");
  ExpectUserError([&] { ReadMiddleburyPar(par, 64, 48); }, "22 fields");
  std::string nan_line = ParLine(TestCamera(0), 3);
  nan_line.replace(nan_line.rfind(' '), std::string::npos, " nan\n");
  WriteFileAtomic(par, "1\n" + nan_line);
  ExpectUserError([&] { ReadMiddleburyPar(par, 64, 48); }, "camera 'cam00': t[2] is nan");
}

TEST(Middlebury, TheTempleLoadsWithOneWarningAndProjectsItsBoxIntoEveryImage) {
  const fs::path data = SharedDataDir();
  if (data.empty()) GTEST_SKIP() << "../shared/data not present";
  const fs::path par = data / "middlebury_temple" / "templeSR_par.txt";
  ASSERT_EQ(SniffCalibFormat({par}), CalibFormat::kMiddlebury);
  const Rig rig = ImportCalibration({par}, {}).rig;
  ASSERT_EQ(rig.size(), 16);
  const Eigen::Vector3d centre(-0.0224, 0.1018, 0.0251);  // README.txt's box centre
  for (const Camera& c : rig.cameras) {
    EXPECT_EQ(c.width, 640);
    EXPECT_EQ(c.height, 480);
    EXPECT_NO_THROW(c.Check());
    EXPECT_TRUE(c.Sees(centre)) << c.name;
  }
  // The P-matrix reader says what the file is instead of misreading it.
  PMatrixImportOptions p;
  p.width = 640;
  p.height = 480;
  ExpectUserError([&] { ReadPMatrixList(par, p); }, "Middlebury");
}

TEST(Sniff, UnknownFilesGetTheListOfFormats) {
  const TempDir dir;
  const fs::path path = dir.path() / "cams.txt";
  WriteFileAtomic(path, "hello world\n1 2 3\n");
  ExpectUserError([&] { SniffCalibFormat({path}); }, "formats: calib-json");
  ExpectUserError([&] { ImportCalibration({path}, {}); }, "middlebury");
  WriteFileAtomic(path, "1\nname 1 2 3 4 5\n");
  ExpectUserError([&] { SniffCalibFormat({path}); }, "6 fields");
  WriteFileAtomic(path, "1\nviff.000.ppm 1 0 0 0 0 1 0 0 0 0 1 5\n");
  EXPECT_EQ(SniffCalibFormat({path}), CalibFormat::kPMatrices);
  ExpectUserError([&] { ImportCalibration({path}, {}); }, "--size");
  ExpectUserError([&] { SniffCalibFormat({dir.path()}); }, "cameras.txt");
  ExpectUserError([&] { ParseCalibFormat("bundler"); }, "opencv-stereo");
  EXPECT_EQ(ParseCalibFormat("colmap"), CalibFormat::kColmap);
}

TEST(Colmap, ReadsEveryModelStudio4dCanRepresent) {
  const TempDir dir;
  WriteFileAtomic(dir.path() / "cameras.txt",
                  "# Camera list\n"
                  "1 PINHOLE 640 480 1000 1001 320.5 240.5\n"
                  "2 SIMPLE_RADIAL 640 480 900 320 240 -0.1\n"
                  "3 RADIAL 800 600 950 400 300 -0.2 0.05\n"
                  "4 OPENCV 640 480 1000 1002 321 241 -0.25 0.1 0.001 -0.002\n"
                  "5 SIMPLE_PINHOLE 640 480 700 320 240\n");
  const Eigen::Quaterniond q = Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2).normalized();
  std::string images = "# Image list\n";
  for (int i = 1; i <= 5; ++i) {
    images += fmt::format("{} {} {} {} {} 0.1 -0.2 {} {} view{}.jpg\n", i, q.w(), q.x(),
                          q.y(), q.z(), 2.0 + i, i, i);
    images += i == 2 ? "100.5 200.5 -1 300.5 10.5 7\n" : "\n";
  }
  WriteFileAtomic(dir.path() / "images.txt", images);
  EXPECT_EQ(SniffCalibFormat({dir.path()}), CalibFormat::kColmap);
  EXPECT_EQ(SniffCalibFormat({dir.path() / "images.txt"}), CalibFormat::kColmap);
  const Rig rig = ImportCalibration({dir.path()}, {}).rig;
  ASSERT_EQ(rig.size(), 5);
  EXPECT_EQ(rig.cameras[0].name, "view1");
  EXPECT_DOUBLE_EQ(rig.cameras[0].fy(), 1001);
  EXPECT_DOUBLE_EQ(rig.cameras[0].cx(), 320);  // COLMAP's half-pixel shift
  EXPECT_DOUBLE_EQ(rig.cameras[1].fx(), 900);
  EXPECT_DOUBLE_EQ(rig.cameras[1].fy(), 900);
  EXPECT_DOUBLE_EQ(rig.cameras[1].dist[0], -0.1);
  EXPECT_DOUBLE_EQ(rig.cameras[2].dist[1], 0.05);
  EXPECT_EQ(rig.cameras[2].width, 800);
  EXPECT_EQ(rig.cameras[3].dist, (std::array<double, 5>{-0.25, 0.1, 0.001, -0.002, 0}));
  EXPECT_DOUBLE_EQ(rig.cameras[3].cy(), 240.5);
  EXPECT_LT((rig.cameras[4].R - q.toRotationMatrix()).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(rig.cameras[4].t.z(), 7.0);

  WriteFileAtomic(dir.path() / "cameras.txt", "1 FISHEYE 640 480 1 2 3 4\n");
  ExpectUserError([&] { ReadColmapText(dir.path()); }, "FISHEYE is not supported");
  WriteFileAtomic(dir.path() / "cameras.txt", "1 PINHOLE 640 480 1000 1000 320\n");
  ExpectUserError([&] { ReadColmapText(dir.path()); }, "PINHOLE has 4 parameters");
}

// A stereo calibration as cv::FileStorage writes it (stereo_calib.cpp's keys).
void WriteStereo(const fs::path& intrinsics, const fs::path& extrinsics, bool k_names,
                 const cv::Mat& R, const cv::Mat& T) {
  cv::Mat m1 = (cv::Mat_<double>(3, 3) << 800, 0, 320, 0, 805, 240, 0, 0, 1);
  cv::Mat m2 = (cv::Mat_<double>(3, 3) << 810, 0, 318, 0, 812, 242, 0, 0, 1);
  cv::Mat d1 = (cv::Mat_<double>(1, 5) << -0.2, 0.05, 0.001, 0.0005, 0);
  cv::Mat d2 = (cv::Mat_<double>(1, 8) << -0.1, 0.02, 0, 0, 0.01, 0, 0, 0);
  {
    cv::FileStorage fs(intrinsics.string(), cv::FileStorage::WRITE);
    fs << (k_names ? "K1" : "M1") << m1 << "D1" << d1 << (k_names ? "K2" : "M2") << m2
       << "D2" << d2;
    if (!k_names) fs << "image_width" << 640 << "image_height" << 480;
  }
  cv::FileStorage fs(extrinsics.string(), cv::FileStorage::WRITE);
  fs << "R" << R << "T" << T;
  if (k_names) fs << "imageSize" << std::vector<int>{640, 480};
}

TEST(OpenCvStereo, ReadsBothNamingConventionsFromFilesOpenCvWrote) {
  const TempDir dir;
  const Eigen::Matrix3d r_true = RotationFromAngleAxis(Eigen::Vector3d(0.01, -0.3, 0.02));
  cv::Mat R(3, 3, CV_64F), T = (cv::Mat_<double>(3, 1) << -0.12, 0.001, 0.01);
  for (int i = 0; i < 9; ++i) R.at<double>(i / 3, i % 3) = r_true(i / 3, i % 3);
  for (bool k_names : {false, true}) {
    const fs::path in = dir.path() / "intrinsics.yml", ex = dir.path() / "extrinsics.yml";
    WriteStereo(in, ex, k_names, R, T);
    EXPECT_EQ(SniffCalibFormat({in, ex}), CalibFormat::kOpenCvStereo);
    const Rig rig = ImportCalibration({in, ex}, {}).rig;
    ASSERT_EQ(rig.size(), 2);
    EXPECT_EQ(rig.cameras[0].name, "left");
    EXPECT_EQ(rig.cameras[1].name, "right");
    EXPECT_EQ(rig.cameras[1].width, 640);
    EXPECT_EQ(rig.cameras[0].R, Eigen::Matrix3d::Identity());
    EXPECT_LT((rig.cameras[1].R - r_true).norm(), 1e-12);
    EXPECT_DOUBLE_EQ(rig.cameras[1].t.x(), -0.12);
    EXPECT_DOUBLE_EQ(rig.cameras[0].K(1, 1), 805);
    EXPECT_DOUBLE_EQ(rig.cameras[1].K(0, 2), 318);
    EXPECT_DOUBLE_EQ(rig.cameras[0].dist[0], -0.2);
    EXPECT_DOUBLE_EQ(rig.cameras[1].dist[4], 0.01);
  }
  // One file with everything, rotation printed to 6 digits: accepted.
  cv::Mat rounded = R.clone();
  for (int i = 0; i < 9; ++i) {
    double& v = rounded.at<double>(i / 3, i % 3);
    v = std::round(v * 1e6) / 1e6;
  }
  const fs::path all = dir.path() / "stereo.yml";
  {
    cv::FileStorage fs(all.string(), cv::FileStorage::WRITE);
    fs << "M1" << cv::Mat::eye(3, 3, CV_64F) * 1 << "M2" << cv::Mat::eye(3, 3, CV_64F)
       << "R" << rounded << "T" << T;
  }
  CalibImportOptions options;
  options.width = 100;
  options.height = 80;
  const Rig rig = ImportCalibration({all}, options).rig;
  EXPECT_LT(RotationAngleDeg(rig.cameras[1].R, r_true), 1e-4);
  // A wrong R is refused, naming the camera.
  rounded.at<double>(0, 0) += 0.1;
  {
    cv::FileStorage fs(all.string(), cv::FileStorage::WRITE);
    fs << "M1" << cv::Mat::eye(3, 3, CV_64F) << "M2" << cv::Mat::eye(3, 3, CV_64F) << "R"
       << rounded << "T" << T;
  }
  ExpectUserError([&] { ImportCalibration({all}, options); },
                  "camera 'right': R is not a rotation");
  ExpectUserError([&] { ImportCalibration({all}, {}); }, "--size");
}

TEST(OpenCvYaml, OneCameraWithARoundedRotationLoadsAndAWrongOneIsNamed) {
  const TempDir dir;
  const Camera truth = TestCamera(1);
  auto write = [&](double bump) {
    cv::Mat K(3, 3, CV_64F), R(3, 3, CV_64F), t(3, 1, CV_64F);
    for (int i = 0; i < 9; ++i) {
      K.at<double>(i / 3, i % 3) = truth.K(i / 3, i % 3);
      R.at<double>(i / 3, i % 3) = std::round(truth.R(i / 3, i % 3) * 1e6) / 1e6;
    }
    R.at<double>(1, 1) += bump;
    for (int i = 0; i < 3; ++i) t.at<double>(i) = truth.t(i);
    cv::FileStorage fs((dir.path() / "cam07.yml").string(), cv::FileStorage::WRITE);
    fs << "image_width" << 640 << "image_height" << 480 << "camera_matrix" << K
       << "distortion_coefficients" << cv::Mat::zeros(1, 5, CV_64F) << "R" << R << "t"
       << t;
  };
  write(0);
  const CalibImport imported = ImportCalibration({dir.path() / "cam07.yml"}, {});
  EXPECT_EQ(imported.format, CalibFormat::kOpenCvYaml);
  ASSERT_EQ(imported.rig.size(), 1);
  EXPECT_EQ(imported.rig.cameras[0].name, "cam07");
  EXPECT_NO_THROW(imported.rig.cameras[0].Check());
  EXPECT_LT(RotationAngleDeg(imported.rig.cameras[0].R, truth.R), 1e-4);
  write(0.01);
  ExpectUserError([&] { ImportCalibration({dir.path() / "cam07.yml"}, {}); },
                  "cam07.yml: camera 'cam07': R is not a rotation");
}

// OpenCV 4.6's YAML parser never returns from a line indented less than the
// document's first (found by fuzzing); such files are refused before it sees
// them, and files as OpenCV writes them, matrices wrapped over lines, are not.
TEST(OpenCvYaml, ALineIndentedLessThanTheFirstIsRefusedNotParsed) {
  const TempDir dir;
  const fs::path path = dir.path() / "cam07.yml";
  WriteFileAtomic(path, "%YAML:1.0\n r:3\n:s--\ni");
  ExpectUserError([&] { ReadOpenCvYaml(path, "cam07"); },
                  "cam07.yml: line 3 is indented less than the document's first line");
  ExpectUserError([&] { ImportCalibration({path}, {}); }, "line 3 is indented less");

  // As OpenCV writes it, a long matrix wrapped over lines inside its
  // brackets; and a comment whose bracket opens nothing.
  const Camera truth = TestCamera(1);
  {
    cv::Mat K(3, 3, CV_64F);
    for (int i = 0; i < 9; ++i) K.at<double>(i / 3, i % 3) = truth.K(i / 3, i % 3);
    K.at<double>(1, 2) += 5e-7;  // more digits: longer lines
    cv::FileStorage out(path.string(), cv::FileStorage::WRITE);
    out << "image_width" << 640 << "image_height" << 480 << "camera_matrix" << K
        << "distortion_coefficients" << cv::Mat::zeros(1, 5, CV_64F);
  }
  const std::string text = ReadTextFile(path);
  ASSERT_NE(text.find(",\n"), std::string::npos) << "no wrapped matrix:\n" << text;
  WriteFileAtomic(path, text + "# a comment with a [ in it\n");
  const Camera read = ReadOpenCvYaml(path, "cam07");
  EXPECT_EQ(read.width, 640);
  EXPECT_NEAR(read.K(0, 0), truth.K(0, 0), 1e-9);
  EXPECT_NEAR(read.K(1, 2), truth.K(1, 2) + 5e-7, 1e-9);
}

}  // namespace
}  // namespace studio4d::core
