// The live frame graph and the replay source (see live.h).
#include "studio4d/pipeline/live.h"

#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <map>
#include <thread>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <tbb/flow_graph.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <nlohmann/json.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/memory.h"
#include "studio4d/mesh/gltf.h"

namespace studio4d::pipeline {

namespace {

// CPU seconds this process has used (all threads).
double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const auto seconds = [](const timeval& t) { return t.tv_sec + 1e-6 * t.tv_usec; };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

double MsBetween(LiveClock::time_point a, LiveClock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

LiveSummary Summarize(std::vector<double> values) {
  LiveSummary s;
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  const auto at = [&](double q) {
    const size_t k = static_cast<size_t>(q * (values.size() - 1) + 0.5);
    return values[std::min(k, values.size() - 1)];
  };
  s.median_ms = at(0.5);
  s.p95_ms = at(0.95);
  s.max_ms = values.back();
  return s;
}

nlohmann::json SummaryJson(const LiveSummary& s) {
  return {{"p50", s.median_ms}, {"p95", s.p95_ms}, {"max", s.max_ms}};
}

}  // namespace

ReplaySource::ReplaySource(const capture::FrameSource& source,
                           const std::vector<int>& indices, double fps, bool loop,
                           double seconds)
    : cameras_(source.cameras()), fps_(fps), loop_(loop), seconds_(seconds) {
  if (!(fps > 0 && fps <= 1000))
    ThrowInputError("--paced must be in (0, 1000], got {}", fps);
  if (!(seconds >= 0)) ThrowInputError("--seconds must be >= 0, got {}", seconds);
  if (indices.empty()) ThrowInputError("the take has no frames to replay");
  take_.reserve(indices.size());
  for (int index : indices) {
    capture::FrameSet frame = source.Read(index);
    if (frame.num_missing() > 0) {
      ThrowInputError("frame {} cannot be replayed: {}", index,
                      frame.MissingSummary(cameras_));
    }
    take_.push_back(std::move(frame));
  }
}

int64_t ReplaySource::bytes() const {
  int64_t total = 0;
  for (const capture::FrameSet& frame : take_) {
    for (const cv::Mat& image : frame.images)
      total += static_cast<int64_t>(image.total() * image.elemSize());
  }
  return total;
}

void ReplaySource::Run(const Offer& offer, const std::function<bool()>& stop) {
  const int n = num_frames();
  const auto period = std::chrono::duration<double>(1.0 / fps_);
  // A little ahead, so that the first arrival is on time too.
  const LiveClock::time_point start = LiveClock::now() + std::chrono::milliseconds(5);
  for (int64_t k = 0;; ++k) {
    if (!loop_ && k >= n) break;
    if (seconds_ > 0 && k >= static_cast<int64_t>(seconds_ * fps_ + 1e-9)) break;
    if (stop && stop()) break;
    const LiveClock::time_point arrival =
        start + std::chrono::duration_cast<LiveClock::duration>(period * k);
    std::this_thread::sleep_until(arrival);
    offer(take_[k % n], arrival);
  }
}

void LiveOptions::Check() const {
  if (max_in_flight < 1 || max_in_flight > 64)
    ThrowInputError("--in-flight must be in [1, 64], got {}", max_in_flight);
  if (threads < 0) ThrowInputError("--threads must be >= 0, got {}", threads);
}

FrameProcessorOptions LiveProcessorDefaults() {
  FrameProcessorOptions o;
  o.downscale = 2;
  o.hull.voxel_size = 0.01;
  o.cleanup.smooth_iterations = 0;
  o.cleanup.target_triangles = 0;  // a 1 cm hull is below any budget worth its time
  o.texture = TextureChoice::kVertex;
  o.analyze_topology = false;
  o.track_regions = true;
  // Frames in flight (LiveOptions) keep the cores busy.
  o.threads_per_frame = 1;
  return o;
}

LiveReport RunLive(const FrameProcessor& processor, LiveSource& source,
                   const LiveOptions& options, const LiveSink& sink,
                   const std::function<bool()>& stop) {
  options.Check();
  std::vector<std::string> rig_cameras;
  for (const core::Camera& camera : processor.rig().cameras)
    rig_cameras.push_back(camera.name);
  if (source.cameras() != rig_cameras) {
    ThrowInputError(
        "the live source's cameras ({}) are not the calibration's ({}), in that order",
        fmt::join(source.cameras(), ", "), fmt::join(rig_cameras, ", "));
  }
  LiveReport report;
  report.fps_offered = source.fps();
  report.threads =
      options.threads > 0 ? options.threads : tbb::info::default_concurrency();
  report.max_in_flight = options.max_in_flight;

  struct Job {
    int64_t sequence = 0;
    capture::FrameSet frame;
    LiveClock::time_point arrival;
    FrameResult result;
    std::string glb;
    double encode_ms = 0;
  };
  using JobPtr = std::shared_ptr<Job>;

  // Filled by the sink node, which runs one frame at a time.
  std::vector<double> latency, segment, hull, cleanup, colour, encode, process;
  std::vector<int> triangles;
  int64_t camera_images = 0, within_region = 0;
  std::map<std::string, int> warnings;
  LiveClock::time_point first_arrival{}, last_arrival{}, last_done{};
  bool any_arrival = false;

  // This thread works in the arena (waiting for the graph), the source's
  // clock runs on a thread of its own: `threads` threads compute.
  tbb::task_arena arena(report.threads);
  std::unique_ptr<tbb::flow::graph> graph;
  using Limiter = tbb::flow::limiter_node<JobPtr>;
  using Process = tbb::flow::function_node<JobPtr, JobPtr>;
  using Order = tbb::flow::sequencer_node<JobPtr>;
  using Deliver = tbb::flow::function_node<JobPtr, tbb::flow::continue_msg>;
  using Release = tbb::flow::function_node<JobPtr, tbb::flow::continue_msg>;
  std::unique_ptr<Limiter> limiter;
  std::unique_ptr<Process> process_node;
  std::unique_ptr<Release> release;
  std::unique_ptr<Order> order;
  std::unique_ptr<Deliver> deliver;
  arena.execute([&] {
    // Built inside the arena, so the graph's tasks run there.
    graph = std::make_unique<tbb::flow::graph>();
    limiter = std::make_unique<Limiter>(*graph, options.max_in_flight);
    process_node =
        std::make_unique<Process>(*graph, tbb::flow::unlimited, [&processor](JobPtr job) {
          job->result = processor.Process(job->frame);
          if (job->result.ok && !job->result.empty) {
            const LiveClock::time_point t = LiveClock::now();
            job->glb = mesh::EncodeGlb(job->result.mesh);
            job->encode_ms = MsBetween(t, LiveClock::now());
          }
          job->frame = {};  // the images go back to the source now
          return job;
        });
    order = std::make_unique<Order>(
        *graph, [](const JobPtr& job) { return static_cast<size_t>(job->sequence); });
    deliver = std::make_unique<Deliver>(*graph, tbb::flow::serial, [&](JobPtr job) {
      const FrameResult& r = job->result;
      for (const std::string& w : r.warnings) ++warnings[w];
      if (!r.ok) ++warnings[r.error];
      if (!r.ok || r.empty) {
        ++report.frames_failed;
        return tbb::flow::continue_msg();
      }
      if (sink) {
        LiveOutput output;
        output.index = r.index;
        output.sequence = job->sequence;
        output.arrival_s =
            std::chrono::duration<double>(job->arrival - first_arrival).count();
        output.result = &r;
        output.glb = std::move(job->glb);
        sink(output);
      }
      last_done = LiveClock::now();
      ++report.frames_done;
      latency.push_back(MsBetween(job->arrival, last_done));
      segment.push_back(r.times.segment_ms);
      hull.push_back(r.times.hull_ms);
      cleanup.push_back(r.times.cleanup_ms);
      colour.push_back(r.times.texture_ms);
      encode.push_back(job->encode_ms);
      process.push_back(r.times.total_ms + job->encode_ms);
      triangles.push_back(r.mesh.num_triangles());
      camera_images += processor.rig().size();
      within_region += r.cameras_within_region;
      report.region_overflows += r.region_overflows;
      return tbb::flow::continue_msg();
    });
    // A frame gives its slot back once processed, not once delivered: one
    // that waits in `order` behind an earlier, slower frame uses no core, and
    // while it held its slot arrivals were dropped with a core idle.
    release = std::make_unique<Release>(*graph, tbb::flow::unlimited, [](const JobPtr&) {
      return tbb::flow::continue_msg();
    });
    tbb::flow::make_edge(*limiter, *process_node);
    tbb::flow::make_edge(*process_node, *release);
    tbb::flow::make_edge(*release, limiter->decrementer());
    tbb::flow::make_edge(*process_node, *order);
    tbb::flow::make_edge(*order, *deliver);
  });

  // Before the clock: every frame in flight's state made, and a frame
  // through each, so the first arrivals do not wait for allocations (the
  // first frames took 0.4-0.9 s, and each held a slot for that long).
  processor.Reserve(options.max_in_flight);
  if (const capture::FrameSet* warm = source.WarmUpFrame()) {
    arena.execute([&] {
      tbb::parallel_for(0, options.max_in_flight, [&](int) { processor.Process(*warm); });
    });
  }

  int64_t accepted = 0;
  const LiveSource::Offer offer = [&](const capture::FrameSet& frame,
                                      LiveClock::time_point arrival) {
    if (!any_arrival) {
      first_arrival = arrival;
      any_arrival = true;
    }
    last_arrival = arrival;
    ++report.frames_offered;
    auto job = std::make_shared<Job>();
    job->sequence = accepted;
    job->frame = frame;  // shares the pixels
    job->arrival = arrival;
    if (!limiter->try_put(job)) {
      ++report.frames_dropped;
      return false;
    }
    ++accepted;
    return true;
  };
  // The graph is not done while the source may still offer frames, though it
  // is idle between two arrivals.
  graph->reserve_wait();
  const double cpu_start = ProcessCpuSeconds();
  // A frame that throws (bad input: an image of the wrong size) ends the
  // run: the source is told to stop, and the error is rethrown here.
  std::atomic<bool> failed{false};
  const std::function<bool()> stop_source = [&] { return failed || (stop && stop()); };
  std::exception_ptr source_error, graph_error;
  std::thread clock([&] {
    try {
      source.Run(offer, stop_source);
    } catch (...) {
      source_error = std::current_exception();
    }
    graph->release_wait();
  });
  try {
    arena.execute([&] { graph->wait_for_all(); });
  } catch (...) {
    graph_error = std::current_exception();
    failed = true;
  }
  clock.join();
  if (graph_error) {
    arena.execute([&] { graph->wait_for_all(); });  // the rest of the cancelled graph
    std::rethrow_exception(graph_error);
  }
  if (source_error) std::rethrow_exception(source_error);
  const double cpu_seconds = ProcessCpuSeconds() - cpu_start;
  if (report.frames_done + report.frames_failed > 0) {
    report.cpu_ms_per_frame =
        1000 * cpu_seconds / (report.frames_done + report.frames_failed);
  }

  if (any_arrival) {
    const double offered_s = report.frames_offered / report.fps_offered;
    const double done_s =
        report.frames_done > 0
            ? std::chrono::duration<double>(last_done - first_arrival).count()
            : 0.0;
    report.seconds = std::max(offered_s, done_s);
    // Models per second of the take: the arrivals' rate (their intervals
    // over their span) times the share of them that became models. The
    // frames' own delay is the latency, not a cost to the rate: a take
    // offered at 25 fps whose every frame is done reads 25 whatever the
    // first and the last frame's latencies (the span from the first model
    // to the last read 24.97 so, its ends a few ms apart in latency).
    const double arrivals_s =
        std::chrono::duration<double>(last_arrival - first_arrival).count();
    if (report.frames_offered >= 2 && arrivals_s > 0) {
      const double arrival_fps = (report.frames_offered - 1) / arrivals_s;
      report.fps_achieved =
          arrival_fps * report.frames_done / static_cast<double>(report.frames_offered);
    }
  }
  report.latency = Summarize(latency);
  report.stages = {{"segment", Summarize(segment)}, {"hull", Summarize(hull)},
                   {"cleanup", Summarize(cleanup)}, {"colour", Summarize(colour)},
                   {"encode", Summarize(encode)},   {"process", Summarize(process)}};
  if (!triangles.empty()) {
    std::nth_element(triangles.begin(), triangles.begin() + triangles.size() / 2,
                     triangles.end());
    report.triangles_median = triangles[triangles.size() / 2];
  }
  if (camera_images > 0)
    report.region_share = static_cast<double>(within_region) / camera_images;
  for (const auto& [text, count] : warnings)
    report.warnings.push_back(count > 1 ? fmt::format("{} (x{})", text, count) : text);
  report.peak_rss_bytes = core::PeakResidentBytes();
  return report;
}

std::string LiveReport::ToJson(const std::string& options_json) const {
  nlohmann::json stages_json = nlohmann::json::object();
  for (const auto& [name, s] : stages) stages_json[name] = SummaryJson(s);
  nlohmann::json j = {
      {"format", "studio4d-live"},
      {"version", 1},
      {"fps_offered", fps_offered},
      {"fps_achieved", fps_achieved},
      {"frames_offered", frames_offered},
      {"frames_done", frames_done},
      {"frames_dropped", frames_dropped},
      {"frames_failed", frames_failed},
      {"seconds", seconds},
      {"latency_ms", SummaryJson(latency)},
      {"stage_ms", stages_json},
      {"cpu_ms_per_frame", cpu_ms_per_frame},
      {"triangles_median", triangles_median},
      {"segment_regions", {{"share", region_share}, {"overflows", region_overflows}}},
      {"threads", threads},
      {"max_in_flight", max_in_flight},
      {"peak_rss_mb", peak_rss_bytes / 1048576.0},
      {"warnings", warnings}};
  j["options"] = options_json.empty() ? nlohmann::json::object()
                                      : nlohmann::json::parse(options_json);
  return j.dump(2) + "\n";
}

std::string LiveReport::ToString() const {
  std::string out = fmt::format(
      "frames        {} offered at {:.1f} fps, {} done, {} dropped, {} without a model\n"
      "rate          {:.2f} fps achieved over {:.1f} s ({} threads, {} frames in "
      "flight)\n"
      "latency       p50 {:.0f} ms, p95 {:.0f} ms, max {:.0f} ms (arrival to model)\n",
      frames_offered, fps_offered, frames_done, frames_dropped, frames_failed,
      fps_achieved, seconds, threads, max_in_flight, latency.median_ms, latency.p95_ms,
      latency.max_ms);
  out += "per frame    ";
  for (const auto& [name, s] : stages)
    out += fmt::format(" {} {:.1f}", name, s.median_ms);
  out += fmt::format(
      " ms (medians)\ncpu           {:.1f} ms a frame (all threads; {:.1f} fps if the "
      "cores were free)\nregions       {:.0f}% of the images segmented around the last "
      "silhouette only, {} reached their region's edge\nmodel         {} triangles "
      "(median), peak RSS {}\n",
      cpu_ms_per_frame, cpu_ms_per_frame > 0 ? 1000.0 * threads / cpu_ms_per_frame : 0.0,
      100 * region_share, region_overflows, triangles_median,
      core::FormatBytes(peak_rss_bytes));
  for (const std::string& w : warnings) out += "warning       " + w + "\n";
  return out;
}

}  // namespace studio4d::pipeline
