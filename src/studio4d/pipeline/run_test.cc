// The one-command run on a tiny synthetic capture: every output there and
// consistent, reruns leave nothing stale, bad frames are skipped and named.
#include "studio4d/pipeline/run.h"

#include <algorithm>
#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"
#include "studio4d/eval/mesh_distance.h"
#include "studio4d/mesh/gltf.h"
#include "studio4d/mesh/mesh_io.h"
#include "studio4d/synth/studio.h"

namespace fs = std::filesystem;

namespace studio4d::pipeline {
namespace {

// A tiny capture (5 cameras at 320x240, 4 frames), written once.
const fs::path& TinyCapture() {
  // An object, not a leaked pointer: its destructor at exit removes the
  // folder, which every run of this test would otherwise leave in /tmp.
  static core::TempDir dir;
  static const fs::path path = [] {
    synth::SynthOptions options;
    options.preset = synth::Preset::kTiny;
    options.frames = 4;
    options.calibration_frames = 4;
    options.background_frames = 3;
    synth::SyntheticStudio(options).WriteCapture(dir.path() / "capture");
    return dir.path() / "capture";
  }();
  return path;
}

RunOptions TinyRun(const fs::path& out) {
  RunOptions options;
  options.capture_dir = TinyCapture();
  options.calib_path = TinyCapture() / "truth" / "calib.json";
  options.out_dir = out;
  options.threads = 2;
  options.processor.hull.voxel_size = 0.02;
  return options;
}

nlohmann::json ReadJson(const fs::path& path) {
  return nlohmann::json::parse(core::ReadTextFile(path));
}

TEST(RunTest, WritesATexturedSequenceWithItsReports) {
  core::TempDir out;
  std::vector<int> progress;
  const RunReport report =
      RunPipeline(TinyRun(out.path()), [&](const RunFrame& f, int done, int total) {
        progress.push_back(f.index);
        EXPECT_EQ(total, 4);
        EXPECT_EQ(done, static_cast<int>(progress.size()));
      });
  EXPECT_EQ(progress, (std::vector<int>{0, 1, 2, 3}));  // written in frame order
  EXPECT_EQ(report.frames_done, 4);
  EXPECT_EQ(report.frames_skipped, 0);
  const Workspace ws(out.path());
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(fs::exists(ws.MeshPath(i))) << i;
    const mesh::Mesh m = mesh::ReadGltf(ws.MeshPath(i));
    EXPECT_TRUE(m.has_texture());
    EXPECT_GT(m.num_triangles(), 1000);
    EXPECT_TRUE(report.frames[i].watertight);
  }
  const nlohmann::json seq = ReadJson(ws.SequencePath());
  EXPECT_EQ(seq["format"], "studio4d-sequence");
  EXPECT_EQ(seq["fps"], 25.0);
  ASSERT_EQ(seq["frames"].size(), 4u);
  EXPECT_EQ(seq["frames"][2]["file"], "meshes/000002.glb");
  EXPECT_EQ(seq["frames"][2]["bytes"].get<int64_t>(),
            static_cast<int64_t>(fs::file_size(ws.MeshPath(2))));
  EXPECT_EQ(seq["cameras"].size(), 5u);
  EXPECT_LT(seq["bbox"]["min"][2].get<double>(), 0.1);  // the actor stands on the floor
  EXPECT_GT(seq["bbox"]["max"][2].get<double>(), 1.5);
  const nlohmann::json rep = ReadJson(ws.ReportJsonPath());
  EXPECT_EQ(rep["frames_done"], 4);
  EXPECT_GT(rep["frames"][0]["ms"]["texture"].get<double>(), 0);
  const std::string html = core::ReadTextFile(ws.ReportHtmlPath());
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_EQ(html.find("http://") == std::string::npos ||
                html.find("http://www.w3.org/2000/svg") != std::string::npos,
            true);
  EXPECT_TRUE(fs::exists(ws.CalibPath()));
  EXPECT_FALSE(fs::exists(ws.MasksDir()));  // masks stay in memory unless asked
}

TEST(RunTest, ARerunDescribesItselfOnly) {
  core::TempDir out;
  RunOptions options = TinyRun(out.path());
  options.save_masks = true;
  RunPipeline(options);
  const Workspace ws(out.path());
  ASSERT_TRUE(fs::exists(ws.MeshPath(3)));
  ASSERT_TRUE(fs::exists(ws.MaskPath("cam00", 3)));
  options.frames = "1:3";
  const RunReport again = RunPipeline(options);
  EXPECT_EQ(again.frames_done, 2);
  EXPECT_EQ(ws.MeshIndices(), (std::vector<int>{1, 2}));
  EXPECT_FALSE(fs::exists(ws.MaskPath("cam00", 3)));
  EXPECT_EQ(ReadJson(ws.SequencePath())["frames"].size(), 2u);
}

TEST(RunTest, ACorruptImageSkipsItsFrameAndTheRestIsDone) {
  core::TempDir dir;
  fs::copy(TinyCapture(), dir.path() / "capture", fs::copy_options::recursive);
  const fs::path bad = dir.path() / "capture" / "frames" / "cam02" / "000001.png";
  std::string bytes = core::ReadTextFile(bad);
  core::WriteFileAtomic(bad, bytes.substr(0, bytes.size() / 3));  // truncated
  RunOptions options = TinyRun(dir.path() / "out");
  options.capture_dir = dir.path() / "capture";
  const RunReport report = RunPipeline(options);
  EXPECT_EQ(report.frames_done, 3);
  EXPECT_EQ(report.frames_skipped, 1);
  EXPECT_FALSE(report.frames[1].ok);
  EXPECT_NE(report.frames[1].error.find("cam02"), std::string::npos);
  EXPECT_FALSE(fs::exists(Workspace(dir.path() / "out").MeshPath(1)));
  EXPECT_TRUE(fs::exists(Workspace(dir.path() / "out").MeshPath(2)));
}

TEST(RunTest, BadInputIsOneClearError) {
  core::TempDir dir;
  // --out names a file.
  core::WriteFileAtomic(dir.path() / "file", "x");
  core::ExpectInputError([&] { RunPipeline(TinyRun(dir.path() / "file")); },
                         "not a folder");
  // A camera lacks a frame: the camera and the frame are named.
  fs::copy(TinyCapture(), dir.path() / "capture", fs::copy_options::recursive);
  fs::remove(dir.path() / "capture" / "frames" / "cam01" / "000002.png");
  RunOptions options = TinyRun(dir.path() / "out");
  options.capture_dir = dir.path() / "capture";
  core::ExpectInputError([&] { RunPipeline(options); },
                         "camera 'cam01' lacks frames frame 2");
  // A calibration of other cameras.
  RunOptions wrong = TinyRun(dir.path() / "out2");
  wrong.processor.texturing.min_cos = 3;
  core::ExpectInputError([&] { RunPipeline(wrong); }, "min_cos");
}

}  // namespace
}  // namespace studio4d::pipeline

