// Synchronisation of a recording by timestamps: every camera's frames are
// placed on one time line and matched to the nearest tick of the common
// trigger (period 1/fps). An instant is a tick; a camera that has no frame
// within the tolerance of it missed that instant.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace studio4d::acquire {

struct FrameTime {
  uint64_t camera_ns = 0;  // the camera's clock
  uint64_t host_ns = 0;    // arrival on the host (CLOCK_REALTIME)
};

struct SyncOptions {
  // Which clock places frames on the time line. kCamera: each camera's own
  // timestamps, mapped to host time by a line fitted over the whole take
  // (offset and drift; the precise choice, since arrival times carry network
  // jitter). kHost: arrival times as they are. Default kCamera.
  enum class Clock { kCamera, kHost };
  Clock clock = Clock::kCamera;
  // A frame further than this fraction of the period from its tick matches
  // no tick (reported as off-tick). In (0, 0.5]. Default 0.25.
  double tolerance = 0.25;
  void Check() const;  // InputError naming the field
};

struct SyncCameraInput {
  std::vector<FrameTime> frames;  // in recording order
  // The camera was lost during the take: the instants after its last frame
  // are its misses, not the end of the take.
  bool lost = false;
};

struct SyncInstant {
  int64_t tick = 0;        // from the first instant of the take (0, 1, ...)
  std::vector<int> frame;  // per camera: index into its frames, -1 if missed
  bool complete() const;
};

struct SyncCameraStats {
  double clock_scale = 1.0;     // host seconds per camera second (drift)
  double max_residual_s = 0.0;  // largest |time - tick| of its matched frames
  int off_tick = 0;             // frames outside the tolerance of any tick
  int duplicates = 0;           // second frames on one tick (nearest kept)
  int outside = 0;              // frames before the first or after the last instant
};

struct SyncResult {
  double period_s = 0.04;
  uint64_t first_tick_host_ns = 0;    // host time of tick 0
  std::vector<SyncInstant> instants;  // every tick of the take, in order
  std::vector<SyncCameraStats> cameras;
  int complete_instants() const;
};

// The take spans from the tick at which the last camera started to the
// tick at which the first camera that was not lost stopped. InputError if a
// camera has no frames.
SyncResult SynchroniseFrames(const std::vector<SyncCameraInput>& cameras, double fps,
                             const SyncOptions& options);

}  // namespace studio4d::acquire
