// The per-frame stage chain (see frame_processor.h).
#include "studio4d/pipeline/frame_processor.h"

#include <chrono>
#include <mutex>

#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/error.h"
#include "studio4d/hull/smooth.h"
#include "studio4d/mesh/cleanup.h"

namespace studio4d::pipeline {

namespace {
using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}
}  // namespace

TextureChoice ParseTextureChoice(const std::string& name) {
  if (name == "atlas") return TextureChoice::kAtlas;
  if (name == "vertex") return TextureChoice::kVertex;
  if (name == "off") return TextureChoice::kOff;
  ThrowInputError("--texture must be atlas, vertex or off, got '{}'", name);
}

const char* TextureChoiceName(TextureChoice choice) {
  switch (choice) {
    case TextureChoice::kAtlas:
      return "atlas";
    case TextureChoice::kVertex:
      return "vertex";
    case TextureChoice::kOff:
      break;
  }
  return "off";
}

void CleanupOptions::Check() const {
  if (!(min_component_area_fraction >= 0 && min_component_area_fraction < 1)) {
    ThrowInputError("--min-component must be in [0, 1), got {}",
                    min_component_area_fraction);
  }
  if (smooth_iterations < 0 || smooth_iterations > 1000) {
    ThrowInputError("--smooth must be in [0, 1000], got {}", smooth_iterations);
  }
  if (normal_rounds < 0 || normal_rounds > 100)
    ThrowInputError("--normal-rounds must be in [0, 100], got {}", normal_rounds);
  if (target_triangles < 0)
    ThrowInputError("--decimate must be >= 0, got {}", target_triangles);
}

void FrameProcessorOptions::Check() const {
  if (downscale < 1 || downscale > 8)
    ThrowInputError("--downscale must be in [1, 8], got {}", downscale);
  if (threads_per_frame < 0)
    ThrowInputError("--threads-per-frame must be >= 0, got {}", threads_per_frame);
  try {
    segment.Check();
    hull.Check();
  } catch (const InputError&) {
    throw;
  } catch (const Error& e) {
    // The stages' own checks are preconditions; a user set these values.
    ThrowInputError("bad option: {}", e.what());
  }
  cleanup.Check();
  texturing.Check();
}

// What one worker needs for itself: segmenters are not thread-safe, and the
// hull keeps per-frame scratch.
struct WorkerState {
  std::vector<std::unique_ptr<segment::Segmenter>> segmenters;
  std::unique_ptr<hull::VisualHull> hull;
  // With threads_per_frame > 0: the arena this frame's stages run in.
  std::unique_ptr<tbb::task_arena> arena;
};

struct FrameProcessor::Impl {
  core::Rig rig;
  core::Rig processing_rig;  // rig downscaled
  std::vector<std::string> names;
  std::vector<std::vector<cv::Mat>> backgrounds;
  FrameProcessorOptions options;
  std::unique_ptr<texture::Texturer> texturer;
  // Idle worker states. A pool, not thread-local storage: TBB may run
  // another frame on a thread that waits inside this frame's parallel loop.
  std::mutex mutex;
  std::vector<std::unique_ptr<WorkerState>> idle;

  std::unique_ptr<WorkerState> MakeState() const {
    auto state = std::make_unique<WorkerState>();
    state->segmenters.resize(rig.size());
    for (int c = 0; c < rig.size(); ++c) {
      try {
        state->segmenters[c] = segment::MakeSegmenter(backgrounds[c], options.segment);
      } catch (const InputError& e) {
        ThrowInputError("camera {}: {}", rig.cameras[c].name, e.what());
      }
    }
    state->hull = std::make_unique<hull::VisualHull>(processing_rig, options.hull);
    if (options.threads_per_frame > 0)
      state->arena = std::make_unique<tbb::task_arena>(options.threads_per_frame);
    return state;
  }
  std::unique_ptr<WorkerState> Acquire() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (!idle.empty()) {
        auto state = std::move(idle.back());
        idle.pop_back();
        return state;
      }
    }
    return MakeState();
  }
  // `image` shrunk to camera c's processing size (area averaging: each
  // output pixel is the mean of the pixels it covers, as a sensor's
  // binning would give).
  cv::Mat Shrink(const cv::Mat& image, int c) const {
    if (options.downscale == 1 || image.empty()) return image;
    const core::Camera& small = processing_rig.cameras[c];
    cv::Mat shrunk;
    cv::resize(image, shrunk, cv::Size(small.width, small.height), 0, 0, cv::INTER_AREA);
    return shrunk;
  }
  void Release(std::unique_ptr<WorkerState> state) {
    std::lock_guard<std::mutex> lock(mutex);
    idle.push_back(std::move(state));
  }
};

