// The live frame graph on a tiny synthetic capture replayed from memory: a
// rate it keeps up with drops nothing and delivers every frame in order; a
// rate it cannot keep up with drops frames instead of queueing them; the
// half-resolution model stays close to the truth; a Bayer take read raw
// gives the colour take's masks.
#include "studio4d/pipeline/live.h"

#include <thread>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"
#include "studio4d/eval/mesh_distance.h"
#include "studio4d/mesh/mesh_io.h"
#include "studio4d/segment/mask_metrics.h"
#include "studio4d/synth/studio.h"

namespace fs = std::filesystem;

namespace studio4d::pipeline {
namespace {

fs::path WriteTinyCapture(synth::ImageFormat format) {
  // An object, not a leaked pointer: its destructor at exit removes the
  // folder, which every run of this test would otherwise leave in /tmp.
  static core::TempDir dir;
  synth::SynthOptions options;
  options.preset = synth::Preset::kTiny;
  options.frames = 4;
  options.calibration_frames = 4;
  options.background_frames = 3;
  options.format = format;
  const fs::path path =
      dir.path() / (format == synth::ImageFormat::kBayerPng ? "bayer" : "capture");
  synth::SyntheticStudio(options).WriteCapture(path);
  return path;
}

// A tiny capture (5 cameras at 320x240, 4 frames), written once.
const fs::path& TinyCapture() {
  static const fs::path path = WriteTinyCapture(synth::ImageFormat::kPng);
  return path;
}
// The same scene as raw RGGB mosaics.
const fs::path& TinyBayerCapture() {
  static const fs::path path = WriteTinyCapture(synth::ImageFormat::kBayerPng);
  return path;
}

struct Studio {
  capture::CaptureInfo capture;
  std::unique_ptr<capture::ImageFolderSource> take;
  std::unique_ptr<FrameProcessor> processor;
};

Studio OpenStudio(FrameProcessorOptions options, const fs::path& root = TinyCapture()) {
  Studio s;
  s.capture = capture::OpenCapture(root, {});
  const core::Rig calib = core::ReadCalibJson(TinyCapture() / "truth" / "calib.json");
  core::Rig rig;
  for (const std::string& name : s.capture.cameras)
    rig.cameras.push_back(calib.Get(name));
  std::vector<std::vector<cv::Mat>> backgrounds(rig.size());
  const capture::ImageFolderSource bg(s.capture, capture::FrameKind::kBackground,
                                      options.raw_rggb);
  for (int index : s.capture.background_indices) {
    const capture::FrameSet set = bg.Read(index);
    for (int c = 0; c < rig.size(); ++c) backgrounds[c].push_back(set.images[c]);
  }
  hull::Box box;
  for (int a = 0; a < 3; ++a) {
    box.min[a] = s.capture.volume->min[a];
    box.max[a] = s.capture.volume->max[a];
  }
  options.hull.bbox = box;
  s.take = std::make_unique<capture::ImageFolderSource>(
      s.capture, capture::FrameKind::kTake, options.raw_rggb);
  s.processor = std::make_unique<FrameProcessor>(rig, std::move(backgrounds), options);
  return s;
}

FrameProcessorOptions TinyLive() {
  FrameProcessorOptions o = LiveProcessorDefaults();
  o.hull.voxel_size = 0.02;  // the tiny preset's actor is small in 160x120 images
  return o;
}

TEST(LiveTest, ARateItKeepsUpWithDropsNothingAndKeepsTheOrder) {
  Studio s = OpenStudio(TinyLive());
  ReplaySource source(*s.take, s.take->indices(), /*fps=*/5, /*loop=*/true,
                      /*seconds=*/1.6);
  std::vector<int64_t> sequences;
  std::vector<int> indices;
  LiveOptions options;
  options.threads = 2;
  const LiveReport report =
      RunLive(*s.processor, source, options, [&](LiveOutput& output) {
        sequences.push_back(output.sequence);
        indices.push_back(output.index);
        // Each model is a coloured mesh, encoded as GLB.
        EXPECT_EQ(output.glb.compare(0, 4, "glTF"), 0);
        ASSERT_NE(output.result, nullptr);
        EXPECT_GT(output.result->mesh.num_triangles(), 100);
        EXPECT_TRUE(output.result->mesh.has_colors());
      });
  EXPECT_EQ(report.frames_offered, 8);  // 1.6 s at 5 fps, the 4 frames twice
  EXPECT_EQ(report.frames_dropped, 0);
  EXPECT_EQ(report.frames_done, 8);
  EXPECT_EQ(sequences, (std::vector<int64_t>{0, 1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(indices, (std::vector<int>{0, 1, 2, 3, 0, 1, 2, 3}));
  EXPECT_NEAR(report.fps_achieved, 5.0, 0.6);
  EXPECT_GT(report.latency.median_ms, 0);
  EXPECT_GE(report.latency.p95_ms, report.latency.median_ms);
  EXPECT_GE(report.latency.max_ms, report.latency.p95_ms);
  ASSERT_EQ(report.stages.size(), 6u);
  EXPECT_EQ(report.stages[0].first, "segment");
  EXPECT_GT(report.stages[0].second.median_ms, 0);
  const std::string json = report.ToJson(R"({"paced_fps": 5})");
  for (const char* key : {"\"fps_offered\"", "\"fps_achieved\"", "\"frames_dropped\"",
                          "\"latency_ms\"", "\"p95\"", "\"stage_ms\"", "\"paced_fps\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
}

TEST(LiveTest, FramesArrivingWhileThePipelineIsFullAreDropped) {
  Studio s = OpenStudio(TinyLive());
  // 1000 fps is far beyond two cores: most frames must be dropped at once,
  // not queued (the latency stays that of one frame's work).
  ReplaySource source(*s.take, s.take->indices(), 1000, true, 0.2);
  LiveOptions options;
  options.threads = 2;
  options.max_in_flight = 1;
  int64_t last = -1;
  const LiveReport report = RunLive(*s.processor, source, options, [&](LiveOutput& o) {
    EXPECT_EQ(o.sequence, last + 1);  // consecutive over the frames taken in
    last = o.sequence;
  });
  EXPECT_EQ(report.frames_offered, 200);
  EXPECT_GT(report.frames_dropped, 100);
  EXPECT_EQ(report.frames_done + report.frames_dropped + report.frames_failed,
            report.frames_offered);
  EXPECT_EQ(last + 1, report.frames_done);
  // With one frame in flight a frame waits for nobody: its latency is its
  // own work, not a queue's.
  EXPECT_LT(report.latency.max_ms, 3 * report.stages.back().second.max_ms + 50);
}

// Half-resolution images (the live default) against full resolution, both
// against the synthetic truth: the surface moves little.
TEST(LiveTest, HalfResolutionModelsStayCloseToTheTruth) {
  FrameProcessorOptions full = TinyLive();
  full.downscale = 1;
  Studio half_studio = OpenStudio(TinyLive());
  Studio full_studio = OpenStudio(full);
  EXPECT_EQ(half_studio.processor->processing_rig().cameras[0].width, 160);
  const capture::FrameSet frame = half_studio.take->Read(1);
  const FrameResult half = half_studio.processor->Process(frame);
  const FrameResult whole = full_studio.processor->Process(frame);
  ASSERT_TRUE(half.ok && !half.empty);
  ASSERT_TRUE(whole.ok && !whole.empty);
  const mesh::Mesh truth =
      mesh::ReadMeshFile(TinyCapture() / "truth" / "meshes" / "000001.ply");
  const double half_mm = 1000 * eval::Chamfer(half.mesh, truth).mean();
  const double full_mm = 1000 * eval::Chamfer(whole.mesh, truth).mean();
  // Measured: full 9.3 mm, half 16.5 mm. The tiny preset's pixels are about
  // 1 cm on the actor at full size, 2 cm at half (160x120 images): the error
  // follows the pixel. The studio preset's half size (812x618) has pixels
  // of about 5 mm (docs/live.md has its figures).
  EXPECT_LT(half_mm, 2.0 * full_mm) << "half " << half_mm << " full " << full_mm;
  EXPECT_LT(half_mm, 20.0);
  std::printf("chamfer to the truth: full resolution %.2f mm, half %.2f mm\n", full_mm,
              half_mm);
}

// A Bayer take replayed raw: a third of the bytes in memory, each RGGB quad
// one half-size pixel. Its masks and models against the same scene stored
// in colour and halved by blocks, and against the truth.
TEST(LiveTest, RawMosaicsGiveTheColourTakesMasksAndModels) {
  FrameProcessorOptions raw_options = TinyLive();
  raw_options.keep_masks = true;
  FrameProcessorOptions colour_options = raw_options;
  raw_options.raw_rggb = true;
  Studio raw = OpenStudio(raw_options, TinyBayerCapture());
  Studio colour = OpenStudio(colour_options);
  ASSERT_TRUE(HalvesRawMosaics(raw.processor->rig(), 2));
  EXPECT_FALSE(HalvesRawMosaics(raw.processor->rig(), 1));

  const ReplaySource raw_replay(*raw.take, {0, 1}, 25, false, 0);
  const ReplaySource colour_replay(*colour.take, {0, 1}, 25, false, 0);
  EXPECT_EQ(3 * raw_replay.bytes(), colour_replay.bytes());

  const int nc = raw.processor->rig().size();
  double worst_f1 = 1, worst_truth_f1 = 1, colour_truth_f1 = 1;
  double mean_truth_f1 = 0, mean_colour_truth_f1 = 0;
  for (int index : {0, 1, 2, 3}) {
    const capture::FrameSet mosaics = raw.take->Read(index);
    ASSERT_EQ(mosaics.bayer, capture::Bayer::kRGGB);
    ASSERT_EQ(mosaics.images[0].type(), CV_8UC1);
    const FrameResult a = raw.processor->Process(mosaics);
    const FrameResult b = colour.processor->Process(colour.take->Read(index));
    ASSERT_TRUE(a.ok && !a.empty && b.ok && !b.empty);
    for (int c = 0; c < nc; ++c) {
      const cv::Mat truth = core::ReadGrayImage(TinyCapture() / "truth" / "masks" /
                                                colour.capture.cameras[c] /
                                                fmt::format("{:06d}.png", index));
      cv::Mat truth_half;
      cv::resize(truth, truth_half, a.masks[c].size(), 0, 0, cv::INTER_AREA);
      cv::threshold(truth_half, truth_half, 127, 255, cv::THRESH_BINARY);
      worst_f1 = std::min(worst_f1, segment::CompareMasks(a.masks[c], b.masks[c]).f1);
      worst_truth_f1 =
          std::min(worst_truth_f1, segment::CompareMasks(a.masks[c], truth_half).f1);
      colour_truth_f1 =
          std::min(colour_truth_f1, segment::CompareMasks(b.masks[c], truth_half).f1);
      mean_truth_f1 += segment::CompareMasks(a.masks[c], truth_half).f1 / (4 * nc);
      mean_colour_truth_f1 += segment::CompareMasks(b.masks[c], truth_half).f1 / (4 * nc);
    }
    if (index == 1) {
      const mesh::Mesh truth =
          mesh::ReadMeshFile(TinyCapture() / "truth" / "meshes" / "000001.ply");
      const double raw_mm = 1000 * eval::Chamfer(a.mesh, truth).mean();
      const double colour_mm = 1000 * eval::Chamfer(b.mesh, truth).mean();
      std::printf("chamfer to the truth, frame 1: raw quads %.2f mm, colour %.2f mm\n",
                  raw_mm, colour_mm);
      EXPECT_LT(raw_mm, 1.15 * colour_mm + 1.0);
      // The quads' colours are the colour take's: the actor's mean vertex
      // colour per channel agrees (a swap of R and B would not).
      const auto mean_colour = [](const mesh::Mesh& m) {
        Eigen::Vector3f sum = Eigen::Vector3f::Zero();
        for (const Eigen::Vector3f& c : m.colors) sum += c;
        return Eigen::Vector3f(sum / static_cast<float>(m.colors.size()));
      };
      const Eigen::Vector3f ca = mean_colour(a.mesh), cb = mean_colour(b.mesh);
      std::printf("mean vertex colour: raw %.3f %.3f %.3f, colour %.3f %.3f %.3f\n",
                  ca.x(), ca.y(), ca.z(), cb.x(), cb.y(), cb.z());
      EXPECT_LT((ca - cb).cwiseAbs().maxCoeff(), 0.02f);
    }
  }
  std::printf(
      "worst mask F1: raw against colour %.4f; against the truth raw %.4f, colour %.4f; "
      "mean against the truth raw %.4f, colour %.4f\n",
      worst_f1, worst_truth_f1, colour_truth_f1, mean_truth_f1, mean_colour_truth_f1);
  // Measured: 0.939 worst against the colour take; against the truth mean
  // 0.968 raw, 0.972 colour (at 160x120 a mask's outline is most of it; a
  // quad's R and B are one sample each, noisier than a block's mean of four).
  EXPECT_GE(worst_f1, 0.92);
  EXPECT_GE(mean_truth_f1, mean_colour_truth_f1 - 0.01);
}

// Bayer cameras against a capture's colour backgrounds (`live --cameras`
// with backgrounds extracted in colour, already white-balanced): the
// processor balances the raw quads with the rig's gains, and the masks are
// the colour take's. The raw take here is the synthetic one, whose sensors
// need no balance; the gains are applied to the mosaics first and the
// processor takes them out again.
TEST(LiveTest, RawCamerasAgainstColourBackgroundsKeepTheMasks) {
  FrameProcessorOptions colour_options = TinyLive();
  colour_options.keep_masks = true;
  Studio colour = OpenStudio(colour_options);
  const int nc = colour.processor->rig().size();
  const auto backgrounds = [&] {
    std::vector<std::vector<cv::Mat>> images(nc);
    const capture::ImageFolderSource bg(colour.capture, capture::FrameKind::kBackground);
    for (int index : colour.capture.background_indices) {
      const capture::FrameSet set = bg.Read(index);
      for (int c = 0; c < nc; ++c) images[c].push_back(set.images[c]);
    }
    return images;
  };
  // The sensors' own colour: R and B off by a fifth and a quarter, which the
  // rig's gains (RIG.json's white balance) undo.
  const std::array<double, 3> sensor_rgb = {0.8, 1.0, 1.25};
  FrameProcessorOptions balanced_options = colour.processor->options();
  balanced_options.raw_rggb = true;
  FrameProcessorOptions unbalanced_options = balanced_options;
  balanced_options.raw_gains_rgb.assign(nc, {1 / sensor_rgb[0], 1.0, 1 / sensor_rgb[2]});
  const FrameProcessor balanced(colour.processor->rig(), backgrounds(), balanced_options);
  const FrameProcessor unbalanced(colour.processor->rig(), backgrounds(),
                                  unbalanced_options);
  const capture::ImageFolderSource mosaics(capture::OpenCapture(TinyBayerCapture(), {}),
                                           capture::FrameKind::kTake, /*raw=*/true);
  double worst_f1 = 1, unbalanced_worst_f1 = 1;
  for (int index : {1, 2}) {
    capture::FrameSet frame = mosaics.Read(index);
    for (cv::Mat& m : frame.images) {
      // RGGB: R at even rows and columns, B at odd ones.
      for (int y = 0; y < m.rows; ++y) {
        for (int x = 0; x < m.cols; ++x) {
          const int channel = y % 2 == 0 ? (x % 2 == 0 ? 0 : 1) : (x % 2 == 0 ? 1 : 2);
          m.at<uint8_t>(y, x) =
              cv::saturate_cast<uint8_t>(m.at<uint8_t>(y, x) * sensor_rgb[channel]);
        }
      }
    }
    const FrameResult a = balanced.Process(frame);
    const FrameResult u = unbalanced.Process(frame);
    const FrameResult b = colour.processor->Process(colour.take->Read(index));
    ASSERT_TRUE(a.ok && !a.empty && b.ok && !b.empty);
    for (int c = 0; c < nc; ++c) {
      worst_f1 = std::min(worst_f1, segment::CompareMasks(a.masks[c], b.masks[c]).f1);
      unbalanced_worst_f1 =
          u.ok && !u.empty ? std::min(unbalanced_worst_f1,
                                      segment::CompareMasks(u.masks[c], b.masks[c]).f1)
                           : 0.0;
    }
  }
  // Measured: 0.958 balanced; 0.053 without the gains (the colours' shift is
  // beyond what the exposure compensation takes for a camera's gain).
  std::printf("worst mask F1 against the colour take: balanced %.4f, unbalanced %.4f\n",
              worst_f1, unbalanced_worst_f1);
  EXPECT_GE(worst_f1, 0.92);
}

// A source whose images do not fit the calibration (a camera of another
// size): the run ends with the user-facing error, not a crash.
class WrongSizeSource : public LiveSource {
 public:
  explicit WrongSizeSource(std::vector<std::string> cameras)
      : cameras_(std::move(cameras)) {}
  const std::vector<std::string>& cameras() const override { return cameras_; }
  double fps() const override { return 100; }
  void Run(const Offer& offer, const std::function<bool()>& stop) override {
    capture::FrameSet set;
    set.images.assign(cameras_.size(), cv::Mat(10, 10, CV_8UC3, cv::Scalar::all(0)));
    set.errors.resize(cameras_.size());
    for (int k = 0; k < 50 && !stop(); ++k) {
      set.index = k;
      offer(set, LiveClock::now());
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

 private:
  std::vector<std::string> cameras_;
};

TEST(LiveTest, TrackedRegionsSegmentLessAndKeepTheMasks) {
  // Full-size images (320x240), where a region around the actor is about a
  // third of the image: the frames after the first are segmented there only,
  // each camera's every third image whole (the cameras in turn), and the
  // masks are the whole images'.
  FrameProcessorOptions tracked = TinyLive();
  tracked.downscale = 1;
  tracked.keep_masks = true;
  tracked.track_regions = true;
  tracked.region_refresh_frames = 3;
  FrameProcessorOptions whole = tracked;
  whole.track_regions = false;
  const Studio a = OpenStudio(tracked), b = OpenStudio(whole);
  const int nc = a.processor->rig().size();
  std::vector<int> within;
  double worst_f1 = 1;
  for (int k = 0; k < 8; ++k) {
    const capture::FrameSet frame = a.take->Read(a.capture.frame_indices[k % 4]);
    const FrameResult ra = a.processor->Process(frame), rb = b.processor->Process(frame);
    ASSERT_TRUE(ra.ok && rb.ok);
    within.push_back(ra.cameras_within_region);
    EXPECT_EQ(rb.cameras_within_region, 0);
    for (int c = 0; c < nc; ++c)
      worst_f1 = std::min(worst_f1, segment::CompareMasks(ra.masks[c], rb.masks[c]).f1);
  }
  std::printf(
      "cameras segmented within a region, frame by frame: %s; worst F1 against "
      "whole images %.5f\n",
      fmt::format("{}", fmt::join(within, " ")).c_str(), worst_f1);
  // Frame 0 whole (no silhouette yet); then frame k segments camera c whole
  // when k - c is a multiple of 3.
  EXPECT_EQ(within[0], 0);
  for (int k = 1; k < 8; ++k) {
    int whole_cameras = 0;
    for (int c = 0; c < nc; ++c) whole_cameras += (k - c) % 3 == 0;
    EXPECT_EQ(within[k], nc - whole_cameras) << k;
  }
  EXPECT_GE(worst_f1, 0.995);
}

TEST(LiveTest, AFrameThatDoesNotFitTheCalibrationEndsTheRunWithItsError) {
  Studio s = OpenStudio(TinyLive());
  WrongSizeSource source(s.capture.cameras);
  LiveOptions options;
  options.threads = 2;
  core::ExpectInputError([&] { RunLive(*s.processor, source, options); },
                         "but the calibration says");
}

}  // namespace
}  // namespace studio4d::pipeline
