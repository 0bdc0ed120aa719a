// The one-command run over a capture (see run.h).
#include "studio4d/pipeline/run.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <optional>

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
#include "studio4d/core/durable_writes.h"
#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/fingerprint.h"
#include "studio4d/core/version.h"
#include "studio4d/mesh/gltf.h"
#include "studio4d/pipeline/report.h"
#include "studio4d/pipeline/sequence.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace studio4d::pipeline {

namespace {
using Clock = std::chrono::steady_clock;
double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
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
  const std::string kept =
      frames_reused > 0 || calibration_reused
          ? fmt::format(
                "resumed       {} frames{} kept from an earlier run of this take\n",
                frames_reused, calibration_reused ? " and the calibration" : "")
          : "";
  return kept + fmt::format(
                    "calibration   {}\n"
                    "frames        {} done, {} skipped, {} empty, in {:.1f} s ({:.2f} "
                    "frames/s, {} "
                    "threads)\n"
                    "per frame     segment {:.0f} ms, hull {:.0f} ms, texture {:.0f} ms, "
                    "all {:.0f} ms "
                    "(medians, one frame's own time)\n"
                    "meshes        {:.0f} triangles, {:.2f} MB a frame on average\n",
                    calibration, frames_done, frames_skipped, frames_empty, seconds,
                    seconds > 0 ? frames_done / seconds : 0.0, threads, median(seg),
                    median(hull), median(tex), median(total), triangles / n,
                    bytes / n / 1e6);
}