FrameProcessor::FrameProcessor(const core::Rig& rig,
                               std::vector<std::vector<cv::Mat>> backgrounds,
                               const FrameProcessorOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  rig.Check();
  if (static_cast<int>(backgrounds.size()) != rig.size()) {
    ThrowInputError("{} cameras have background frames, the rig has {}",
                    backgrounds.size(), rig.size());
  }
  impl_->rig = rig;
  impl_->options = options;
  impl_->processing_rig = rig;
  for (core::Camera& camera : impl_->processing_rig.cameras)
    camera = core::DownscaledCamera(camera, options.downscale);
  for (const core::Camera& camera : rig.cameras) impl_->names.push_back(camera.name);
  if (options.downscale > 1) {
    for (int c = 0; c < rig.size(); ++c) {
      for (cv::Mat& image : backgrounds[c]) image = impl_->Shrink(image, c);
    }
  }
  impl_->backgrounds = std::move(backgrounds);
  if (options.texture != TextureChoice::kOff) {
    texture::TextureOptions t = options.texturing;
    t.mode = options.texture == TextureChoice::kVertex ? texture::Mode::kVertex
                                                       : texture::Mode::kAtlas;
    if (options.downscale > 1 && t.mode == texture::Mode::kVertex) {
      // The depth buffers keep the resolution they would have at full size.
      t.visibility_downscale = std::max(1, t.visibility_downscale / 1);
    }
    impl_->texturer = std::make_unique<texture::Texturer>(impl_->processing_rig, t);
  }
  // One state now, so that bad backgrounds fail before the first frame.
  impl_->idle.push_back(impl_->MakeState());
}

FrameProcessor::~FrameProcessor() = default;

const core::Rig& FrameProcessor::rig() const { return impl_->rig; }
const core::Rig& FrameProcessor::processing_rig() const { return impl_->processing_rig; }
const FrameProcessorOptions& FrameProcessor::options() const { return impl_->options; }

