// The raw recording files: round trip, recovery after a crash between the
// frame and its index entry, damage detection, recording.json, frame ids.
#include "studio4d/acquire/raw_format.h"

#include <unistd.h>

#include <fstream>

#include <gtest/gtest.h>

#include "studio4d/acquire/recorder.h"
#include "studio4d/acquire/test_streams.h"
#include "studio4d/core/test_util.h"

namespace studio4d::acquire {
namespace {

namespace fs = std::filesystem;
using core::ExpectInputError;
using core::TempDir;
using testing::IsRamp;
using testing::RampPixel;

const StreamFormat kFormat{16, 8, PixelFormat::kMono8};

std::vector<uint8_t> Ramp(uint64_t id) {
  std::vector<uint8_t> data(kFormat.payload_bytes());
  for (int y = 0; y < kFormat.height; ++y) {
    for (int x = 0; x < kFormat.width; ++x)
      data[y * kFormat.width + x] = RampPixel(x, y, id);
  }
  return data;
}

void WriteFrames(const fs::path& dir, int n) {
  RawWriter writer(dir, "cam00", kFormat);
  for (int i = 1; i <= n; ++i) {
    FrameMeta meta;
    meta.frame_id = static_cast<uint64_t>(i);
    meta.camera_time_ns = 1000 * i;
    meta.host_time_ns = 2000 * i;
    meta.dropped_before = i == 3 ? 2 : 0;
    if (i == 4) {
      meta.status = FrameStatus::kIncomplete;
      ASSERT_EQ(writer.Append(meta, nullptr, 0), RawWriter::Result::kOk);
    } else {
      const auto data = Ramp(meta.frame_id);
      ASSERT_EQ(writer.Append(meta, data.data(), data.size()), RawWriter::Result::kOk);
    }
  }
  EXPECT_EQ(writer.frames(), n);
}

TEST(RawFormat, RoundTrip) {
  TempDir tmp;
  WriteFrames(tmp.path(), 5);
  const CameraFrames frames = ReadCameraFrames(tmp.path(), "cam00");
  EXPECT_EQ(frames.format.width, 16);
  EXPECT_EQ(frames.format.pixel_format, PixelFormat::kMono8);
  ASSERT_EQ(frames.entries.size(), 5u);
  EXPECT_EQ(frames.recovered, 0);
  EXPECT_EQ(frames.trailing_bytes, 0u);
  for (size_t i = 0; i < 5; ++i) {
    const IndexEntry& e = frames.entries[i];
    EXPECT_EQ(e.frame_id, i + 1);
    EXPECT_EQ(e.camera_time_ns, 1000 * (i + 1));
    EXPECT_EQ(e.host_time_ns, 2000 * (i + 1));
    EXPECT_EQ(e.dropped_before, i == 2 ? 2u : 0u);
    if (i == 3) {
      EXPECT_EQ(e.status, static_cast<uint32_t>(FrameStatus::kIncomplete));
      EXPECT_EQ(e.payload_size, 0u);
    } else {
      EXPECT_TRUE(IsRamp(ReadPayload(frames, e), 16, 8, e.frame_id)) << "frame " << i;
    }
  }
}

TEST(RawFormat, RecoversFramesBeyondTheIndexAndIgnoresATornTail) {
  TempDir tmp;
  WriteFrames(tmp.path(), 5);
  // A crash after frames 4 and 5 reached .raw but not .idx, and in the
  // middle of writing a sixth.
  fs::resize_file(IndexPath(tmp.path(), "cam00"),
                  sizeof(IndexHeader) + 3 * sizeof(IndexEntry));
  {
    std::ofstream raw(RawPath(tmp.path(), "cam00"), std::ios::app | std::ios::binary);
    FrameHeader torn;
    torn.payload_size = 128;
    torn.frame_id = 6;
    raw.write(reinterpret_cast<const char*>(&torn), sizeof(torn));
    raw.write("abc", 3);
  }
  const CameraFrames frames = ReadCameraFrames(tmp.path(), "cam00");
  ASSERT_EQ(frames.entries.size(), 5u);
  EXPECT_EQ(frames.recovered, 2);
  EXPECT_EQ(frames.trailing_bytes, sizeof(FrameHeader) + 3);
  EXPECT_EQ(frames.entries[3].status, static_cast<uint32_t>(FrameStatus::kIncomplete));
  EXPECT_EQ(frames.entries[4].frame_id, 5u);
  EXPECT_TRUE(IsRamp(ReadPayload(frames, frames.entries[4]), 16, 8, 5));
}

TEST(RawFormat, DamageIsAnErrorNamingTheFile) {
  TempDir tmp;
  WriteFrames(tmp.path(), 3);
  // The raw file loses its last frame: the index now points past it.
  const auto raw = RawPath(tmp.path(), "cam00");
  fs::resize_file(raw, fs::file_size(raw) - 10);
  ExpectInputError([&] { ReadCameraFrames(tmp.path(), "cam00"); },
                   "cam00.idx: entry 2 (frame id 3) does not match cam00.raw");
  ExpectInputError([&] { ReadCameraFrames(tmp.path(), "cam09"); },
                   "cam09.raw: cannot read");
  std::ofstream(IndexPath(tmp.path(), "cam00"), std::ios::trunc) << "not an index";
  ExpectInputError([&] { ReadCameraFrames(tmp.path(), "cam00"); },
                   "not a studio4d frame index");
}

TEST(RawFormat, WriterRefusesToOverwrite) {
  TempDir tmp;
  WriteFrames(tmp.path(), 1);
  ExpectInputError([&] { RawWriter(tmp.path(), "cam00", kFormat); }, "cannot create");
}

TEST(RawFormat, RecordingJsonRoundTrip) {
  TempDir tmp;
  RecordingInfo info;
  info.fps = 30;
  info.status = "stopped: disk full";
  RecordedCamera c;
  c.config.name = "cam03";
  c.config.id = "127.0.0.5";
  c.config.exposure_us = 4000;
  c.config.white_balance = {1.5, 1, 2};
  c.format = {1624, 1236, PixelFormat::kBayerRG8};
  c.model = "Fake";
  c.frames = 250;
  c.dropped = 2;
  c.lost = true;
  c.lost_reason = "no frame for 1.0 s";
  c.lost_host_time_ns = 1234567890123456789ull;
  info.cameras.push_back(c);
  WriteRecordingJson(tmp.path(), info);
  const RecordingInfo back = ReadRecordingJson(tmp.path());
  EXPECT_EQ(back.fps, 30);
  EXPECT_EQ(back.status, "stopped: disk full");
  ASSERT_EQ(back.cameras.size(), 1u);
  const RecordedCamera& b = back.cameras[0];
  EXPECT_EQ(b.config.name, "cam03");
  EXPECT_EQ(b.config.exposure_us.value(), 4000);
  EXPECT_EQ(b.config.white_balance[2], 2);
  EXPECT_EQ(b.format.width, 1624);
  EXPECT_EQ(b.format.pixel_format, PixelFormat::kBayerRG8);
  EXPECT_EQ(b.frames, 250);
  EXPECT_EQ(b.dropped, 2);
  EXPECT_TRUE(b.lost);
  EXPECT_EQ(b.lost_host_time_ns, 1234567890123456789ull);
  EXPECT_EQ(back.Find("cam03"), 0);
  ExpectInputError([&] { ReadRecordingJson(tmp.path() / "none"); }, "no recording.json");
}

TEST(RawFormat, FrameIdGaps) {
  EXPECT_EQ(FrameIdGap(1, 2), 0u);
  EXPECT_EQ(FrameIdGap(1, 5), 3u);
  EXPECT_EQ(FrameIdGap(65535, 1), 0u);  // GigE Vision 1 ids skip 0
  EXPECT_EQ(FrameIdGap(65534, 2), 2u);  // 65535 and 1 missing
  EXPECT_EQ(FrameIdGap(7, 7), 0u);
  EXPECT_EQ(FrameIdGap(100000, 100003), 2u);  // 64-bit ids do not wrap
}

}  // namespace
}  // namespace studio4d::acquire