namespace {

// A frame's record: what the report and sequence.json need of it.
json FrameJson(const RunFrame& f) {
  return {{"index", f.index},
          {"ok", f.ok},
          {"error", f.error},
          {"empty", f.empty},
          {"triangles", f.triangles},
          {"vertices", f.vertices},
          {"watertight", f.watertight},
          {"bytes", f.bytes},
          {"unseen_share", f.unseen_share},
          {"charts", f.charts},
          {"atlas", {f.atlas_width, f.atlas_height}},
          {"ms",
           {f.times.segment_ms, f.times.hull_ms, f.times.cleanup_ms, f.times.texture_ms,
            f.times.total_ms, f.write_ms}},
          {"warnings", f.warnings},
          {"bounds", {f.bounds_min, f.bounds_max}}};
}

RunFrame FrameFromJson(const json& j) {
  RunFrame f;
  f.index = j.at("index").get<int>();
  f.ok = j.at("ok").get<bool>();
  f.error = j.at("error").get<std::string>();
  f.empty = j.at("empty").get<bool>();
  f.triangles = j.at("triangles").get<int>();
  f.vertices = j.at("vertices").get<int>();
  f.watertight = j.at("watertight").get<bool>();
  f.bytes = j.at("bytes").get<int64_t>();
  f.unseen_share = j.at("unseen_share").get<double>();
  f.charts = j.at("charts").get<int>();
  f.atlas_width = j.at("atlas").at(0).get<int>();
  f.atlas_height = j.at("atlas").at(1).get<int>();
  const json& ms = j.at("ms");
  f.times = {ms.at(0).get<double>(), ms.at(1).get<double>(), ms.at(2).get<double>(),
             ms.at(3).get<double>(), ms.at(4).get<double>()};
  f.write_ms = ms.at(5).get<double>();
  f.warnings = j.at("warnings").get<std::vector<std::string>>();
  f.bounds_min = j.at("bounds").at(0).get<std::array<float, 3>>();
  f.bounds_max = j.at("bounds").at(1).get<std::array<float, 3>>();
  return f;
}

// The texture state a frame leaves for the next (temporal stability), as
// binary side data of its record.
constexpr char kStateMagic[8] = {'S', '4', 'D', 'S', 'T', 'A', 'T', '1'};

void WriteState(const fs::path& path, const texture::TemporalState& state) {
  std::string bytes(kStateMagic, sizeof(kStateMagic));
  const int64_t n = static_cast<int64_t>(state.labels.size());
  bytes.append(reinterpret_cast<const char*>(&n), sizeof(n));
  bytes.append(reinterpret_cast<const char*>(state.centroids.data()),
               state.centroids.size() * sizeof(Eigen::Vector3f));
  bytes.append(reinterpret_cast<const char*>(state.labels.data()),
               state.labels.size() * sizeof(int));
  core::WriteFileAtomic(path, bytes);
}

// nullopt when absent or damaged (the frame is then redone).
std::optional<texture::TemporalState> ReadState(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return std::nullopt;
  const std::string bytes = core::ReadTextFile(path);
  int64_t n = 0;
  if (bytes.size() < sizeof(kStateMagic) + sizeof(n) ||
      bytes.compare(0, sizeof(kStateMagic), kStateMagic, sizeof(kStateMagic)) != 0) {
    return std::nullopt;
  }
  std::memcpy(&n, bytes.data() + sizeof(kStateMagic), sizeof(n));
  const size_t header = sizeof(kStateMagic) + sizeof(n);
  if (n < 0 || bytes.size() != header + n * (sizeof(Eigen::Vector3f) + sizeof(int))) {
    return std::nullopt;
  }
  texture::TemporalState state;
  state.centroids.resize(n);
  state.labels.resize(n);
  std::memcpy(static_cast<void*>(state.centroids.data()), bytes.data() + header,
              n * sizeof(Eigen::Vector3f));
  std::memcpy(state.labels.data(), bytes.data() + header + n * sizeof(Eigen::Vector3f),
              n * sizeof(int));
  return state;
}

// The take: capture.json and the first frame's stored bytes (distinct takes
// differ there, if only in sensor noise; a moved folder stays the same take).
std::string TakeFingerprint(const capture::CaptureInfo& capture,
                            const capture::FrameSource& take) {
  core::Fingerprint f;
  f.Add("take").AddFile(capture.root / "capture.json");
  if (!take.indices().empty()) f.Add(take.Fingerprint(take.indices().front()));
  return f.Hex();
}

// What calib.json is made from.
std::string CalibrationFingerprint(const RunOptions& options,
                                   const capture::CaptureInfo& capture) {
  core::Fingerprint f;
  f.Add(kVersion);
  for (const std::string& name : capture.cameras) f.Add(name);
  if (!options.calib_path.empty()) {
    f.Add("given").AddFile(options.calib_path);
    return f.Hex();
  }
  f.Add("calibrated")
      .Add(fmt::format("{} {} {:.17g} {:.17g}", capture.board.cols, capture.board.rows,
                       capture.board.square, options.board_height_m));
  const capture::ImageFolderSource calibration(capture, capture::FrameKind::kCalibration);
  for (int index : capture.calibration_indices) f.Add(calibration.Fingerprint(index));
  return f.Hex();
}

// A frame's outputs as its record says they are.
bool OutputsPresent(const Workspace& workspace, const RunFrame& f, const core::Rig& rig,
                    bool save_masks) {
  std::error_code ec;
  if (f.ok && !f.empty) {
    const fs::path mesh_path = workspace.MeshPath(f.index);
    if (!fs::is_regular_file(mesh_path, ec) ||
        static_cast<int64_t>(fs::file_size(mesh_path, ec)) != f.bytes) {
      return false;
    }
  }
  if (save_masks && f.ok) {
    for (const core::Camera& c : rig.cameras) {
      if (!fs::is_regular_file(workspace.MaskPath(c.name, f.index), ec)) return false;
    }
  }
  return true;
}

// A result folder this run made that still holds no file when the run ends
// (it failed before its first output: the calibration, say) is removed, so
// that a failed run leaves nothing behind; a folder that held anything is
// left as it was.
class RemoveIfLeftEmpty {
 public:
  explicit RemoveIfLeftEmpty(fs::path root)
      : root_(std::move(root)), made_here_(!fs::exists(root_)) {}
  ~RemoveIfLeftEmpty() {
    if (!made_here_) return;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(root_, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      if (!it->is_directory(ec)) return;
    }
    if (!ec) fs::remove_all(root_, ec);
  }
  RemoveIfLeftEmpty(const RemoveIfLeftEmpty&) = delete;
  RemoveIfLeftEmpty& operator=(const RemoveIfLeftEmpty&) = delete;

