// In-process cameras for the recorder's tests (test use only): frames on a
// real clock, aligned to multiples of the period like a triggered rig, with
// the fake GigE camera's diagonal ramp as content so every stored byte can
// be checked.
#pragma once

#include <chrono>
#include <cstring>
#include <set>
#include <thread>
#include <vector>

#include "studio4d/acquire/recorder.h"

namespace studio4d::acquire::testing {

// Mono8 value at (x, y) of frame `id`: (x + y + id) mod 255.
inline uint8_t RampPixel(int x, int y, uint64_t id) {
  return static_cast<uint8_t>((x + y + id) % 255);
}

inline bool IsRamp(const std::vector<uint8_t>& data, int width, int height, uint64_t id) {
  if (data.size() != static_cast<size_t>(width) * height) return false;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (data[y * width + x] != RampPixel(x, y, id)) return false;
    }
  }
  return true;
}

struct SyntheticStreamOptions {
  int width = 64, height = 48;
  double fps = 100;
  std::set<uint64_t> skip_ids;        // never "sent": frame id gaps
  std::set<uint64_t> incomplete_ids;  // arrive with missing packets
  uint64_t lost_after_id = 0;         // kLost after this id (0: never)
  uint64_t silent_after_id = 0;       // stops sending after this id (0: never)
  // One byte a pixel either way: the ramp as grey or as a raw mosaic.
  PixelFormat pixel_format = PixelFormat::kMono8;
};

class SyntheticStream : public FrameStream {
 public:
  explicit SyntheticStream(SyntheticStreamOptions o) : o_(std::move(o)) {
    description_.device_id = "Synthetic";
    description_.model = "Synthetic";
    description_.format = {o_.width, o_.height, o_.pixel_format};
    buffer_.resize(description_.format.payload_bytes());
  }
  const CameraDescription& description() const override { return description_; }
  void Start() override { started_ = true; }
  void Stop() override { started_ = false; }
  Status Next(std::chrono::milliseconds timeout, Frame* frame,
              std::string* why) override {
    const auto deadline = std::chrono::system_clock::now() + timeout;
    while (true) {
      if (o_.lost_after_id && next_id_ > o_.lost_after_id) {
        *why = "synthetic camera unplugged";
        return Status::kLost;
      }
      if (o_.silent_after_id && next_id_ > o_.silent_after_id) {
        std::this_thread::sleep_until(deadline);
        return Status::kTimeout;
      }
      // The next multiple of the period on the wall clock.
      const int64_t period_ns = static_cast<int64_t>(1e9 / o_.fps);
      const int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                              std::chrono::system_clock::now().time_since_epoch())
                              .count();
      const int64_t tick = (now / period_ns + 1) * period_ns;
      const auto tick_time = std::chrono::system_clock::time_point(
          std::chrono::duration_cast<std::chrono::system_clock::duration>(
              std::chrono::nanoseconds(tick)));
      if (tick_time > deadline) {
        std::this_thread::sleep_until(deadline);
        return Status::kTimeout;
      }
      std::this_thread::sleep_until(tick_time);
      const uint64_t id = next_id_++;
      if (o_.skip_ids.count(id)) continue;
      for (int y = 0; y < o_.height; ++y) {
        for (int x = 0; x < o_.width; ++x)
          buffer_[y * o_.width + x] = RampPixel(x, y, id);
      }
      frame->data = buffer_.data();
      frame->size = buffer_.size();
      frame->frame_id = id;
      frame->camera_time_ns = static_cast<uint64_t>(tick);
      frame->host_time_ns = HostTimeNs();
      return o_.incomplete_ids.count(id) ? Status::kIncomplete : Status::kFrame;
    }
  }
  void Release() override {}

 private:
  SyntheticStreamOptions o_;
  CameraDescription description_;
  std::vector<uint8_t> buffer_;
  uint64_t next_id_ = 1;
  bool started_ = false;
};

}  // namespace studio4d::acquire::testing