namespace studio4d::pipeline {
namespace {

TEST(RunTest, WithoutAFloorViewTheWorldFallsBackToACameraFrame) {
  core::TempDir dir;
  synth::SynthOptions options;
  options.preset = synth::Preset::kTiny;
  options.frames = 1;
  options.background_frames = 2;
  // 24 board poses of the tiny preset's 57: each camera still sees the board
  // in 3 or more of them (12 left cam00 with 2), in 7 s of chessboard
  // detection and calibration instead of 18.
  options.calibration_frames = 24;
  const synth::SyntheticStudio studio(options);
  studio.WriteCapture(dir.path() / "capture");
  // The last board pose lies on the floor and sets the world frame: gone.
  const capture::CaptureInfo info = capture::OpenCapture(dir.path() / "capture");
  const int floor = info.calibration_indices.back();
  for (int c = 0; c < info.num_cameras(); ++c) fs::remove(info.CalibrationPath(c, floor));
  RunOptions run;
  run.capture_dir = dir.path() / "capture";
  run.out_dir = dir.path() / "out";
  run.processor.hull.voxel_size = 0.02;
  run.processor.texture = TextureChoice::kOff;
  const RunReport report = RunPipeline(run);
  EXPECT_NE(report.calibration.find("camera cam00's frame"), std::string::npos)
      << report.calibration;
  EXPECT_EQ(report.frames_done, 1);
  EXPECT_FALSE(report.frames[0].empty);
  // A set-up warning (--strict fails on it), said again when a rerun reuses
  // the calibration.
  ASSERT_EQ(report.warnings.size(), 1u);
  EXPECT_NE(report.warnings[0].find("floor-board"), std::string::npos);
  const RunReport rerun = RunPipeline(run);
  EXPECT_TRUE(rerun.calibration_reused);
  EXPECT_EQ(rerun.warnings, report.warnings);
}

}  // namespace
}  // namespace studio4d::pipeline

