// `studio4d live`: a capture replayed as cameras would deliver it, through the
// frame path as frames arrive, the models streamed to the web viewer; a thin
// wrapper over pipeline::RunLive and view::ViewServer.
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <thread>

#include <fmt/ranges.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "studio4d/acquire/aravis_camera.h"
#include "studio4d/acquire/rig_config.h"
#include "studio4d/capture/capture.h"
#include "studio4d/capture/frame_source.h"
#include "studio4d/cli/commands.h"
#include "studio4d/cli/stage_flags.h"
#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/memory.h"
#include "studio4d/pipeline/live.h"
#include "studio4d/pipeline/live_cameras.h"
#include "studio4d/pipeline/sequence.h"
#include "studio4d/view/live_feed.h"
#include "studio4d/view/server.h"

namespace studio4d::cli {

namespace {

volatile std::sig_atomic_t g_interrupted = 0;
void OnInterrupt(int) { g_interrupted = 1; }

}  // namespace

int RunLive(int argc, char** argv) {
  CLI::App app(
      "Replay a capture as live cameras would deliver it and reconstruct each frame as "
      "it arrives: segment (half resolution) -> visual hull (1 cm) -> vertex colours, "
      "streamed to the web viewer with --port; writes only the --report.",
      "live");
  std::string capture_dir, calib, report_path, frames, bbox, texture = "vertex", rig_path;
  double paced = 0, seconds = 0;
  bool loop = false;
  int port = -1;
  std::string host = "127.0.0.1";
  pipeline::LiveOptions live;
  pipeline::FrameProcessorOptions processor = pipeline::LiveProcessorDefaults();
  app.add_option("--capture", capture_dir,
                 "capture folder: its take is replayed (frames/), and its background/ "
                 "and capture.json's volume are used")
      ->required();
  app.add_option("--cameras", rig_path,
                 "RIG.json: take the frames from these GigE Vision cameras instead of "
                 "replaying the capture's take");
  app.add_option("--calib", calib, "calib.json of the rig")->required();
  app.add_option("--paced", paced,
                 "frames per second to replay at (default: the capture's fps)");
  app.add_flag("--loop", loop, "start the take again after its last frame");
  app.add_option("--seconds", seconds,
                 "stop after this many seconds (default: at the take's end; with "
                 "--loop, 0 runs until Ctrl-C)");
  app.add_option("--frames", frames, "frame range A:B (B exclusive), A: or all");
  app.add_option("--port", port,
                 "serve the web viewer here and stream the models to it (0: any free "
                 "port); default: no viewer");
  app.add_option("--host", host, "address the viewer listens on")->capture_default_str();
  app.add_option("--report", report_path, "write live.json here");
  app.add_option(
         "--in-flight", live.max_in_flight,
         "frames being processed or waiting for a core; frames arriving beyond are "
         "dropped")
      ->capture_default_str();
  app.add_option("--threads", live.threads, "worker threads (0: all cores)")
      ->capture_default_str();
  app.add_option("--downscale", processor.downscale,
                 "process images at 1/N of the cameras' resolution")
      ->capture_default_str();
  app.add_option("--texture", texture, "vertex (colours per vertex) or off")
      ->capture_default_str();
  SegmentFlagText segment_text;
  AddSegmentFlags(app, &processor.segment, &segment_text);
  AddHullFlags(app, &processor.hull, &bbox);
  AddCleanupFlags(app, &processor.cleanup);
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  ApplySegmentFlags(segment_text, &processor.segment);
  ApplyHullFlags(bbox, &processor.hull);
  processor.texture = pipeline::ParseTextureChoice(texture);
  if (processor.texture == pipeline::TextureChoice::kAtlas) {
    ThrowInputError(
        "--texture atlas is not a live mode (hundreds of ms a frame); use vertex or off, "
        "or `studio4d run` for atlases");
  }
  if (port > 65535) ThrowInputError("--port must be in [0, 65535], got {}", port);
  live.Check();
  if (!report_path.empty()) {
    // Checked now, not after a long run that could not then be reported.
    const std::filesystem::path path(report_path);
    const std::filesystem::path parent =
        path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
    std::error_code error;
    if (std::filesystem::is_directory(path, error) ||
        !std::filesystem::is_directory(parent, error)) {
      ThrowInputError("--report {}: not a file in an existing folder", report_path);
    }
  }

  capture::OpenCaptureOptions open;
  open.check_all_sizes = false;  // the replay decodes its frames anyway
  const capture::CaptureInfo capture = capture::OpenCapture(capture_dir, open);
  const core::Rig calibration = core::ReadCalibJson(calib);
  core::Rig rig;
  rig.rms_px = calibration.rms_px;
  for (const std::string& name : capture.cameras)
    rig.cameras.push_back(calibration.Get(name));
  if (!processor.hull.bbox && capture.volume) {
    processor.hull.bbox = pipeline::VolumeBox(*capture.volume);
  }
  if (capture.background_indices.empty() &&
      segment::MethodNeedsBackground(processor.segment.method)) {
    ThrowInputError(
        "{}: no background frames (background/<camera>/NNNNNN.png); without them use "
        "--method chroma or dark",
        capture.root.string());
  }
  // Raw mosaics stay raw at half size: each RGGB quad is a half-size pixel
  // (FrameProcessorOptions::raw_rggb). A replayed Bayer take is a third of
  // the bytes in memory; Bayer cameras' frames are neither debayered at full
  // size nor balanced on the source's thread (the pipeline balances them
  // with RIG.json's gains).
  const bool halves = pipeline::HalvesRawMosaics(rig, processor.downscale);
  std::unique_ptr<pipeline::LiveSource> source;
  std::unique_ptr<capture::FrameSource> take;
  int take_frames = 0;
  if (!rig_path.empty()) {
    const acquire::RigConfig rig_config = acquire::ReadRigConfig(rig_path);
    std::vector<std::string> names;
    std::vector<std::array<double, 3>> white_balance;
    for (const acquire::CameraConfig& camera : rig_config.cameras) {
      names.push_back(camera.name);
      white_balance.push_back(camera.white_balance);
    }
    if (names != capture.cameras) {
      ThrowInputError(
          "--cameras {}: the cameras ({}) must be the capture's ({}), in order", rig_path,
          fmt::join(names, ", "), fmt::join(capture.cameras, ", "));
    }
    spdlog::info("live: opening {} cameras of {}", names.size(), rig_path);
    std::vector<std::unique_ptr<acquire::FrameStream>> streams =
        acquire::OpenCameras(rig_config);
    processor.raw_rggb = halves;
    for (const auto& stream : streams) {
      processor.raw_rggb &=
          stream->description().format.pixel_format == acquire::PixelFormat::kBayerRG8;
    }
    if (processor.raw_rggb) processor.raw_gains_rgb = white_balance;
    source = std::make_unique<pipeline::CameraLiveSource>(std::move(streams), names,
                                                          white_balance, rig_config.fps,
                                                          seconds, processor.raw_rggb);
  } else {
    processor.raw_rggb =
        halves && capture.bayer == capture::Bayer::kRGGB && capture.frame_videos.empty();
    if (processor.raw_rggb) {
      take = std::make_unique<capture::ImageFolderSource>(
          capture, capture::FrameKind::kTake, /*raw=*/true);
    } else {
      take = capture::OpenFrameSource(capture, capture::FrameKind::kTake);
    }
    const std::vector<int> indices = capture::SelectFrames(take->indices(), frames);
    spdlog::info("live: decoding {} frames of {} cameras into memory{}", indices.size(),
                 rig.size(), processor.raw_rggb ? " (raw Bayer mosaics)" : "");
    auto replay = std::make_unique<pipeline::ReplaySource>(
        *take, indices, paced > 0 ? paced : capture.fps, loop, seconds);
    spdlog::info("live: take in memory ({}); replaying at {:g} fps{}",
                 core::FormatBytes(static_cast<double>(replay->bytes())), replay->fps(),
                 loop ? ", looped" : "");
    take_frames = replay->num_frames();
    source = std::move(replay);
  }
  // The backgrounds are raw where the capture stores them so (a colour
  // capture's are taken as they are, already balanced).
  const pipeline::FrameProcessor frame_processor(
      rig,
      capture::ReadBackgrounds(
          capture, nullptr, processor.raw_rggb && capture.bayer == capture::Bayer::kRGGB),
      processor);

  std::shared_ptr<view::LiveFeed> feed;
  std::unique_ptr<view::ViewServer> server;
  std::thread server_thread;
  if (port >= 0) {
    pipeline::SequenceInfo info;
    info.fps = source->fps();
    info.live = true;
    if (processor.hull.bbox) {
      for (int a = 0; a < 3; ++a) {
        info.bbox_min[a] = static_cast<float>(processor.hull.bbox->min[a]);
        info.bbox_max[a] = static_cast<float>(processor.hull.bbox->max[a]);
      }
    }
    feed = std::make_shared<view::LiveFeed>(pipeline::SequenceJson(rig, info));
    view::ViewServerOptions server_options;
    server_options.live = feed;
    server_options.viewer_dir = view::FindViewerDir();
    server_options.host = host;
    server_options.port = port;
    server = std::make_unique<view::ViewServer>(server_options);
    if (!view::IsLoopback(host))
      spdlog::warn("listening on {}: other machines on the network can watch", host);
    // stdout, flushed: scripts (and the browser tests) read the URL from here.
    std::printf("studio4d live: streaming at %s\n", server->url().c_str());
    std::fflush(stdout);
    server_thread = std::thread([&server] { server->Run(); });
  }

  // Whatever ends the run early (an error thrown below) stops the server
  // first: a running thread must not outlive this scope.
  struct StopServer {
    view::ViewServer* server;
    std::thread* thread;
    ~StopServer() {
      if (thread->joinable()) {
        server->Stop();
        thread->join();
      }
    }
  } stop_server{server.get(), &server_thread};

  g_interrupted = 0;
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  const pipeline::LiveReport report = pipeline::RunLive(
      frame_processor, *source, live,
      [&feed](pipeline::LiveOutput& output) {
        if (feed) feed->Publish(output.index, output.arrival_s, std::move(output.glb));
      },
      [] { return g_interrupted != 0; });
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (feed) feed->Finish();

  std::printf("%s", report.ToString().c_str());
  if (!report_path.empty()) {
    nlohmann::json options = {{"capture", capture_dir},
                              {"calib", calib},
                              {"cameras", rig_path},
                              {"paced_fps", source->fps()},
                              {"loop", loop},
                              {"seconds", seconds},
                              {"frames", frames},
                              {"take_frames", take_frames},
                              {"downscale", processor.downscale},
                              {"raw_bayer", processor.raw_rggb},
                              {"voxel_m", processor.hull.voxel_size},
                              {"smooth_iterations", processor.cleanup.smooth_iterations},
                              {"texture", pipeline::TextureChoiceName(processor.texture)},
                              {"max_in_flight", live.max_in_flight},
                              {"threads", live.threads}};
    core::WriteFileAtomic(report_path, report.ToJson(options.dump()));
    std::printf("wrote %s\n", report_path.c_str());
  }
  if (server) {
    // Viewers keep the last model; the server stays until Ctrl-C so that it
    // can still be looked at.
    std::printf("stream ended; the viewer keeps the last model (Ctrl-C stops)\n");
    std::fflush(stdout);
    server_thread.join();
  }
  return report.frames_done > 0 ? 0 : 1;
}

}  // namespace studio4d::cli
