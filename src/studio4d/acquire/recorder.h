// The recorder: every camera's frames to disk, one receive thread and one
// writer thread per camera with a FrameRing between them. It knows cameras
// only as FrameStreams, so it runs the same on GigE Vision cameras
// (aravis_camera.h) and on the in-process streams of its tests.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "studio4d/acquire/raw_format.h"
#include "studio4d/acquire/rig_config.h"

namespace studio4d::acquire {

// What a stream knows about its camera.
struct CameraDescription {
  std::string device_id, vendor, model, serial, address;
  StreamFormat format;
};

class FrameStream {
 public:
  virtual ~FrameStream() = default;
  virtual const CameraDescription& description() const = 0;
  // Starts the camera's acquisition. InputError if the camera refuses.
  virtual void Start() = 0;
  // Stops it (idempotent).
  virtual void Stop() = 0;
  // Lets go of a camera that is gone, without talking to it (a stop
  // command to a dead camera waits out the protocol's timeouts).
  virtual void Abandon() { Stop(); }

  enum class Status { kFrame, kIncomplete, kTimeout, kLost };
  struct Frame {
    const void* data = nullptr;
    size_t size = 0;
    uint64_t frame_id = 0;
    uint64_t camera_time_ns = 0;
    uint64_t host_time_ns = 0;
  };
  // Waits up to `timeout` for the next frame. kFrame and kIncomplete fill
  // *frame, valid until Release(); kLost means the camera is gone (the
  // reason in *why). Called from one thread.
  virtual Status Next(std::chrono::milliseconds timeout, Frame* frame,
                      std::string* why) = 0;
  // Gives the last frame's buffer back to the camera.
  virtual void Release() = 0;
};

struct RecordOptions {
  // The take's folder; must not exist or be empty (an earlier take is never
  // overwritten). Required.
  std::filesystem::path out_dir;
  // Length of the take. Default 10 s.
  double seconds = 10.0;
  // Frame slots per camera between receiver and writer: how long a disk
  // stall the recording rides out (64 slots: 2.6 s at 25 fps). Default 64.
  int ring_frames = 64;
  // A camera that sends nothing for this long is lost: the others go on and
  // recording.json records when and why. At least 3 frame periods. Default 1 s.
  double lost_after_s = 1.0;
  // Bytes held by a reserve file (.reserve), freed just before recording.json
  // is written, so that it can still be written when the disk fills.
  // Default 1 MiB.
  uint64_t reserve_bytes = 1 << 20;
  // Set from another thread (Ctrl-C) to end the take early, cleanly.
  const std::atomic<bool>* cancel = nullptr;
  // Called about once a second with frames stored so far, all cameras.
  std::function<void(int64_t frames, double seconds)> on_progress;
  void Check(double fps) const;  // InputError naming the field
};

struct RecordReport {
  RecordingInfo info;
  double seconds = 0;  // wall time from the first camera's start to stop
  bool disk_full = false;
  bool cancelled = false;
  uint64_t bytes = 0;       // written to .raw and .idx files
  int ring_high_water = 0;  // most slots any camera's ring held at once
  int64_t frames() const;   // stored whole, all cameras
  int64_t dropped() const;  // frame id gaps + ring drops, all cameras
  int64_t incomplete() const;
};

// Records `streams` (one per rig camera, same order) into options.out_dir.
// Returns when the time is up, on cancel, when the disk is full (every file
// readable, recording.json "stopped: disk full"), or when every camera is
// lost. InputError for a bad output folder or a camera that does not start.
RecordReport Record(const RigConfig& rig,
                    std::vector<std::unique_ptr<FrameStream>> streams,
                    const RecordOptions& options);

// Frames missing between two consecutive frame ids. GigE Vision 1 ids are 16
// bits and skip 0 (65535 is followed by 1); larger ids are GigE Vision 2's
// 64-bit ones. A repeated or earlier id counts as no gap.
uint64_t FrameIdGap(uint64_t previous, uint64_t id);

// CLOCK_REALTIME in nanoseconds: the host timestamps' clock.
uint64_t HostTimeNs();

}  // namespace studio4d::acquire
