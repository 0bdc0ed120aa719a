// End-to-end `reconstruct` on a tiny synthetic capture written to disk: files,
// report, watertight meshes, and the bad inputs of the issue (a missing mask,
// a mask of the wrong size, a camera unknown to the calibration, an empty
// hull) as clear errors or flagged frames, never a crash.
#include "studio4d/pipeline/reconstruct.h"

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

namespace studio4d::pipeline {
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
  o.cleanup.smooth_iterations = 5;
  o.cleanup.target_triangles = 2000;
  const ReconstructReport report = Reconstruct(o);
  ASSERT_EQ(report.frames.size(), 1u);
  const FrameReport& frame = report.frames[0];
  EXPECT_EQ(frame.index, 1);
  // The target, or the fewest triangles that keep the mesh closed, said so
  // (this 3 cm hull of 7,000 triangles pinches near 2,000).
  const int after = frame.triangles_after_decimation;
  if (after > 2000) {
    EXPECT_LT(after, 3000);
    ASSERT_FALSE(frame.warnings.empty());
    EXPECT_NE(frame.warnings[0].find("--decimate 2000: stopped at"), std::string::npos)
        << frame.warnings[0];
  }
  EXPECT_TRUE(frame.topology.IsClosedManifold());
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
  o.hull.bbox = hull::Box{Eigen::Vector3d(-1.5, -1.5, 0), Eigen::Vector3d(1.5, 1.5, 2.2)};
  const ReconstructReport report = Reconstruct(o);
  ASSERT_EQ(report.frames.size(), 3u);
  EXPECT_EQ(report.empty_frames, 1);
  EXPECT_TRUE(report.frames[0].empty);
  EXPECT_FALSE(fs::exists(o.out_dir / "meshes" / "000000.ply"));
  EXPECT_TRUE(fs::exists(o.out_dir / "meshes" / "000001.ply"));
}

// Every mask of every frame through `edit` (a copy of the truth masks).
template <typename Edit>
fs::path EditMasks(const fs::path& masks, Edit&& edit) {
  for (const auto& camera : fs::directory_iterator(masks)) {
    for (const auto& file : fs::directory_iterator(camera.path())) {
      cv::Mat m = cv::imread(file.path().string(), cv::IMREAD_GRAYSCALE);
      edit(m);
      cv::imwrite(file.path().string(), m);
    }
  }
  return masks;
}

int CountFiles(const fs::path& dir) {
  if (!fs::exists(dir)) return 0;
  return static_cast<int>(std::distance(fs::directory_iterator(dir), {}));
}

TEST_F(ReconstructTest, RerunWithAnEmptyHullLeavesNoMeshOfTheFirstRun) {
  ReconstructOptions o = Options(capture() / "truth" / "masks", "out_rerun");
  Reconstruct(o);
  ASSERT_EQ(CountFiles(o.out_dir / "meshes"), 6);  // 3 frames, PLY and GLB
  o.masks_dir = EditMasks(CopyMasks("masks_all_off"), [](cv::Mat& m) { m = 0; });
  const ReconstructReport report = Reconstruct(o);
  EXPECT_EQ(report.empty_frames, 3);
  EXPECT_EQ(CountFiles(o.out_dir / "meshes"), 0);
  const auto j =
      nlohmann::json::parse(core::ReadTextFile(o.out_dir / "reconstruct.json"));
  EXPECT_EQ(j["empty_frames"].get<int>(), 3);
}

TEST_F(ReconstructTest, OutNamingAFileIsAUserError) {
  const fs::path file = dir_->path() / "a_file.txt";
  core::WriteFileAtomic(file, "keep\n");
  ReconstructOptions o = Options(capture() / "truth" / "masks", "unused");
  o.out_dir = file;
  core::ExpectInputError([&] { Reconstruct(o); }, "not a folder");
  EXPECT_EQ(core::ReadTextFile(file), "keep\n");
}

TEST_F(ReconstructTest, AFailedRunLeavesNoFolderAndTheLastRunIntact) {
  const fs::path masks = CopyMasks("masks_bad_late");
  const cv::Mat m = cv::imread((masks / "cam03" / "000002.png").string(), 0);
  cv::Mat half;
  cv::resize(m, half, cv::Size(m.cols / 2, m.rows / 2));
  cv::imwrite((masks / "cam03" / "000002.png").string(), half);
  ReconstructOptions o = Options(masks, "out_failed");
  core::ExpectInputError([&] { Reconstruct(o); }, "cam03");
  EXPECT_FALSE(fs::exists(o.out_dir)) << "a failed first run leaves nothing";
  // Over a good run: its meshes stay as they were.
  ReconstructOptions good = Options(capture() / "truth" / "masks", "out_failed");
  Reconstruct(good);
  const std::string before = core::ReadTextFile(o.out_dir / "meshes" / "000000.ply");
  core::ExpectInputError([&] { Reconstruct(o); }, "cam03");
  EXPECT_EQ(core::ReadTextFile(o.out_dir / "meshes" / "000000.ply"), before);
  EXPECT_EQ(CountFiles(o.out_dir), 2) << "meshes/ and reconstruct.json, no staging left";
}

TEST_F(ReconstructTest, ViewCountsNoRigCanMeetAreUserErrors) {
  ReconstructOptions o = Options(capture() / "truth" / "masks", "out_views");
  o.hull.min_views = 6;  // the tiny rig has 5 cameras
  core::ExpectInputError([&] { Reconstruct(o); }, "--min-views 6 is more than the 5");
  o.hull.min_views = 2;
  o.hull.max_missing = 5;
  core::ExpectInputError([&] { Reconstruct(o); }, "--max-missing 5");
  EXPECT_FALSE(fs::exists(o.out_dir));
}