 private:
  fs::path root_;
  bool made_here_;
};

// Step 1 without a calibration to reuse or given: the rig calibrated from
// the take's board views into calib.json. When the floor board gives no
// world frame, the first camera's frame is the world and the report says so.
void CalibrateFromBoardViews(const RunOptions& options,
                             const capture::CaptureInfo& capture,
                             const Workspace& workspace, int threads,
                             tbb::task_arena& arena, RunReport* report) {
  if (capture.calibration_indices.empty()) {
    ThrowInputError(
        "{}: no calibration/ images and no --calib; give a calib.json or the "
        "chessboard images",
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
        "{}'s frame instead (Z is not up: give --calib for a studio frame)",
        floor_error.what(), fallback.world.camera);
    report->fingerprint.studio_frame = false;
    report->warnings.push_back(
        fmt::format("no usable floor-board view ({}); the world is camera {}'s frame",
                    floor_error.what(), fallback.world.camera));
    result.summary.world_frame =
        fmt::format("camera {}'s frame (no usable floor-board view: {})",
                    fallback.world.camera, floor_error.what());
  }
  if (!result.summary.converged) {
    report->warnings.push_back(fmt::format(
        "the calibration's adjustment stopped before converging (RMS {:.3f} px)",
        result.summary.rms_px));
  }
  core::Rig rig;
  rig.rms_px = result.rig.rms_px;
  for (const std::string& name : capture.cameras)
    rig.cameras.push_back(result.rig.Get(name));
  core::WriteCalibJson(rig, workspace.CalibPath());
  report->calibration_rms_px = result.summary.rms_px;
  report->calibration =
      fmt::format("calibrated {} cameras, RMS {:.3f} px; {}", result.rig.size(),
                  result.summary.rms_px, result.summary.world_frame);
}

// Images of another size than the calibration's would fail (or worse, fit a
// wrong model) on every frame: said once, before any work.
void CheckImageSizes(const capture::CaptureInfo& capture, const core::Rig& rig) {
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
}

}  // namespace

