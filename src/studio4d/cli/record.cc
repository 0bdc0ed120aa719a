// `studio4d record`: RIG.json's cameras (or a subset) to a raw recording,
// see acquire/recorder.h and acquire/raw_format.h.
#include <csignal>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/acquire/aravis_camera.h"
#include "studio4d/acquire/recorder.h"
#include "studio4d/acquire/rig_config.h"
#include "studio4d/cli/commands.h"

namespace studio4d::cli {

namespace {
std::atomic<bool> g_interrupted{false};
extern "C" void OnInterrupt(int) { g_interrupted = true; }
}  // namespace

int RunRecord(int argc, char** argv) {
  CLI::App app(
      "Record synchronised raw video from the GigE Vision cameras of RIG.json: sets "
      "pixel "
      "format, region, exposure, gain, frame rate and trigger where each camera offers "
      "them, and streams every frame with its camera and host timestamps to "
      "OUT/<cam>.raw "
      "with an index OUT/<cam>.idx and OUT/recording.json (docs/acquisition.md). Ctrl-C "
      "ends the take early and cleanly.",
      "record");
  std::string config, out, cameras;
  acquire::RecordOptions options;
  app.add_option("--config", config, "RIG.json: the cameras and their settings")
      ->required();
  app.add_option("--out", out, "folder of the take (new or empty)")->required();
  app.add_option("--seconds", options.seconds, "length of the take")->required();
  app.add_option(
      "--cameras", cameras,
      "record only these RIG.json cameras, e.g. cam00,cam01 (one studio PC's)");
  app.add_option("--ring-frames", options.ring_frames,
                 "frame slots per camera between receiver and disk writer")
      ->capture_default_str();
  app.add_option("--lost-after", options.lost_after_s,
                 "seconds without a frame after which a camera counts as lost")
      ->capture_default_str();
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  const acquire::RigConfig rig = acquire::SelectCameras(
      acquire::ReadRigConfig(config), acquire::SplitCameraList(cameras));
  options.out_dir = out;
  options.Check(rig.fps);
  auto streams = acquire::OpenCameras(rig);
  options.cancel = &g_interrupted;
  options.on_progress = [](int64_t frames, double seconds) {
    spdlog::info("recording: {} frames in {:.0f} s", frames, seconds);
  };
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  const acquire::RecordReport report = acquire::Record(rig, std::move(streams), options);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  for (const auto& c : report.info.cameras) {
    const double fps =
        c.frames > 1 && c.last_host_time_ns > c.first_host_time_ns
            ? (c.frames - 1) * 1e9 / (c.last_host_time_ns - c.first_host_time_ns)
            : 0.0;
    spdlog::info(
        "{}: {} frames ({:.2f} fps), {} dropped by the network, {} by the disk, {} "
        "incomplete{}",
        c.config.name, c.frames, fps, c.dropped, c.ring_drops, c.incomplete,
        c.lost ? fmt::format(", LOST: {}", c.lost_reason) : "");
  }
  const double mb = report.bytes / 1e6;
  spdlog::info(
      "{}: {} cameras, {} frames, {:.1f} MB in {:.1f} s ({:.1f} MB/s), {} dropped, "
      "{} incomplete; most frames waiting for the disk: {} of {}",
      report.info.status, report.info.cameras.size(), report.frames(), mb, report.seconds,
      mb / report.seconds, report.dropped(), report.incomplete(), report.ring_high_water,
      options.ring_frames);
  if (report.disk_full) {
    spdlog::error(
        "the disk filled up: {} ends at its last whole frame (every file readable); "
        "free space or record to a larger disk",
        out);
    return 1;
  }
  return 0;
}

}  // namespace studio4d::cli
