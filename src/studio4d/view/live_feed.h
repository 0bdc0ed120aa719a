// The hand-over between a live pipeline and the viewer's server: the
// pipeline publishes each frame's model (GLB bytes) as it is made, and every
// browser connected to `studio4d view` (or `studio4d live --port`) takes the
// newest one when it asks. Nothing touches the disk.
//
// A viewer that draws slower than the pipeline makes models skips the ones
// it missed, as a video player does on a live stream: only the newest few
// frames are kept, so memory does not grow with the take.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

namespace studio4d::view {

struct LiveFrame {
  // 1, 2, 3, ... in the order frames were published (the frame indices may
  // skip where the pipeline dropped frames, and restart when a replay loops).
  int64_t sequence = 0;
  int index = 0;      // the frame's index in its take
  double time_s = 0;  // seconds since the live run started, at its arrival
  std::shared_ptr<const std::string> glb;
};

class LiveFeed {
 public:
  // `sequence_json`: what the viewer reads as result/sequence.json (fps,
  // cameras, bounding box, "live": true, no frames).
  explicit LiveFeed(std::string sequence_json, int keep = 4);

  const std::string& sequence_json() const { return sequence_json_; }

  // The producer's side; thread-safe.
  void Publish(int index, double time_s, std::string glb);
  // No more frames: waiting viewers are told the stream has ended.
  void Finish();

  // The newest frame published after `after` (a LiveFrame::sequence; 0 for
  // any), waiting at most `timeout` for one. nullopt when none came in time
  // or the stream has finished without one.
  std::optional<LiveFrame> WaitNewer(int64_t after,
                                     std::chrono::milliseconds timeout) const;
  bool finished() const;
  int64_t published() const;
  // {"published": N, "finished": bool, "latest": {"sequence", "index",
  // "time_s", "bytes"} or null}.
  std::string StateJson() const;

 private:
  std::string sequence_json_;
  int keep_;
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  std::deque<LiveFrame> frames_;
  int64_t published_ = 0;
  bool finished_ = false;
};

}  // namespace studio4d::view
