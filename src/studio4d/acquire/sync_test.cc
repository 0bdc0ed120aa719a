// Timestamp synchronisation on made-up clocks: offsets, drift, jitter,
// missed ticks, late starts and a camera lost mid-take.
#include "studio4d/acquire/sync.h"

#include <random>

#include <gtest/gtest.h>

#include "studio4d/core/test_util.h"

namespace studio4d::acquire {
namespace {

constexpr double kFps = 25;
constexpr uint64_t kT0 = 1'700'000'000'000'000'000ull;  // host ns of tick 0
constexpr int64_t kPeriodNs = 40'000'000;

struct Cam {
  int first = 0, last = 99;
  std::vector<int> missed;
  int64_t clock_offset_ns = 0;  // camera clock = true time - offset
  double drift = 0;             // camera clock runs (1 + drift) fast
  int64_t exposure_jitter_ns = 0;
  bool lost = false;
};

Cam Span(int first, int last, bool lost = false) {
  Cam c;
  c.first = first;
  c.last = last;
  c.lost = lost;
  return c;
}

SyncCameraInput Make(const Cam& cam, std::mt19937* rng) {
  std::uniform_int_distribution<int64_t> latency(2'000'000,
                                                 6'000'000);  // 2-6 ms transfer
  std::uniform_int_distribution<int64_t> jitter(-cam.exposure_jitter_ns,
                                                cam.exposure_jitter_ns);
  SyncCameraInput in;
  in.lost = cam.lost;
  for (int k = cam.first; k <= cam.last; ++k) {
    if (std::find(cam.missed.begin(), cam.missed.end(), k) != cam.missed.end()) continue;
    const int64_t true_ns = static_cast<int64_t>(k) * kPeriodNs + jitter(*rng);
    FrameTime f;
    f.host_ns = kT0 + static_cast<uint64_t>(true_ns + latency(*rng));
    f.camera_ns = static_cast<uint64_t>(5'000'000'000'000 + true_ns * (1 + cam.drift) -
                                        cam.clock_offset_ns);
    in.frames.push_back(f);
  }
  return in;
}

TEST(Sync, MatchesFramesToTicksThroughOffsetsDriftAndJitter) {
  std::mt19937 rng(7);
  // Camera clocks from different power-up times, one drifting 100 ppm (4 ms
  // over the 4 s take: a tenth of a period, enough to matter).
  std::vector<Cam> cams(3);
  cams[1].missed = {10, 11, 50};
  cams[1].clock_offset_ns = 3'000'000'000'000;
  cams[1].drift = 1e-4;
  cams[2].first = 3;
  cams[2].clock_offset_ns = -77'000'000;
  cams[2].exposure_jitter_ns = 500'000;
  std::vector<SyncCameraInput> in;
  for (const Cam& c : cams) in.push_back(Make(c, &rng));
  for (auto clock : {SyncOptions::Clock::kCamera, SyncOptions::Clock::kHost}) {
    SyncOptions options;
    options.clock = clock;
    const SyncResult r = SynchroniseFrames(in, kFps, options);
    // The take starts when the late camera does (tick 3) and ends at 99.
    ASSERT_EQ(r.instants.size(), 97u);
    EXPECT_EQ(r.complete_instants(), 94);
    for (const SyncInstant& instant : r.instants) {
      const int k = static_cast<int>(instant.tick) + 3;
      const bool missed = k == 10 || k == 11 || k == 50;
      EXPECT_EQ(instant.frame[1] < 0, missed) << "tick " << k;
      // Each camera's frame f is its tick's: cameras 0 and 2 have no gaps.
      EXPECT_EQ(instant.frame[0], k) << "tick " << k;
      EXPECT_EQ(instant.frame[2], k - 3) << "tick " << k;
    }
    for (const SyncCameraStats& s : r.cameras) {
      EXPECT_EQ(s.off_tick, 0);
      EXPECT_EQ(s.duplicates, 0);
      EXPECT_LT(s.max_residual_s, 0.008);
    }
    EXPECT_EQ(r.cameras[0].outside, 3);  // ticks 0-2, before camera 2 started
    if (clock == SyncOptions::Clock::kCamera) {
      EXPECT_NEAR(r.cameras[1].clock_scale, 1 / (1 + 1e-4), 2e-5);
      // Camera timestamps carry no network jitter: much tighter than host ones.
      EXPECT_LT(r.cameras[0].max_residual_s, 0.003);
    }
    // Tick 0 is at true tick 3 plus the 2-6 ms transfer the line keeps.
    const double tick0_ms =
        (static_cast<double>(r.first_tick_host_ns - kT0) - 3 * kPeriodNs) / 1e6;
    EXPECT_GT(tick0_ms, 1.5);
    EXPECT_LT(tick0_ms, 6.5);
  }
}

TEST(Sync, ALostCameraMissesTheRestOfTheTake) {
  std::mt19937 rng(3);
  const std::vector<SyncCameraInput> in = {
      Make(Span(0, 99), &rng), Make(Span(0, 40, true), &rng), Make(Span(0, 98), &rng)};
  const SyncResult r = SynchroniseFrames(in, kFps, {});
  // The take ends where the first camera that was not lost stopped (98).
  ASSERT_EQ(r.instants.size(), 99u);
  EXPECT_EQ(r.complete_instants(), 41);
  EXPECT_LT(r.instants[41].frame[1], 0);
  EXPECT_GE(r.instants[41].frame[0], 0);
  EXPECT_EQ(r.cameras[0].outside, 1);  // tick 99, after camera 2 stopped
}

TEST(Sync, AStrayFrameIsOffTickAndADoubleIsCounted) {
  std::mt19937 rng(5);
  std::vector<SyncCameraInput> in = {Make(Span(0, 20), &rng), Make(Span(0, 20), &rng)};
  FrameTime stray = in[1].frames[5];
  stray.host_ns += kPeriodNs / 2;  // half way between two ticks
  stray.camera_ns += kPeriodNs / 2;
  FrameTime twin = in[1].frames[7];
  twin.host_ns += 3'000'000;
  twin.camera_ns += 3'000'000;
  in[1].frames.insert(in[1].frames.begin() + 8, twin);
  in[1].frames.insert(in[1].frames.begin() + 6, stray);
  const SyncResult r = SynchroniseFrames(in, kFps, {});
  EXPECT_EQ(r.cameras[1].off_tick, 1);
  EXPECT_EQ(r.cameras[1].duplicates, 1);
  EXPECT_EQ(r.complete_instants(), 21);
  EXPECT_EQ(r.instants[7].frame[1], 8);  // the nearer of the two kept
  core::ExpectInputError([] { SynchroniseFrames({SyncCameraInput{}}, kFps, {}); },
                         "no whole frames");
  SyncOptions bad;
  bad.tolerance = 0.7;
  core::ExpectInputError([&] { SynchroniseFrames(in, kFps, bad); }, "--sync-tolerance");
}

}  // namespace
}  // namespace studio4d::acquire