FrameResult FrameProcessor::Process(const capture::FrameSet& frame,
                                    const texture::TemporalState* previous) const {
  const auto start = Clock::now();
  FrameResult result;
  result.index = frame.index;
  const int nc = impl_->rig.size();
  if (static_cast<int>(frame.images.size()) != nc) {
    ThrowInputError("frame {}: {} images for {} cameras", frame.index,
                    frame.images.size(), nc);
  }
  if (frame.num_missing() > 0) {
    // Without a camera's mask the hull would be carved by the others only
    // and be wrong; such a frame is skipped and reported.
    result.ok = false;
    result.error = fmt::format("frame {} skipped: {}", frame.index,
                               frame.MissingSummary(impl_->names));
    return result;
  }
  for (int c = 0; c < nc; ++c) {
    const core::Camera& cam = impl_->rig.cameras[c];
    if (frame.images[c].cols != cam.width || frame.images[c].rows != cam.height) {
      ThrowInputError(
          "frame {}: camera '{}' image is {}x{} but the calibration says {}x{}; is this "
          "the "
          "right calibration?",
          frame.index, cam.name, frame.images[c].cols, frame.images[c].rows, cam.width,
          cam.height);
    }
  }
  std::unique_ptr<WorkerState> state = impl_->Acquire();
  struct ReleaseOnExit {
    Impl* impl;
    std::unique_ptr<WorkerState>* state;
    ~ReleaseOnExit() {
      if (*state) impl->Release(std::move(*state));
    }
  } release{impl_.get(), &state};

  // The stages, on the caller's threads or within this frame's own arena.
  const auto stages = [&] {
    // 1. Masks, cameras in parallel.
    auto phase = Clock::now();
    std::vector<cv::Mat> masks(nc);
    std::vector<cv::Mat> shrunk(impl_->options.downscale > 1 ? nc : 0);
    std::vector<segment::SegmentInfo> infos(nc);
    tbb::parallel_for(0, nc, [&](int c) {
      if (!shrunk.empty()) shrunk[c] = impl_->Shrink(frame.images[c], c);
      const cv::Mat& image = shrunk.empty() ? frame.images[c] : shrunk[c];
      masks[c] = state->segmenters[c]->Segment(image, &infos[c]);
    });
    const std::vector<cv::Mat>& images = shrunk.empty() ? frame.images : shrunk;
    for (int c = 0; c < nc; ++c) {
      result.mask_foreground_fraction += infos[c].foreground_fraction / nc;
      if (!infos[c].warning.empty()) {
        result.warnings.push_back(
            fmt::format("camera {}: {}", impl_->rig.cameras[c].name, infos[c].warning));
      }
    }
    result.times.segment_ms = MsSince(phase);

    // 2. Hull and marching cubes.
    phase = Clock::now();
    hull::HullResult hull_result;
    try {
      hull_result = state->hull->Compute(masks);
    } catch (const InputError& e) {
      ThrowInputError("frame {}: {}", frame.index, e.what());
    }
    result.hull = hull_result.summary;
    result.times.hull_ms = MsSince(phase);

    // 3. Cleanup.
    phase = Clock::now();
    mesh::Mesh& mesh = hull_result.mesh;
    const CleanupOptions& cleanup = impl_->options.cleanup;
    result.components_removed =
        mesh::CleanMesh(&mesh, {cleanup.min_component_area_fraction, 0, 0})
            .components.components_removed;
    if (cleanup.smooth_iterations > 0) {
      // Smoothed inside the hull (smooth.h), then decimated.
      hull::HullSmoothingOptions smoothing;
      smoothing.iterations = cleanup.smooth_iterations;
      smoothing.normal_rounds = cleanup.normal_rounds;
      result.smoothing =
          hull::SmoothInsideHull(*state->hull, result.hull.voxel_size, smoothing, &mesh);
    }
    if (cleanup.target_triangles > 0) {
      const mesh::CleanMeshStats cleaned =
          mesh::CleanMesh(&mesh, {0.0, 0, cleanup.target_triangles});
      if (cleaned.decimate.stopped_for_topology) {
        result.warnings.push_back(
            fmt::format("--decimate {}: stopped at {} triangles, the fewest that keep "
                        "the mesh closed",
                        cleanup.target_triangles, cleaned.decimate.triangles_after));
      }
    }
    if (impl_->options.analyze_topology) result.topology = mesh::AnalyzeTopology(mesh);
    result.empty = mesh.num_triangles() == 0;
    if (result.empty) result.warnings.push_back("empty visual hull: no mesh");
    if (!result.empty && result.hull.CutAboveTheFloor()) {
      result.warnings.push_back(
          "the hull reaches the box's faces, so the mesh is cut there; widen --bbox (or "
          "capture.json's \"volume\")");
    }
    result.times.cleanup_ms = MsSince(phase);

    // 4. Texture.
    phase = Clock::now();
    if (impl_->texturer && !result.empty) {
      texture::TextureResult textured =
          impl_->texturer->Texture(mesh, images, masks, previous);
      result.texture = textured.summary;
      for (const std::string& w : textured.summary.warnings) result.warnings.push_back(w);
      result.labels = std::move(textured.labels);
      result.mesh = std::move(textured.mesh);
    } else {
      result.mesh = std::move(mesh);
    }
    result.times.texture_ms = MsSince(phase);
    if (impl_->options.keep_masks) result.masks = std::move(masks);
  };
  // The stages run in a cancellation group of their own. When the driver's
  // pipeline or flow graph is cancelled (another frame's error, a full disk),
  // TBB would otherwise cancel the parallel loops nested in this frame
  // midway: they return with part of their work undone, and the stages after
  // them read it (AddressSanitizer caught the labelling reading a triangle
  // that no loop had filled). This frame finishes whole instead, and the
  // driver drops it.
  tbb::task_group_context own(tbb::task_group_context::isolated);
  tbb::task_group group(own);
  const auto whole = [&] { group.run_and_wait(stages); };
  if (state->arena) {
    state->arena->execute(whole);
  } else {
    whole();
  }
  result.times.total_ms = MsSince(start);
  return result;
}

}  // namespace studio4d::pipeline