namespace studio4d::pipeline {
namespace {

std::string Bytes(const fs::path& path) { return core::ReadTextFile(path); }

// With temporal stability a frame's texture depends on the one before: a run
// that stopped after frame 1 (its later outputs gone) continues from frame
// 1's saved state and ends where an uninterrupted run does.
TEST(RunTest, TemporalRunResumesFromTheSavedState) {
  core::TempDir dir;
  RunOptions options = TinyRun(dir.path() / "whole");
  options.processor.texturing.temporal_weight = 0.3;
  RunPipeline(options);
  options.out_dir = dir.path() / "resumed";
  RunPipeline(options);
  const Workspace whole(dir.path() / "whole"), resumed(dir.path() / "resumed");
  for (int i : {2, 3}) {
    fs::remove(resumed.MeshPath(i));
    fs::remove(resumed.RecordPath(i));
    fs::remove(resumed.StatePath(i));
  }
  fs::remove(resumed.SequencePath());
  const RunReport again = RunPipeline(options);
  EXPECT_EQ(again.frames_reused, 2);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(Bytes(whole.MeshPath(i)), Bytes(resumed.MeshPath(i))) << i;
    EXPECT_EQ(Bytes(whole.StatePath(i)), Bytes(resumed.StatePath(i))) << i;
  }
  EXPECT_EQ(Bytes(whole.SequencePath()), Bytes(resumed.SequencePath()));
  // Without frame 1's state frame 1 is redone, the same as before.
  fs::remove(resumed.StatePath(1));
  EXPECT_EQ(RunPipeline(options).frames_reused, 3);
  EXPECT_EQ(Bytes(whole.StatePath(1)), Bytes(resumed.StatePath(1)));
  EXPECT_EQ(Bytes(whole.MeshPath(1)), Bytes(resumed.MeshPath(1)));
}

// The same take as videos. Losslessly (FFV1 in .mkv) it gives the PNG take's
// meshes byte for byte: the frames are decoded whole and in step. As H.264
// (.mp4, libx264 through OpenCV, encoded from the very PNGs) it gives them
// within codec loss: at the tiny preset a pixel is about 13 mm at the actor,
// and the chroma blur moves silhouettes by about a pixel.
TEST(RunTest, AVideoTakeGivesThePngTakesMeshesWithinCodecLoss) {
  core::TempDir dir;
  const capture::CaptureInfo png_capture = capture::OpenCapture(TinyCapture());
  const fs::path mkv = dir.path() / "mkv";
  fs::create_directories(mkv / "frames");
  fs::copy(TinyCapture() / "capture.json", mkv / "capture.json");
  fs::copy(TinyCapture() / "background", mkv / "background", fs::copy_options::recursive);
  for (int c = 0; c < png_capture.num_cameras(); ++c) {
    std::vector<fs::path> images;
    for (int i : png_capture.frame_indices) images.push_back(png_capture.FramePath(c, i));
    capture::WriteVideo(mkv / "frames" / (png_capture.cameras[c] + ".mkv"), images, 25);
  }
  synth::SynthOptions synth_options;
  synth_options.preset = synth::Preset::kTiny;
  synth_options.frames = 4;
  synth_options.calibration_frames = 4;
  synth_options.background_frames = 3;
  synth_options.format = synth::ImageFormat::kMp4;
  synth::SyntheticStudio(synth_options).WriteCapture(dir.path() / "mp4");
  ASSERT_TRUE(fs::exists(dir.path() / "mp4" / "frames" / "cam00.mp4"));

  RunOptions png = TinyRun(dir.path() / "png_run");
  png.processor.texture = TextureChoice::kOff;
  RunOptions lossless = png, mp4 = png;
  lossless.capture_dir = mkv;
  lossless.out_dir = dir.path() / "mkv_run";
  mp4.capture_dir = dir.path() / "mp4";
  mp4.out_dir = dir.path() / "mp4_run";
  ASSERT_EQ(RunPipeline(png).frames_done, 4);
  ASSERT_EQ(RunPipeline(lossless).frames_done, 4);
  ASSERT_EQ(RunPipeline(mp4).frames_done, 4);
  double worst = 0, worst_p95 = 0, png_truth = 0, mp4_truth = 0;
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(Bytes(Workspace(png.out_dir).MeshPath(i)),
              Bytes(Workspace(lossless.out_dir).MeshPath(i)))
        << i;
    const mesh::Mesh a = mesh::ReadGltf(Workspace(png.out_dir).MeshPath(i));
    const mesh::Mesh b = mesh::ReadGltf(Workspace(mp4.out_dir).MeshPath(i));
    const mesh::Mesh truth = mesh::ReadMeshFile(png_capture.TruthMeshPath(i));
    const eval::ChamferReport between = eval::Chamfer(a, b);
    worst = std::max(worst, between.mean());
    worst_p95 = std::max({worst_p95, between.a_to_b_p95, between.b_to_a_p95});
    png_truth += eval::Chamfer(a, truth).mean() / 4;
    mp4_truth += eval::Chamfer(b, truth).mean() / 4;
  }
  std::printf(
      "mp4 vs png: worst frame's mean Chamfer %.1f mm (p95 %.1f mm); to the truth: png "
      "%.1f mm, mp4 %.1f mm\n",
      worst * 1e3, worst_p95 * 1e3, png_truth * 1e3, mp4_truth * 1e3);
  // Measured 9.8 mm (p95 40 mm), truth 10.4 vs 17.7 mm (2026-12-15): bounds
  // of one pixel at the actor on average, and a few at worst.
  EXPECT_LT(worst, 0.013);
  EXPECT_LT(worst_p95, 0.060);
  EXPECT_LT(mp4_truth, png_truth + 0.009);
}

}  // namespace
}  // namespace studio4d::pipeline
