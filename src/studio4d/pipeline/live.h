// `studio4d live`: the frame path run as frames arrive, as a live studio does
// it: each instant goes segment -> hull -> mesh -> vertex colours -> GLB,
// and the model is handed to a sink (the viewer's live feed) as soon as it is
// made. Nothing is stored.
//
// A LiveSource delivers frames on its own clock (a replayed take at a fixed
// rate, later cameras). Frames overlap in a TBB flow graph over the caller's
// cores:
//
//   source --try_put--> limiter(max_in_flight) -> process (FrameProcessor,
//   GLB encoding; frames in parallel, cameras in parallel inside each) ->
//   back to the limiter, and on to a sequencer (arrival order) -> sink
//
// A frame that arrives while max_in_flight frames are still being processed
// or waiting for a core is dropped, as a camera drops frames nobody reads in
// time: latency stays bounded instead of a queue growing. A processed frame
// waiting in the sequencer for an earlier one holds no slot (it uses no
// core); counted in the same runs, holding it found every slot taken at a
// third more arrivals (61 against 46 over four 20 s runs at 25 fps). The
// default of 3 in flight on two cores: with 2, a frame that takes a little
// longer than two arrivals' time (80 ms at 25 fps) holds its slot into a
// third, and the arrival that finds no slot is dropped (23.2 fps instead of
// 24.4 measured at 25 offered); the third slot absorbs that at a latency
// near three frames' work on two cores (p95 about 110 ms).
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "studio4d/capture/frame_source.h"
#include "studio4d/pipeline/frame_processor.h"

namespace studio4d::pipeline {

using LiveClock = std::chrono::steady_clock;

// Where live frames come from. Run() delivers frames on the source's own
// clock by calling `offer` until the source ends or `stop()` returns true;
// `offer` returns false when the frame was dropped. RunLive calls Run() on a
// thread of its own.
class LiveSource {
 public:
  virtual ~LiveSource() = default;
  virtual const std::vector<std::string>& cameras() const = 0;
  // The rate frames arrive at.
  virtual double fps() const = 0;
  using Offer =
      std::function<bool(const capture::FrameSet& frame, LiveClock::time_point arrival)>;
  virtual void Run(const Offer& offer, const std::function<bool()>& stop) = 0;
  // A frame to run through the pipeline before the clock starts, untimed
  // and unreported, so that the first arrivals find its buffers made and its
  // pages mapped; null when the source has none before it starts.
  virtual const capture::FrameSet* WarmUpFrame() const { return nullptr; }
};

// A recorded take replayed as if cameras delivered it: every frame is read
// and decoded into memory first (cameras deliver raw frames; a studio
// decodes no PNG), then frame k arrives at start + k / fps. With `loop` the
// take starts over after its last frame; `seconds` > 0 stops the replay
// after that long (0: at the take's end, or never when looping).
class ReplaySource : public LiveSource {
 public:
  // InputError when a frame cannot be read whole (a camera's image missing).
  ReplaySource(const capture::FrameSource& source, const std::vector<int>& indices,
               double fps, bool loop, double seconds);
  const std::vector<std::string>& cameras() const override { return cameras_; }
  double fps() const override { return fps_; }
  void Run(const Offer& offer, const std::function<bool()>& stop) override;
  const capture::FrameSet* WarmUpFrame() const override { return &take_.front(); }
  int num_frames() const { return static_cast<int>(take_.size()); }
  // Bytes of the decoded take held in memory.
  int64_t bytes() const;

 private:
  std::vector<std::string> cameras_;
  std::vector<capture::FrameSet> take_;
  double fps_;
  bool loop_;
  double seconds_;
};

struct LiveOptions {
  // Frames being processed or waiting for a core at once (default 3; see
  // above). 1 runs frames one after the other.
  int max_in_flight = 3;
  // Worker threads (default 0: every core).
  int threads = 0;
  void Check() const;  // InputError naming the field
};

// The frame path's settings of the live mode: half-resolution images, 1 cm
// voxels, no smoothing, vertex colours.
FrameProcessorOptions LiveProcessorDefaults();

// What the sink receives, in arrival order.
struct LiveOutput {
  int index = 0;         // the frame's index in its take
  int64_t sequence = 0;  // 0, 1, 2, ... over the frames that were not dropped
  double arrival_s = 0;  // since the first arrival
  const FrameResult* result = nullptr;
  std::string glb;  // the model (empty when the frame has none)
};
using LiveSink = std::function<void(LiveOutput& output)>;

struct LiveSummary {
  double median_ms = 0, p95_ms = 0, max_ms = 0;
};

struct LiveReport {
  double fps_offered = 0;
  // Models per second of the take: the arrivals' rate ((offered - 1) over
  // the first to the last arrival) times frames_done / frames_offered, so
  // a take whose every frame is done reads the offered rate; 0 below two
  // arrivals.
  double fps_achieved = 0;
  int frames_offered = 0;
  int frames_done = 0;     // reached the sink with a model
  int frames_dropped = 0;  // arrived while the graph was full
  int frames_failed = 0;   // processed without a model (empty hull, missing image)
  double seconds = 0;      // first arrival to last frame done
  // From a frame's arrival to its model being ready to send (handed to the
  // sink).
  LiveSummary latency;
  // Per stage, over the frames done: segment (with the shrinking), hull,
  // cleanup, colour (vertex colours), encode (GLB), process (all of those).
  std::vector<std::pair<std::string, LiveSummary>> stages;
  // CPU time the process spent per frame processed while the source ran
  // (all threads; the clock and the viewer's server included): what the
  // rate would cost on cores nobody else uses.
  double cpu_ms_per_frame = 0;
  int threads = 0;
  int max_in_flight = 0;
  int64_t peak_rss_bytes = 0;
  int triangles_median = 0;
  // FrameProcessorOptions::track_regions: the share of the frames' camera
  // images segmented within a region only, and how many silhouettes
  // reached their region's edge (segmented whole again).
  double region_share = 0;
  int64_t region_overflows = 0;
  std::vector<std::string> warnings;                          // distinct, with counts
  std::string ToJson(const std::string& options_json) const;  // live.json
  std::string ToString() const;                               // for a person
};

// Runs `source` through `processor` until the source ends. Throws only for
// bad options; a frame's own trouble is counted in frames_failed.
LiveReport RunLive(const FrameProcessor& processor, LiveSource& source,
                   const LiveOptions& options, const LiveSink& sink = nullptr,
                   const std::function<bool()>& stop = nullptr);

}  // namespace studio4d::pipeline
