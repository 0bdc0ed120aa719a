// End-to-end `reconstruct` on a tiny synthetic capture written to disk: files,
// report, watertight meshes, and the bad inputs of the issue (a missing mask,
// a mask of the wrong size, a camera unknown to the calibration, an empty
// hull) as clear errors or flagged frames, never a crash.
#include "studio4d/hull/reconstruct.h"

#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/file_io.h"
#include "studio4d/core/rig.h"
#include "studio4d/core/test_util.h"
#include "studio4d/mesh/ply.h"
#include "studio4d/synth/studio.h"

namespace studio4d::hull {
namespace {

namespace fs = std::filesystem;

class ReconstructTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new core::TempDir();
    synth::SynthOptions so;
    so.preset = synth::Preset::kTiny;
    so.frames = 3;
    so.calibration_frames = 1;
    so.background_frames = 1;
    synth::SyntheticStudio(so).WriteCapture(dir_->path() / "capture");
  }
  static void TearDownTestSuite() { delete dir_; }

  // A copy of the truth masks that a test may spoil.
  fs::path CopyMasks(const std::string& name) const {
    const fs::path masks = dir_->path() / name;
    fs::copy(capture() / "truth" / "masks", masks, fs::copy_options::recursive);
    return masks;
  }
  ReconstructOptions Options(const fs::path& masks, const std::string& out) const {
    ReconstructOptions o;
    o.capture_dir = capture();
    o.calib_path = capture() / "truth" / "calib.json";
    o.masks_dir = masks;
    o.out_dir = dir_->path() / out;
    o.hull.voxel_size = 0.03;
    o.threads = 1;
    return o;
  }
  static fs::path capture() { return dir_->path() / "capture"; }
  static core::TempDir* dir_;
};
core::TempDir* ReconstructTest::dir_ = nullptr;

TEST_F(ReconstructTest, WritesWatertightMeshesAndAReport) {
  const ReconstructOptions o = Options(capture() / "truth" / "masks", "out");
  const ReconstructReport report = Reconstruct(o);
  ASSERT_EQ(report.frames.size(), 3u);
  EXPECT_EQ(report.empty_frames, 0);
  EXPECT_EQ(report.non_watertight_frames, 0);
  for (const FrameReport& f : report.frames) {
    const fs::path ply = o.out_dir / "meshes" / fmt::format("{:06d}.ply", f.index);
    ASSERT_TRUE(fs::exists(ply));
    EXPECT_TRUE(fs::exists(o.out_dir / "meshes" / fmt::format("{:06d}.glb", f.index)));
    const mesh::Mesh m = mesh::ReadPly(ply);
    EXPECT_EQ(m.num_triangles(), f.triangles_after_decimation);
    EXPECT_TRUE(mesh::AnalyzeTopology(m).IsClosedManifold());
  }
  const auto j =
      nlohmann::json::parse(core::ReadTextFile(o.out_dir / "reconstruct.json"));
  EXPECT_EQ(j["frames"].size(), 3u);
  EXPECT_TRUE(j["frames"][0]["watertight"].get<bool>());
  EXPECT_GT(j["frames"][0]["hull"]["levels"].size(), 1u);
}

TEST_F(ReconstructTest, FrameRangeSmoothingAndDecimation) {
  ReconstructOptions o = Options(capture() / "truth" / "masks", "out_range");
  o.frames = "1:2";
  o.smooth_iterations = 5;
  o.target_triangles = 2000;
  const ReconstructReport report = Reconstruct(o);
  ASSERT_EQ(report.frames.size(), 1u);
  EXPECT_EQ(report.frames[0].index, 1);
  EXPECT_LE(report.frames[0].triangles_after_decimation, 2000);
  EXPECT_FALSE(fs::exists(o.out_dir / "meshes" / "000000.ply"));
}

TEST_F(ReconstructTest, MissingMaskNamesTheFile) {
  const fs::path masks = CopyMasks("masks_missing");
  fs::remove(masks / "cam02" / "000001.png");
  core::ExpectInputError([&] { Reconstruct(Options(masks, "out_missing")); },
                         "cam02/000001.png");
}

