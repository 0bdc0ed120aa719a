// The one-command run over a capture (see run.h).
#include "studio4d/pipeline/run.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/info.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "studio4d/calib/calibrate.h"
#include "studio4d/capture/capture.h"
#include "studio4d/capture/frame_source.h"
#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/version.h"
#include "studio4d/mesh/gltf.h"
#include "studio4d/pipeline/report.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace studio4d::pipeline {

namespace {
using Clock = std::chrono::steady_clock;
double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

json MatrixJson(const Eigen::Matrix3d& m) {
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2)});
  return rows;
}
}  // namespace

void RunOptions::Check() const {
  if (capture_dir.empty()) ThrowInputError("--capture is required");
  if (out_dir.empty()) ThrowInputError("--out is required");
  if (threads < 0 || threads > 1024)
    ThrowInputError("--threads must be in [0, 1024], got {}", threads);
  if (frames_per_thread < 1 || frames_per_thread > 16) {
    ThrowInputError("frames_per_thread must be in [1, 16], got {}", frames_per_thread);
  }
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    ThrowInputError("--jpeg-quality must be in [1, 100], got {}", jpeg_quality);
  }
  if (!(board_height_m >= 0 && board_height_m < 1)) {
    ThrowInputError("board_height_m must be in [0, 1) m, got {}", board_height_m);
  }
  processor.Check();
}

std::string RunReport::ToString() const {
  std::vector<double> seg, hull, tex, total;
  int64_t triangles = 0, bytes = 0;
  for (const RunFrame& f : frames) {
    if (!f.ok || f.empty) continue;
    seg.push_back(f.times.segment_ms);
    hull.push_back(f.times.hull_ms);
    tex.push_back(f.times.texture_ms);
    total.push_back(f.times.total_ms + f.write_ms);
    triangles += f.triangles;
    bytes += f.bytes;
  }
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const double n = std::max<size_t>(seg.size(), 1);
  return fmt::format(
      "calibration   {}\n"
      "frames        {} done, {} skipped, {} empty, in {:.1f} s ({:.2f} frames/s, {} "
      "threads)\n"
      "per frame     segment {:.0f} ms, hull {:.0f} ms, texture {:.0f} ms, all {:.0f} ms "
      "(medians, one frame's own time)\n"
      "meshes        {:.0f} triangles, {:.2f} MB a frame on average\n",
      calibration, frames_done, frames_skipped, frames_empty, seconds,
      seconds > 0 ? frames_done / seconds : 0.0, threads, median(seg), median(hull),
      median(tex), median(total), triangles / n, bytes / n / 1e6);
}

