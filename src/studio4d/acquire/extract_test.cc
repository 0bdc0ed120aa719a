// Extract on a recording written here: a known colour scene mosaicked to
// BayerRG8, one camera missing an instant, white balance gains applied, the
// capture folder readable by the pipeline's reader, nothing left on failure.
#include "studio4d/acquire/extract.h"

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"

namespace studio4d::acquire {
namespace {

namespace fs = std::filesystem;
using core::ExpectInputError;
using core::TempDir;

constexpr uint64_t kT0 = 1'700'000'000'000'000'000ull;
constexpr uint64_t kPeriodNs = 40'000'000;

// Four flat colour quadrants (BGR), brightness stepping with the frame so
// frames are told apart.
cv::Mat Scene(int frame) {
  cv::Mat bgr(48, 64, CV_8UC3);
  const int d = 2 * frame;
  bgr(cv::Rect(0, 0, 32, 24)).setTo(cv::Scalar(40 + d, 160, 60));   // green
  bgr(cv::Rect(32, 0, 32, 24)).setTo(cv::Scalar(200, 50 + d, 30));  // blue
  bgr(cv::Rect(0, 24, 32, 24)).setTo(cv::Scalar(30, 60, 90 + d));   // red
  bgr(cv::Rect(32, 24, 32, 24)).setTo(cv::Scalar(100 + d, 100, 100));
  return bgr;
}

// Two BayerRG8 cameras, 10 ticks; cam01 misses tick 4. White balance gains
// R, G, B = 1.5, 1, 1 on cam00.
void WriteRecording(const fs::path& dir, bool lose_index = false) {
  fs::create_directories(dir);
  RecordingInfo info;
  info.fps = 25;
  info.status = "complete";
  const StreamFormat format{64, 48, PixelFormat::kBayerRG8};
  for (int c = 0; c < 2; ++c) {
    RecordedCamera rc;
    rc.config.name = c == 0 ? "cam00" : "cam01";
    rc.config.id = rc.config.name;
    rc.config.pixel_format = format.pixel_format;
    if (c == 0) rc.config.white_balance = {1.5, 1.0, 1.0};
    rc.format = format;
    RawWriter writer(dir, rc.config.name, format);
    for (int k = 0; k < 10; ++k) {
      if (c == 1 && k == 4) continue;
      const cv::Mat mosaic = capture::MosaicRggb(Scene(k));
      FrameMeta meta;
      meta.frame_id = static_cast<uint64_t>(k + 1);
      meta.camera_time_ns = 1'000'000'000ull * (c + 1) + k * kPeriodNs;
      meta.host_time_ns = kT0 + k * kPeriodNs + 3'000'000 + 100'000 * c;
      meta.dropped_before = (c == 1 && k == 5) ? 1 : 0;
      ASSERT_EQ(writer.Append(meta, mosaic.data, mosaic.total()), RawWriter::Result::kOk);
      ++rc.frames;
    }
    info.cameras.push_back(rc);
  }
  WriteRecordingJson(dir, info);
  if (lose_index) fs::resize_file(IndexPath(dir, "cam00"), sizeof(IndexHeader));
}

// Mean BGR of a quadrant, away from its edges (where debayering blends).
cv::Scalar Quadrant(const cv::Mat& bgr, int qx, int qy) {
  return cv::mean(bgr(cv::Rect(qx * 32 + 6, qy * 24 + 6, 20, 12)));
}

TEST(Extract, WritesASynchronisedWhiteBalancedCapture) {
  TempDir tmp;
  WriteRecording(tmp.path() / "raw");
  ExtractOptions options;
  options.raw_dir = tmp.path() / "raw";
  options.out_dir = tmp.path() / "take";
  const ExtractReport report = Extract(options);
  EXPECT_EQ(report.instants, 10);
  EXPECT_EQ(report.written, 9);
  EXPECT_EQ(report.dropped, 1);
  ASSERT_EQ(report.misses.size(), 1u);
  EXPECT_EQ(report.misses[0], "cam01 missed 1 instants (ticks 4)");

  const capture::CaptureInfo cap = capture::OpenCapture(options.out_dir);
  EXPECT_EQ(cap.cameras, (std::vector<std::string>{"cam00", "cam01"}));
  EXPECT_EQ(cap.fps, 25);
  EXPECT_EQ(cap.frame_indices, (std::vector<int>{0, 1, 2, 3, 5, 6, 7, 8, 9}));
  for (int k : cap.frame_indices) {
    const cv::Mat truth = Scene(k);
    for (int c = 0; c < 2; ++c) {
      const cv::Mat img = capture::ReadFrame(cap, c, k);
      ASSERT_EQ(img.size(), truth.size());
      for (int q = 0; q < 4; ++q) {
        const cv::Scalar want = Quadrant(truth, q % 2, q / 2);
        const cv::Scalar got = Quadrant(img, q % 2, q / 2);
        // cam00's red is amplified by its white balance gain of 1.5.
        const double red_gain = c == 0 ? 1.5 : 1.0;
        EXPECT_NEAR(got[0], want[0], 2)
            << "camera " << c << " frame " << k << " quadrant " << q;
        EXPECT_NEAR(got[1], want[1], 2)
            << "camera " << c << " frame " << k << " quadrant " << q;
        EXPECT_NEAR(got[2], std::min(255.0, want[2] * red_gain), 2)
            << "camera " << c << " frame " << k << " quadrant " << q;
      }
    }
  }
  const auto sync =
      nlohmann::json::parse(core::ReadTextFile(options.out_dir / "sync_frames.json"));
  EXPECT_EQ(sync["dropped"], 1);
  EXPECT_EQ(sync["frames"][4]["frame_ids"][1], nullptr);
  EXPECT_EQ(sync["frames"][5]["frame_ids"][1], 6);
  EXPECT_EQ(sync["per_camera"][1]["missed"], nlohmann::json::array({4}));

  // The background of the same rig goes into the same capture folder; a
  // second take into frames/ is refused, with nothing touched.
  options.kind = "background";
  options.white_balance = WhiteBalance::kNone;
  EXPECT_EQ(Extract(options).written, 9);
  EXPECT_EQ(capture::OpenCapture(options.out_dir).background_indices.size(), 9u);
  options.kind = "frames";
  ExpectInputError([&] { Extract(options); }, "frames: exists already");
  for (const auto& entry : fs::directory_iterator(options.out_dir)) {
    EXPECT_EQ(entry.path().filename().string().find(".frames.partial"),
              std::string::npos);
  }
}

TEST(Extract, GrayWorldBalancesEachCamera) {
  TempDir tmp;
  WriteRecording(tmp.path() / "raw");
  ExtractOptions options;
  options.raw_dir = tmp.path() / "raw";
  options.out_dir = tmp.path() / "take";
  options.white_balance = WhiteBalance::kGrayWorld;
  options.debayer = Debayer::kBilinear;
  const ExtractReport report = Extract(options);
  const capture::CaptureInfo cap = capture::OpenCapture(options.out_dir);
  for (int c = 0; c < 2; ++c) {
    const cv::Scalar mean = cv::mean(capture::ReadFrame(cap, c, 0));
    EXPECT_NEAR(mean[0], mean[1], 3) << c;
    EXPECT_NEAR(mean[2], mean[1], 3) << c;
    EXPECT_EQ(report.gains[c][1], 1.0);
  }
}

TEST(Extract, RecoversFramesTheIndexLostAndRejectsBadInput) {
  TempDir tmp;
  WriteRecording(tmp.path() / "raw", /*lose_index=*/true);
  ExtractOptions options;
  options.raw_dir = tmp.path() / "raw";
  options.out_dir = tmp.path() / "take";
  EXPECT_EQ(Extract(options).written, 9);

  options.raw_dir = tmp.path() / "nothing";
  options.out_dir = tmp.path() / "other";
  ExpectInputError([&] { Extract(options); }, "no recording.json");
  EXPECT_FALSE(fs::exists(options.out_dir));
  options.raw_dir = tmp.path() / "raw";
  options.kind = "masks";
  ExpectInputError([&] { Extract(options); }, "--kind: 'masks'");
  ExpectInputError([] { ParseDebayer("ahd"); }, "--debayer: 'ahd'");
  // A capture folder of another rig.
  options.kind = "frames";
  fs::create_directories(options.out_dir);
  capture::WriteCaptureJson(options.out_dir, {"camA"}, 25, {});
  ExpectInputError([&] { Extract(options); }, "names cameras camA but the recording has");
}

}  // namespace
}  // namespace studio4d::acquire
