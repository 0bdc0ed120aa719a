// The recorder on in-process cameras: every frame stored and readable, drops
// and incomplete frames counted where they happen, a lost camera leaving the
// others recording, a full disk (a real tmpfs) stopping cleanly.
#include "studio4d/acquire/recorder.h"

#include <sys/mount.h>
#include <unistd.h>
#include <cstring>
#include <fstream>

#include <gtest/gtest.h>

#include "studio4d/acquire/frame_ring.h"
#include "studio4d/acquire/test_streams.h"
#include "studio4d/core/test_util.h"

namespace studio4d::acquire {
namespace {

namespace fs = std::filesystem;
using core::ExpectInputError;
using core::TempDir;
using testing::IsRamp;
using testing::SyntheticStream;
using testing::SyntheticStreamOptions;

// Stream options by field (designated initializers of a struct with set
// members trip -Wmissing-field-initializers).
SyntheticStreamOptions Sized(int width, int height) {
  SyntheticStreamOptions o;
  o.width = width;
  o.height = height;
  return o;
}
SyntheticStreamOptions LostAfter(uint64_t id) {
  SyntheticStreamOptions o;
  o.lost_after_id = id;
  return o;
}
SyntheticStreamOptions SilentAfter(uint64_t id) {
  SyntheticStreamOptions o;
  o.silent_after_id = id;
  return o;
}

RigConfig Rig(int n, double fps) {
  RigConfig rig;
  rig.fps = fps;
  for (int i = 0; i < n; ++i) {
    CameraConfig c;
    c.name = "cam0" + std::to_string(i);
    c.id = "synthetic" + std::to_string(i);
    c.pixel_format = PixelFormat::kMono8;
    rig.cameras.push_back(c);
  }
  return rig;
}

std::vector<std::unique_ptr<FrameStream>> Streams(
    const std::vector<SyntheticStreamOptions>& options) {
  std::vector<std::unique_ptr<FrameStream>> out;
  for (const auto& o : options) out.push_back(std::make_unique<SyntheticStream>(o));
  return out;
}

// Every entry readable, its payload the ramp of its frame id, and ids
// increasing with the gaps the index says.
void ExpectReadableRamps(const fs::path& dir, const std::string& camera, int64_t frames) {
  const CameraFrames f = ReadCameraFrames(dir, camera);
  EXPECT_EQ(f.recovered, 0) << camera;
  EXPECT_EQ(f.trailing_bytes, 0u) << camera;
  int64_t whole = 0;
  for (size_t i = 0; i < f.entries.size(); ++i) {
    const IndexEntry& e = f.entries[i];
    if (i > 0) {
      EXPECT_EQ(e.frame_id, f.entries[i - 1].frame_id + 1 + e.dropped_before) << camera;
      EXPECT_GT(e.host_time_ns, f.entries[i - 1].host_time_ns) << camera;
    }
    if (e.status != static_cast<uint32_t>(FrameStatus::kComplete)) continue;
    ++whole;
    EXPECT_TRUE(IsRamp(ReadPayload(f, e), f.format.width, f.format.height, e.frame_id))
        << camera << " frame id " << e.frame_id;
  }
  EXPECT_EQ(whole, frames) << camera;
}

TEST(FrameRing, HandsSlotsOverInOrderAndReportsFull) {
  FrameRing ring(2, 16);
  FrameSlot* a = ring.TryAcquire();
  FrameSlot* b = ring.TryAcquire();
  ASSERT_TRUE(a && b);
  EXPECT_EQ(ring.TryAcquire(), nullptr);  // full: the producer counts a drop
  a->meta.frame_id = 1;
  b->meta.frame_id = 2;
  ring.Commit(a);
  ring.Commit(b);
  EXPECT_EQ(ring.high_water(), 2);
  EXPECT_EQ(ring.WaitFilled(std::chrono::milliseconds(0))->meta.frame_id, 1u);
  ring.Release(a);
  EXPECT_NE(ring.TryAcquire(), nullptr);
  ring.Close();
  EXPECT_EQ(ring.WaitFilled(std::chrono::milliseconds(0))->meta.frame_id, 2u);
  EXPECT_EQ(ring.WaitFilled(std::chrono::milliseconds(0)), nullptr);
  EXPECT_TRUE(ring.closed_and_drained());
}

TEST(Recorder, StoresEveryFrameOfEveryCamera) {
  TempDir tmp;
  const fs::path out = tmp.path() / "take";
  RecordOptions options;
  options.out_dir = out;
  options.seconds = 0.6;
  const RecordReport report =
      Record(Rig(3, 100), Streams({{}, {}, Sized(32, 20)}), options);
  EXPECT_EQ(report.info.status, "complete");
  EXPECT_EQ(report.dropped(), 0);
  EXPECT_EQ(report.incomplete(), 0);
  const RecordingInfo info = ReadRecordingJson(out);
  ASSERT_EQ(info.cameras.size(), 3u);
  EXPECT_EQ(info.status, "complete");
  EXPECT_FALSE(fs::exists(out / ".reserve"));
  for (const RecordedCamera& c : info.cameras) {
    // 0.6 s at 100 fps, give or take the start and the stop (the receivers
    // notice the stop within a poll and a frame).
    EXPECT_GE(c.frames, 50) << c.config.name;
    EXPECT_LE(c.frames, 66) << c.config.name;
    EXPECT_FALSE(c.lost);
    ExpectReadableRamps(out, c.config.name, c.frames);
  }
  EXPECT_EQ(info.cameras[2].format.width, 32);
  EXPECT_GT(report.bytes, 3u * 50 * 32 * 20);
}

TEST(Recorder, CountsCameraDropsAndIncompleteFramesWhereTheyHappen) {
  TempDir tmp;
  RecordOptions options;
  options.out_dir = tmp.path() / "take";
  options.seconds = 0.4;
  SyntheticStreamOptions faulty;
  faulty.skip_ids = {10, 11};
  faulty.incomplete_ids = {20};
  const RecordReport report = Record(Rig(1, 100), Streams({faulty}), options);
  const RecordedCamera& c = report.info.cameras[0];
  EXPECT_EQ(c.dropped, 2);
  EXPECT_EQ(c.incomplete, 1);
  const CameraFrames f = ReadCameraFrames(options.out_dir, "cam00");
  ASSERT_GE(f.entries.size(), 20u);
  EXPECT_EQ(f.entries[8].frame_id, 9u);
  EXPECT_EQ(f.entries[9].frame_id, 12u);
  EXPECT_EQ(f.entries[9].dropped_before, 2u);
  EXPECT_EQ(f.entries[17].frame_id, 20u);
  EXPECT_EQ(f.entries[17].status, static_cast<uint32_t>(FrameStatus::kIncomplete));
  ExpectReadableRamps(options.out_dir, "cam00", c.frames);
}

TEST(Recorder, ALostCameraLeavesTheOthersRecording) {
  TempDir tmp;
  RecordOptions options;
  options.out_dir = tmp.path() / "take";
  options.seconds = 0.8;
  options.lost_after_s = 0.2;
  const RecordReport report =
      Record(Rig(3, 100), Streams({{}, LostAfter(20), SilentAfter(30)}), options);
  EXPECT_EQ(report.info.status, "complete");
  const auto& cams = report.info.cameras;
  EXPECT_FALSE(cams[0].lost);
  // Still recording well past the frame where the last other camera fell
  // silent (the count itself is the machine's speed: 80 in 0.8 s at full
  // speed, ~55 under ThreadSanitizer).
  EXPECT_GT(cams[0].frames, 30 + 15);
  EXPECT_TRUE(cams[1].lost);
  EXPECT_EQ(cams[1].frames, 20);
  EXPECT_EQ(cams[1].lost_reason, "synthetic camera unplugged");
  EXPECT_TRUE(cams[2].lost);
  EXPECT_EQ(cams[2].frames, 30);
  EXPECT_NE(cams[2].lost_reason.find("no frame for"), std::string::npos);
  EXPECT_EQ(cams[2].lost_host_time_ns, cams[2].last_host_time_ns);
  const RecordingInfo info = ReadRecordingJson(options.out_dir);
  EXPECT_TRUE(info.cameras[1].lost);
  for (const auto& c : cams)
    ExpectReadableRamps(options.out_dir, c.config.name, c.frames);
}

TEST(Recorder, RefusesAFolderWithAnEarlierTake) {
  TempDir tmp;
  std::ofstream(tmp.path() / "cam00.raw") << "an earlier take";
  RecordOptions options;
  options.out_dir = tmp.path();
  options.seconds = 0.1;
  ExpectInputError([&] { Record(Rig(1, 100), Streams({{}}), options); }, "is not empty");
  EXPECT_EQ(fs::file_size(tmp.path() / "cam00.raw"), 15u);
  options.seconds = 0;
  ExpectInputError([&] { Record(Rig(1, 100), Streams({{}}), options); }, "--seconds");
}

// A real full file system: a 3 MiB tmpfs. Mounting needs root, which CI has;
// without it the test fails rather than passing unchecked.
TEST(Recorder, AFullDiskStopsCleanlyWithEveryFileReadable) {
  ASSERT_EQ(geteuid(), 0u) << "this test mounts a tmpfs and needs root (CI runs as root)";
  TempDir tmp;
  const fs::path mnt = tmp.path() / "small";
  fs::create_directories(mnt);
  ASSERT_EQ(mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=3m"), 0)
      << std::strerror(errno);
  struct Unmount {
    fs::path path;
    ~Unmount() { umount2(path.c_str(), MNT_DETACH); }
  } unmount{mnt};
  RecordOptions options;
  options.out_dir = mnt / "take";
  options.seconds = 5;  // far more than fits: 2 x 100 fps x 64 KiB = 12.8 MB/s
  options.reserve_bytes = 256 << 10;
  const RecordReport report =
      Record(Rig(2, 100), Streams({Sized(256, 256), Sized(256, 256)}), options);
  EXPECT_TRUE(report.disk_full);
  EXPECT_LT(report.seconds, 2.0);
  const RecordingInfo info = ReadRecordingJson(options.out_dir);
  EXPECT_EQ(info.status, "stopped: disk full");
  int64_t total = 0;
  for (const RecordedCamera& c : info.cameras) {
    EXPECT_GT(c.frames, 5) << c.config.name;
    ExpectReadableRamps(options.out_dir, c.config.name, c.frames);
    total += c.frames;
  }
  // Nearly all of the 3 MiB holds frames: what is lost is at most the frame
  // in flight per camera and the free reserve.
  EXPECT_GE(total, 36);
}

}  // namespace
}  // namespace studio4d::acquire