RunReport RunPipeline(const RunOptions& options, const RunProgress& progress) {
  options.Check();
  // The results are what a resumed run trusts: this thread's writes are
  // durable, and so are the frame writer's (below).
  const core::DurableWrites durable;
  const auto start = Clock::now();
  RunReport report;
  capture::OpenCaptureOptions open;
  open.check_all_sizes = false;  // each image's size is checked when it is read
  const capture::CaptureInfo capture = capture::OpenCapture(options.capture_dir, open);
  const std::vector<int> frames =
      capture::SelectFrames(capture.frame_indices, options.frames);
  if (capture.background_indices.empty() &&
      segment::MethodNeedsBackground(options.processor.segment.method)) {
    ThrowInputError(
        "{}: no background frames; segmentation by {} needs images of the empty studio "
        "in background/<camera>/NNNNNN.png (without them use --method chroma for a "
        "green/blue screen or dark for a black background)",
        capture.root.string(), segment::MethodName(options.processor.segment.method));
  }
  std::unique_ptr<capture::FrameSource> source =
      capture::OpenFrameSource(capture, capture::FrameKind::kTake);

  // 0. The result folder: this take's only, resumed where a run stopped.
  const RemoveIfLeftEmpty cleanup(options.out_dir);
  const Workspace workspace(options.out_dir);
  RunFingerprint& fingerprint = report.fingerprint;
  fingerprint.take = TakeFingerprint(capture, *source);
  fingerprint.capture = fs::absolute(capture.root).lexically_normal().string();
  const std::optional<RunFingerprint> previous = workspace.Open(fingerprint.take);
  const std::string calibration_key = CalibrationFingerprint(options, capture);

  const int threads =
      options.threads > 0 ? options.threads : tbb::info::default_concurrency();
  report.threads = threads;
  tbb::task_arena arena(threads);

  // 1. The rig, in the capture's camera order.
  auto phase = Clock::now();
  std::error_code ec;
  if (previous && previous->calibration == calibration_key &&
      fs::is_regular_file(workspace.CalibPath(), ec)) {
    // Made from the same images and options by an earlier run of this take.
    report.calibration_reused = true;
    report.calibration = previous->calibration_summary;
    report.calibration_rms_px = previous->calibration_rms_px;
    report.warnings = previous->calibration_warnings;
    fingerprint.studio_frame = previous->studio_frame;
    spdlog::info("run: calibration reused from {}", workspace.CalibPath().string());
  } else if (!options.calib_path.empty()) {
    const core::Rig calib = core::ReadCalibJson(options.calib_path);
    core::Rig rig;
    rig.rms_px = calib.rms_px;
    for (const std::string& name : capture.cameras)
      rig.cameras.push_back(calib.Get(name));
    core::WriteCalibJson(rig, workspace.CalibPath());
    report.calibration = fmt::format("given: {}", options.calib_path.string());
  } else {
    CalibrateFromBoardViews(options, capture, workspace, threads, arena, &report);
  }
  fingerprint.calibration = calibration_key;
  fingerprint.calibration_summary = report.calibration;
  fingerprint.calibration_rms_px = report.calibration_rms_px;
  fingerprint.calibration_warnings = report.warnings;
  workspace.WriteFingerprint(fingerprint);
  // The rig as calib.json holds it, whether just written or reused: a
  // resumed run computes from the very same numbers.
  const core::Rig rig = core::ReadCalibJson(workspace.CalibPath());
  const bool studio_frame = fingerprint.studio_frame;
  CheckImageSizes(capture, rig);
  report.calibrate_s = SecondsSince(phase);

  // 2. Background models and the per-frame processor.
  FrameProcessorOptions processor_options = options.processor;
  // capture.json's volume is in the studio frame: useless in a camera's.
  if (!processor_options.hull.bbox && capture.volume && studio_frame) {
    processor_options.hull.bbox = VolumeBox(*capture.volume);
  }
  processor_options.keep_masks = options.save_masks;
  // A Bayer capture processed at half size is read raw: its quads are the
  // half-size pixels (FrameProcessorOptions::raw_rggb).
  processor_options.raw_rggb = capture.bayer == capture::Bayer::kRGGB &&
                               capture.frame_videos.empty() &&
                               HalvesRawMosaics(rig, processor_options.downscale);
  if (processor_options.raw_rggb) {
    source = std::make_unique<capture::ImageFolderSource>(
        capture, capture::FrameKind::kTake, /*raw=*/true);
  }
  core::Fingerprint setup;
  setup.Add(kVersion).Add(OutputOptionsText(options)).Add(studio_frame ? 1 : 0);
  setup.AddFile(capture.root / "capture.json").AddFile(workspace.CalibPath());
  // Frames made from the raw quads differ from those made by a full-size
  // debayer (an earlier binary's): not kept when resumed.
  if (processor_options.raw_rggb) setup.Add("raw-rggb");
  std::vector<std::string> background_digests;
  std::vector<std::vector<cv::Mat>> backgrounds =
      capture::ReadBackgrounds(capture, &background_digests, processor_options.raw_rggb);
  for (const std::string& digest : background_digests) setup.Add(digest);
  fingerprint.setup = setup.Hex();
  workspace.WriteFingerprint(fingerprint);
  const FrameProcessor processor(rig, std::move(backgrounds), processor_options);

  // 3. Frames through the pipeline. Outputs of frames outside this run go
  // first, so the folder describes this run only.
  workspace.RemoveFramesExcept(frames);
  if (!options.save_masks) workspace.RemoveMasks();
  mesh::GlbWriteOptions glb;
  glb.texture_codec = mesh::GlbWriteOptions::TextureCodec::kJpeg;
  glb.jpeg_quality = options.jpeg_quality;
  const bool temporal = options.processor.texturing.temporal_weight > 0 &&
                        options.processor.texture == TextureChoice::kAtlas;
  texture::TemporalState previous_state;
  std::string previous_key;  // with temporal stability a frame's key chains
  report.frames.resize(frames.size());
  size_t next = 0;
  int done = 0;
  // One frame on its way: either kept from an earlier run (its record) or
  // computed now.
  struct Item {
    size_t slot = 0;
    std::string key;
    std::optional<RunFrame> kept;
    std::optional<texture::TemporalState> kept_state;
    std::shared_ptr<capture::FrameSet> set;  // read in order (sequential sources)
    std::shared_ptr<FrameResult> result;
  };
  auto find = [&](size_t slot) {
    Item item;
    item.slot = slot;
    const int index = frames[slot];
    core::Fingerprint key;
    key.Add(fingerprint.setup).Add(index).Add(source->Fingerprint(index));
    if (temporal) key.Add(previous_key);
    item.key = key.Hex();
    previous_key = item.key;
    if (const std::optional<std::string> record = workspace.ReadRecord(index, item.key)) {
      try {
        RunFrame f = FrameFromJson(json::parse(*record));
        if (f.index == index && OutputsPresent(workspace, f, rig, options.save_masks)) {
          if (temporal && f.ok && !f.empty) {
            item.kept_state = ReadState(workspace.StatePath(index));
          }
          if (!temporal || !f.ok || f.empty || item.kept_state) item.kept = std::move(f);
        }
      } catch (const json::exception&) {
        // A record of another version: the frame is redone.
      }
    }
    if (!item.kept && source->sequential()) {
      item.set = std::make_shared<capture::FrameSet>(source->Read(index));
    }
    return item;
  };
  // The items between the filters are owned here, one slot per frame, and
  // TBB passes pointers: oneTBB 2021.8 does not destroy the items it holds
  // when the pipeline is cancelled (a write failing on a full disk), so
  // items passed by value leaked with their images (LeakSanitizer). Each is
  // freed once written; whatever is in flight when an error stops the run
  // goes with this vector.
  std::vector<std::unique_ptr<Item>> in_flight(frames.size());
  auto process = [&](Item* item) {
    if (item->kept) return item;
    const capture::FrameSet set =
        item->set ? *item->set : source->Read(frames[item->slot]);
    item->set.reset();
    item->result = std::make_shared<FrameResult>(processor.Process(
        set, temporal && !previous_state.empty() ? &previous_state : nullptr));
    return item;
  };
  auto write = [&](const Item& item) {
    const core::DurableWrites durable_frame;  // on whichever thread TBB runs this
    RunFrame& f = report.frames[item.slot];
    if (item.kept) {
      f = *item.kept;
      f.reused = true;
      if (temporal && !f.empty && f.ok) previous_state = *item.kept_state;
    } else {
      const auto write_start = Clock::now();
      const FrameResult& r = *item.result;
      f.index = r.index;
      f.ok = r.ok;
      f.error = r.error;
      f.empty = r.empty;
      f.warnings = r.warnings;
      f.times = r.times;
      const fs::path mesh_path = workspace.MeshPath(r.index);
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
        for (int k = 0; k < 3; ++k) {
          f.bounds_min[k] = a[k];
          f.bounds_max[k] = b[k];
        }
      }
      if (options.save_masks && r.ok) {
        for (int c = 0; c < rig.size(); ++c) {
          core::WriteImage(workspace.MaskPath(rig.cameras[c].name, r.index), r.masks[c]);
        }
      }
      if (temporal && r.ok && !r.empty) {
        previous_state = texture::MakeTemporalState(r.mesh, r.labels);
        WriteState(workspace.StatePath(r.index), previous_state);
      }
      f.write_ms =
          std::chrono::duration<double, std::milli>(Clock::now() - write_start).count();
      // Last: the record says the frame's outputs are all there.
      workspace.WriteRecord(r.index, item.key, FrameJson(f).dump());
      if (!r.ok) spdlog::warn("{}", r.error);
      for (const std::string& w : r.warnings) spdlog::debug("frame {}: {}", r.index, w);
    }
    ++done;
    if (progress) progress(f, done, static_cast<int>(frames.size()));
  };
  report.setup_seconds = SecondsSince(start);
  const auto frames_start = Clock::now();
  arena.execute([&] {
    // With temporal stability a frame needs the one before: one at a time.
    const size_t tokens =
        temporal ? 1 : static_cast<size_t>(threads * options.frames_per_thread);
    tbb::parallel_pipeline(
        tokens,
        tbb::make_filter<void, Item*>(tbb::filter_mode::serial_in_order,
                                      [&](tbb::flow_control& fc) -> Item* {
                                        if (next >= frames.size()) {
                                          fc.stop();
                                          return nullptr;
                                        }
                                        const size_t slot = next++;
                                        in_flight[slot] =
                                            std::make_unique<Item>(find(slot));
                                        return in_flight[slot].get();
                                      }) &
            tbb::make_filter<Item*, Item*>(
                temporal ? tbb::filter_mode::serial_in_order : tbb::filter_mode::parallel,
                process) &
            tbb::make_filter<Item*, void>(tbb::filter_mode::serial_in_order,
                                          [&](Item* item) {
                                            write(*item);
                                            in_flight[item->slot].reset();
                                          }));
  });
  report.frames_seconds = SecondsSince(frames_start);
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f),
                  hi = Eigen::Vector3f::Constant(-1e30f);
  for (const RunFrame& f : report.frames) {
    report.frames_done += f.ok;
    report.frames_skipped += !f.ok;
    report.frames_empty += f.ok && f.empty;
    report.frames_reused += f.reused;
    if (f.ok && !f.empty) {
      lo =
          lo.cwiseMin(Eigen::Vector3f(f.bounds_min[0], f.bounds_min[1], f.bounds_min[2]));
      hi =
          hi.cwiseMax(Eigen::Vector3f(f.bounds_max[0], f.bounds_max[1], f.bounds_max[2]));
    }
  }
  report.seconds = SecondsSince(start);

  // 4. sequence.json: what the viewer needs.
  SequenceInfo sequence;
  sequence.fps = capture.fps;
  for (const RunFrame& f : report.frames) {
    if (!f.ok || f.empty) continue;
    sequence.frames.push_back(
        {f.index, f.index / capture.fps, Workspace::RelativeMeshPath(f.index), f.bytes});
  }
  if (!sequence.frames.empty()) {
    sequence.bbox_min = {lo.x(), lo.y(), lo.z()};
    sequence.bbox_max = {hi.x(), hi.y(), hi.z()};
  }
  sequence.report = "report.html";
  core::WriteFileAtomic(workspace.SequencePath(), SequenceJson(rig, sequence));
  WriteRunReports(workspace, rig, options, report);
  return report;
}

}  // namespace studio4d::pipeline