RunReport RunPipeline(const RunOptions& options, const RunProgress& progress) {
  options.Check();
  const auto start = Clock::now();
  RunReport report;
  capture::OpenCaptureOptions open;
  open.check_all_sizes = false;  // each image's size is checked when it is read
  const capture::CaptureInfo capture = capture::OpenCapture(options.capture_dir, open);
  const std::vector<int> frames =
      capture::SelectFrames(capture.frame_indices, options.frames);
  if (capture.background_indices.empty()) {
    ThrowInputError(
        "{}: no background frames; segmentation needs images of the empty studio in "
        "background/<camera>/NNNNNN.png",
        capture.root.string());
  }
  const Workspace workspace(options.out_dir);
  workspace.Create();

  const int threads =
      options.threads > 0 ? options.threads : tbb::info::default_concurrency();
  report.threads = threads;
  tbb::task_arena arena(threads);

  // 1. The rig, in the capture's camera order.
  auto phase = Clock::now();
  core::Rig calib;
  bool studio_frame = true;  // false: calibrated in a camera's frame
  if (!options.calib_path.empty()) {
    calib = core::ReadCalibJson(options.calib_path);
    report.calibration = fmt::format("given: {}", options.calib_path.string());
  } else {
    if (capture.calibration_indices.empty()) {
      ThrowInputError(
          "{}: no calibration/ images and no --calib; give a calib.json or the "
          "chessboard "
          "images",
          capture.root.string());
    }
    spdlog::info("run: calibrating {} cameras from {} board views", capture.num_cameras(),
                 capture.calibration_indices.size());
    calib::CalibrateOptions calib_options;
    calib_options.num_threads = threads;
    calib_options.world.board_height_m = options.board_height_m;
    // Detection is the long part; done once, reused if the world frame has
    // to fall back.
    const calib::RigDetections detections = arena.execute([&] {
      return calib::DetectRig(calib::ImagesFromCapture(capture), calib_options.detector,
                              threads);
    });
    calib::CalibrationResult result;
    try {
      result =
          arena.execute([&] { return calib::CalibrateRig(detections, calib_options); });
    } catch (const InputError& floor_error) {
      // Few cameras may see the floor board that sets the world frame; a
      // take is not lost for it: the first camera's frame becomes the world,
      // and the report says so.
      calib::CalibrateOptions fallback = calib_options;
      fallback.world.kind = calib::WorldFrameOptions::Kind::kCamera;
      fallback.world.camera = capture.cameras.front();
      try {
        result = arena.execute([&] { return calib::CalibrateRig(detections, fallback); });
      } catch (const InputError&) {
        throw floor_error;
      }
      spdlog::warn(
          "run: the floor board did not give a world frame ({}); the world is camera "
          "{}'s "
          "frame instead (Z is not up: give --calib for a studio frame)",
          floor_error.what(), fallback.world.camera);
      studio_frame = false;
      result.summary.world_frame =
          fmt::format("camera {}'s frame (no usable floor-board view: {})",
                      fallback.world.camera, floor_error.what());
    }
    calib = result.rig;
    report.calibration_rms_px = result.summary.rms_px;
    report.calibration =
        fmt::format("calibrated {} cameras, RMS {:.3f} px; {}", result.rig.size(),
                    result.summary.rms_px, result.summary.world_frame);
  }
  core::Rig rig;
  rig.rms_px = calib.rms_px;
  for (const std::string& name : capture.cameras) rig.cameras.push_back(calib.Get(name));
  // Images of another size than the calibration's would fail (or worse, fit
  // a wrong model) on every frame: say it once, before any work.
  for (int c = 0; c < rig.size(); ++c) {
    const cv::Size size = capture.image_sizes[c];
    if (!size.empty() &&
        (size.width != rig.cameras[c].width || size.height != rig.cameras[c].height)) {
      ThrowInputError(
          "camera '{}': the capture's images are {}x{} but the calibration's camera is "
          "{}x{}; use the calibration of these images (or images of that size)",
          rig.cameras[c].name, size.width, size.height, rig.cameras[c].width,
          rig.cameras[c].height);
    }
  }
  core::WriteCalibJson(rig, workspace.CalibPath());
  report.calibrate_s = SecondsSince(phase);

  // 2. Background models and the per-frame processor.
  FrameProcessorOptions processor_options = options.processor;
  // capture.json's volume is in the studio frame: useless in a camera's.
  if (!processor_options.hull.bbox && capture.volume && studio_frame) {
    hull::Box box;
    for (int a = 0; a < 3; ++a) {
      box.min[a] = capture.volume->min[a];
      box.max[a] = capture.volume->max[a];
    }
    processor_options.hull.bbox = box;
  }
  processor_options.keep_masks = options.save_masks;
  const capture::ImageFolderSource backgrounds_source(capture,
                                                      capture::FrameKind::kBackground);
  std::vector<std::vector<cv::Mat>> backgrounds(capture.num_cameras());
  for (int index : capture.background_indices) {
    const capture::FrameSet set = backgrounds_source.Read(index);
    if (set.num_missing() > 0) {
      ThrowInputError("{}: background frame {}: {}", capture.root.string(), index,
                      set.MissingSummary(capture.cameras));
    }
    for (int c = 0; c < capture.num_cameras(); ++c)
      backgrounds[c].push_back(set.images[c]);
  }
  const FrameProcessor processor(rig, std::move(backgrounds), processor_options);
  const capture::ImageFolderSource source(capture, capture::FrameKind::kTake);

  // 3. Frames through the pipeline. Outputs of frames outside this run go
  // first, so the folder describes this run only.
  workspace.RemoveFramesExcept(frames);
  mesh::GlbWriteOptions glb;
  glb.texture_codec = mesh::GlbWriteOptions::TextureCodec::kJpeg;
  glb.jpeg_quality = options.jpeg_quality;
  const bool temporal = options.processor.texturing.temporal_weight > 0 &&
                        options.processor.texture == TextureChoice::kAtlas;
  texture::TemporalState previous;
  report.frames.resize(frames.size());
  size_t next = 0;
  int done = 0;
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f),
                  hi = Eigen::Vector3f::Constant(-1e30f);
  auto process = [&](size_t slot) {
    const capture::FrameSet set = source.Read(frames[slot]);
    auto result = std::make_shared<FrameResult>(
        processor.Process(set, temporal && !previous.empty() ? &previous : nullptr));
    return std::make_pair(slot, result);
  };
  using Item = std::pair<size_t, std::shared_ptr<FrameResult>>;
  auto write = [&](const Item& item) {
    const auto write_start = Clock::now();
    const FrameResult& r = *item.second;
    RunFrame& f = report.frames[item.first];
    f.index = r.index;
    f.ok = r.ok;
    f.error = r.error;
    f.empty = r.empty;
    f.warnings = r.warnings;
    f.times = r.times;
    const fs::path mesh_path = workspace.MeshPath(r.index);
    std::error_code ec;
    if (!r.ok || r.empty) {
      // No stale mesh of an earlier run beside this run's report.
      fs::remove(mesh_path, ec);
    } else {
      f.triangles = r.mesh.num_triangles();
      f.vertices = r.mesh.num_vertices();
      f.watertight = r.topology.IsClosedManifold();
      f.unseen_share = r.texture.unseen_share();
      f.charts = r.texture.charts;
      f.atlas_width = r.texture.atlas_width;
      f.atlas_height = r.texture.atlas_height;
      mesh::GlbWriteOptions frame_glb = glb;
      frame_glb.name = "frame_" + Workspace::FrameStem(r.index);
      mesh::WriteGlb(mesh_path, r.mesh, frame_glb);
      f.bytes = static_cast<int64_t>(fs::file_size(mesh_path));
      const auto [a, b] = r.mesh.Bounds();
      lo = lo.cwiseMin(a);
      hi = hi.cwiseMax(b);
    }
    if (options.save_masks && r.ok) {
      for (int c = 0; c < rig.size(); ++c) {
        core::WriteImage(workspace.MaskPath(rig.cameras[c].name, r.index), r.masks[c]);
      }
    }
    if (temporal && r.ok && !r.empty) {
      previous = texture::MakeTemporalState(r.mesh, r.labels);
    }
    f.write_ms =
        std::chrono::duration<double, std::milli>(Clock::now() - write_start).count();
    ++done;
    if (!r.ok) spdlog::warn("{}", r.error);
    for (const std::string& w : r.warnings) spdlog::debug("frame {}: {}", r.index, w);
    if (progress) progress(f, done, static_cast<int>(frames.size()));
  };
  arena.execute([&] {
    // With temporal stability a frame needs the one before: one at a time.
    const size_t tokens =
        temporal ? 1 : static_cast<size_t>(threads * options.frames_per_thread);
    tbb::parallel_pipeline(
        tokens,
        tbb::make_filter<void, size_t>(tbb::filter_mode::serial_in_order,
                                       [&](tbb::flow_control& fc) -> size_t {
                                         if (next >= frames.size()) {
                                           fc.stop();
                                           return 0;
                                         }
                                         return next++;
                                       }) &
            tbb::make_filter<size_t, Item>(
                temporal ? tbb::filter_mode::serial_in_order : tbb::filter_mode::parallel,
                process) &
            tbb::make_filter<Item, void>(tbb::filter_mode::serial_in_order, write));
  });
  for (const RunFrame& f : report.frames) {
    report.frames_done += f.ok;
    report.frames_skipped += !f.ok;
    report.frames_empty += f.ok && f.empty;
  }
  report.seconds = SecondsSince(start);

  // 4. sequence.json: what the viewer needs.
  json sequence_frames = json::array();
  for (const RunFrame& f : report.frames) {
    if (!f.ok || f.empty) continue;
    sequence_frames.push_back({{"index", f.index},
                               {"time", f.index / capture.fps},
                               {"file", Workspace::RelativeMeshPath(f.index)},
                               {"bytes", f.bytes}});
  }
  json cameras = json::array();
  for (const core::Camera& c : rig.cameras) {
    cameras.push_back({{"name", c.name},
                       {"width", c.width},
                       {"height", c.height},
                       {"K", MatrixJson(c.K)},
                       {"dist", c.dist},
                       {"R", MatrixJson(c.R)},
                       {"t", {c.t.x(), c.t.y(), c.t.z()}}});
  }
  if (sequence_frames.empty()) {
    lo.setZero();
    hi.setZero();
  }
  const json sequence = {
      {"format", "studio4d-sequence"},
      {"version", 1},
      {"fps", capture.fps},
      {"units", "m"},
      {"up", "z"},
      {"frames", sequence_frames},
      {"bbox", {{"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}}},
      {"cameras", cameras},
      {"report", "report.html"}};
  core::WriteFileAtomic(workspace.SequencePath(), sequence.dump(1) + "\n");
  WriteRunReports(workspace, rig, options, report);
  return report;
}

}  // namespace studio4d::pipeline