TEST_F(ReconstructTest, WrongSizeMaskNamesTheCamera) {
  const fs::path masks = CopyMasks("masks_size");
  const cv::Mat m =
      cv::imread((masks / "cam01" / "000000.png").string(), cv::IMREAD_GRAYSCALE);
  cv::Mat half;
  cv::resize(m, half, cv::Size(m.cols / 2, m.rows / 2));
  cv::imwrite((masks / "cam01" / "000000.png").string(), half);
  core::ExpectInputError([&] { Reconstruct(Options(masks, "out_size")); }, "cam01");
}

TEST_F(ReconstructTest, CameraMissingFromTheCalibration) {
  core::Rig rig = core::ReadCalibJson(capture() / "truth" / "calib.json");
  rig.cameras.pop_back();
  const fs::path calib = dir_->path() / "partial_calib.json";
  core::WriteCalibJson(rig, calib);
  ReconstructOptions o = Options(capture() / "truth" / "masks", "out_calib");
  o.calib_path = calib;
  core::ExpectInputError([&] { Reconstruct(o); }, "cam04");
}

TEST_F(ReconstructTest, EmptyHullIsFlaggedNotFatal) {
  const fs::path masks = CopyMasks("masks_empty");
  const fs::path frame = masks / "cam00" / "000000.png";
  const cv::Mat m = cv::imread(frame.string(), cv::IMREAD_GRAYSCALE);
  cv::imwrite(frame.string(), cv::Mat::zeros(m.size(), CV_8UC1));
  ReconstructOptions o = Options(masks, "out_empty");
  o.hull.bbox = Box{Eigen::Vector3d(-1.5, -1.5, 0), Eigen::Vector3d(1.5, 1.5, 2.2)};
  const ReconstructReport report = Reconstruct(o);
  ASSERT_EQ(report.frames.size(), 3u);
  EXPECT_EQ(report.empty_frames, 1);
  EXPECT_TRUE(report.frames[0].empty);
  EXPECT_FALSE(fs::exists(o.out_dir / "meshes" / "000000.ply"));
  EXPECT_TRUE(fs::exists(o.out_dir / "meshes" / "000001.ply"));
}

// A calibration of mirrored P matrices (import-calib's x-mirror) gives meshes
// in the data set's own frame on request: x negated, still facing out.
TEST_F(ReconstructTest, DatasetFrameMirrorsTheMeshBackAndKeepsItFacingOut) {
  core::Rig rig = core::ReadCalibJson(capture() / "truth" / "calib.json");
  rig.mirrored_x = true;
  const fs::path calib = dir_->path() / "mirrored_calib.json";
  core::WriteCalibJson(rig, calib);
  EXPECT_TRUE(core::ReadCalibJson(calib).mirrored_x);
  ReconstructOptions plain = Options(capture() / "truth" / "masks", "out_plain");
  plain.frames = "0:1";
  plain.calib_path = calib;
  ReconstructOptions back = plain;
  back.out_dir = dir_->path() / "out_dataset";
  back.dataset_frame = true;
  Reconstruct(plain);
  Reconstruct(back);
  const mesh::Mesh a = mesh::ReadPly(plain.out_dir / "meshes" / "000000.ply");
  const mesh::Mesh b = mesh::ReadPly(back.out_dir / "meshes" / "000000.ply");
  ASSERT_EQ(a.positions.size(), b.positions.size());
  ASSERT_GT(a.num_triangles(), 100);
  for (size_t i = 0; i < a.positions.size(); ++i) {
    EXPECT_EQ(b.positions[i], Eigen::Vector3f(-a.positions[i].x(), a.positions[i].y(),
                                              a.positions[i].z()));
  }
  EXPECT_GT(mesh::SignedVolume(a), 0);
  EXPECT_NEAR(mesh::SignedVolume(b), mesh::SignedVolume(a), 1e-9);
  EXPECT_TRUE(mesh::AnalyzeTopology(b).IsClosedManifold());
}

TEST(ParseBoxTest, GoodAndBad) {
  const Box b = ParseBox("-1,-1.5,0,1,1.5,2.2");
  EXPECT_DOUBLE_EQ(b.min.y(), -1.5);
  EXPECT_DOUBLE_EQ(b.max.z(), 2.2);
  core::ExpectInputError([] { ParseBox("1,2,3"); }, "x0,y0,z0,x1,y1,z1");
  core::ExpectInputError([] { ParseBox("0,0,0,1,1,x"); }, "x0,y0,z0,x1,y1,z1");
  core::ExpectInputError([] { ParseBox("0,0,0,1,-1,1"); }, "y0 < y1");
}

}  // namespace
}  // namespace studio4d::hull