TEST_F(ReconstructTest, ZeroOneMasksAreReadWithAWarningAndStrictFailsOnIt) {
  const fs::path masks =
      EditMasks(CopyMasks("masks_01"), [](cv::Mat& m) { m = m / 255; });
  ReconstructOptions o = Options(masks, "out_01");
  const ReconstructReport report = Reconstruct(o);
  EXPECT_EQ(report.empty_frames, 0);
  ASSERT_FALSE(report.frames[0].warnings.empty());
  EXPECT_NE(report.frames[0].warnings[0].find("only 0 and 1"), std::string::npos);
  o.strict = true;
  core::ExpectInputError([&] { Reconstruct(o); }, "--strict");
}

TEST_F(ReconstructTest, StrictFailsOnAnEmptyFrame) {
  ReconstructOptions o = Options(
      EditMasks(CopyMasks("masks_strict_off"), [](cv::Mat& m) { m = 0; }), "out_strict");
  o.hull.bbox = hull::Box{Eigen::Vector3d(-1.5, -1.5, 0), Eigen::Vector3d(1.5, 1.5, 2.2)};
  o.strict = true;
  core::ExpectInputError([&] { Reconstruct(o); }, "3 empty frame(s)");
}

TEST_F(ReconstructTest, AllOffMasksGiveEmptyFramesThatSayWhy) {
  ReconstructOptions o =
      Options(EditMasks(CopyMasks("masks_off"), [](cv::Mat& m) { m = 0; }), "out_off");
  const ReconstructReport report = Reconstruct(o);  // automatic box: nothing to find
  EXPECT_EQ(report.empty_frames, 3);
  EXPECT_EQ(CountFiles(o.out_dir / "meshes"), 0);
}

TEST_F(ReconstructTest, AllOnMasksGiveTheBoxCutAndFlagged) {
  ReconstructOptions o =
      Options(EditMasks(CopyMasks("masks_on"), [](cv::Mat& m) { m = 255; }), "out_on");
  o.frames = "0:1";
  o.hull.bbox =
      hull::Box{Eigen::Vector3d(-0.5, -0.5, 0.2), Eigen::Vector3d(0.5, 0.5, 1.2)};
  const ReconstructReport report = Reconstruct(o);
  ASSERT_EQ(report.frames.size(), 1u);
  EXPECT_FALSE(report.frames[0].empty);
  EXPECT_TRUE(report.frames[0].hull.touches_bbox);
  EXPECT_TRUE(report.frames[0].topology.IsClosedManifold());
  ASSERT_FALSE(report.frames[0].warnings.empty());
  EXPECT_NE(report.frames[0].warnings.back().find("box"), std::string::npos);
}

TEST_F(ReconstructTest, ABoxThatCutsTheActorSetsTouchesBbox) {
  ReconstructOptions o = Options(capture() / "truth" / "masks", "out_cut");
  // Waist height: the legs are below the box.
  o.hull.bbox =
      hull::Box{Eigen::Vector3d(-1.5, -1.5, 0.9), Eigen::Vector3d(1.5, 1.5, 2.3)};
  const ReconstructReport report = Reconstruct(o);
  for (const FrameReport& f : report.frames) {
    EXPECT_TRUE(f.hull.touches_bbox) << "frame " << f.index;
    EXPECT_FALSE(f.warnings.empty()) << "frame " << f.index;
  }
  const auto j =
      nlohmann::json::parse(core::ReadTextFile(o.out_dir / "reconstruct.json"));
  EXPECT_TRUE(j["frames"][0]["hull"]["touches_bbox"].get<bool>());
}

TEST_F(ReconstructTest, AnActorOutsideTheBoxGivesEmptyFrames) {
  ReconstructOptions o = Options(capture() / "truth" / "masks", "out_outside");
  // A corner of the studio the actor never reaches (seen by every camera).
  o.hull.bbox =
      hull::Box{Eigen::Vector3d(-1.0, -1.0, 1.5), Eigen::Vector3d(-0.6, -0.6, 1.9)};
  const ReconstructReport report = Reconstruct(o);
  EXPECT_EQ(report.empty_frames, 3);
}

TEST_F(ReconstructTest, DecimationKeepsTheMeshClosedOrStopsAndSaysSo) {
  ReconstructOptions o = Options(capture() / "truth" / "masks", "out_decimate");
  o.hull.voxel_size = 0.02;
  o.cleanup.target_triangles = 100;
  const ReconstructReport report = Reconstruct(o);
  EXPECT_EQ(report.non_watertight_frames, 0);
  int stopped = 0;
  for (const FrameReport& f : report.frames) {
    EXPECT_TRUE(f.topology.IsClosedManifold()) << f.topology.ToString();
    // Above the target either for the simplifier's error bound (silent, as
    // before) or for the topology, which is said.
    for (const std::string& w : f.warnings) {
      stopped += w.find("--decimate 100: stopped at") != std::string::npos;
    }
  }
  // At 2 cm this actor does not survive 100 triangles whole (measured: it
  // pinched into non-manifold edges and pieces before the fix).
  EXPECT_GT(stopped, 0);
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

}  // namespace
}  // namespace studio4d::pipeline
