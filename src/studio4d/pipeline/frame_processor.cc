// The per-frame stage chain (see frame_processor.h).
#include "studio4d/pipeline/frame_processor.h"

#include <chrono>
#include <mutex>
#include <new>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>
#include <opencv2/imgproc.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/core/error.h"
#include "studio4d/core/object_pool.h"
#include "studio4d/core/shrink.h"
#include "studio4d/hull/smooth.h"
#include "studio4d/mesh/cleanup.h"

namespace studio4d::pipeline {

namespace {
using Clock = std::chrono::steady_clock;
// A tracked region is the silhouette's box widened by this share of its
// size and this many pixels (processing resolution) on every side: at 25
// fps a frame or two late, an actor moving at 2 m/s across a camera 3 m
// away at f = 500 px (the studio at half size) moves about 25 px.
constexpr double kRegionMargin = 0.1;
constexpr int kRegionMarginPx = 32;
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

hull::Box VolumeBox(const capture::CaptureVolume& volume) {
  hull::Box box;
  for (int a = 0; a < 3; ++a) {
    box.min[a] = volume.min[a];
    box.max[a] = volume.max[a];
  }
  return box;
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

bool HalvesRawMosaics(const core::Rig& rig, int downscale) {
  if (downscale != 2) return false;
  for (const core::Camera& camera : rig.cameras) {
    if (!core::ShrinksByBlocks(cv::Size(camera.width, camera.height), 2)) return false;
  }
  return true;
}

void FrameProcessorOptions::Check() const {
  if (downscale < 1 || downscale > 8)
    ThrowInputError("--downscale must be in [1, 8], got {}", downscale);
  if (region_refresh_frames < 1)
    ThrowInputError("region_refresh_frames must be >= 1, got {}", region_refresh_frames);
  if (threads_per_frame < 0)
    ThrowInputError("--threads-per-frame must be >= 0, got {}", threads_per_frame);
  for (const std::array<double, 3>& gains : raw_gains_rgb) {
    for (double g : gains) {
      if (!(g > 0 && g < 16))
        ThrowInputError("a camera's white-balance gain must be in (0, 16), got {}", g);
    }
  }
  // The stages' own checks are preconditions; a user set these values, so
  // they are said without a source line.
  CheckUserOptions(segment);
  CheckUserOptions(hull);
  cleanup.Check();
  texturing.Check();
}

// What one frame in flight needs for itself: the hull keeps per-frame
// scratch. (The segmenters have their own pool, segment::FrameSegmenter.)
struct WorkerState {
  std::unique_ptr<hull::VisualHull> hull;
  // With threads_per_frame > 0: the arena this frame's stages run in.
  std::unique_ptr<tbb::task_arena> arena;
};

struct FrameProcessor::Impl {
  core::Rig rig;
  core::Rig processing_rig;  // rig downscaled
  std::vector<std::string> names;
  FrameProcessorOptions options;
  // Null for a processor of given masks.
  std::unique_ptr<segment::FrameSegmenter> segmenter;
  std::unique_ptr<texture::Texturer> texturer;
  // Idle worker states (one per frame in flight).
  core::ObjectPool<WorkerState> pool;
  // track_regions: each camera's region for the next frame (empty: whole),
  // from the latest frame done.
  std::mutex regions_mutex;
  std::vector<cv::Rect> regions;
  int64_t frames_tracked = 0;  // frames segmented with regions so far

  // The regions for a frame about to be segmented (empty: whole images).
  // Camera c is segmented whole on every region_refresh_frames-th frame,
  // the cameras in turn, so that the cost of whole images is spread over
  // the frames rather than falling on one.
  std::vector<cv::Rect> TakeRegions() {
    if (!options.track_regions) return {};
    std::lock_guard<std::mutex> lock(regions_mutex);
    if (regions.empty()) return {};
    const int64_t frame = ++frames_tracked;
    std::vector<cv::Rect> out = regions;
    for (size_t c = 0; c < out.size(); ++c) {
      if ((frame - static_cast<int64_t>(c)) % options.region_refresh_frames == 0)
        out[c] = cv::Rect();
    }
    return out;
  }
  // Each camera's silhouette box, widened by kRegionMargin: the regions
  // of the frames that follow.
  void KeepRegions(const std::vector<cv::Mat>& masks,
                   const std::vector<segment::SegmentInfo>& infos) {
    if (!options.track_regions) return;
    std::vector<cv::Rect> next(masks.size());
    for (size_t c = 0; c < masks.size(); ++c) {
      const cv::Rect& box = infos[c].foreground_box;
      if (box.empty()) continue;  // nothing seen: whole next time
      const int mx = kRegionMarginPx + static_cast<int>(kRegionMargin * box.width);
      const int my = kRegionMarginPx + static_cast<int>(kRegionMargin * box.height);
      next[c] =
          cv::Rect(box.x - mx, box.y - my, box.width + 2 * mx, box.height + 2 * my) &
          cv::Rect(0, 0, masks[c].cols, masks[c].rows);
    }
    std::lock_guard<std::mutex> lock(regions_mutex);
    regions = std::move(next);
  }

  void Init(const core::Rig& rig_in, const FrameProcessorOptions& options_in);
  std::unique_ptr<WorkerState> MakeState() const {
    auto state = std::make_unique<WorkerState>();
    state->hull = std::make_unique<hull::VisualHull>(processing_rig, options.hull);
    if (options.threads_per_frame > 0)
      state->arena = std::make_unique<tbb::task_arena>(options.threads_per_frame);
    return state;
  }
  // `image` shrunk to camera c's processing size (area averaging: each
  // output pixel is the mean of the pixels it covers, as a sensor's
  // binning would give). Raw mosaics (options.raw_rggb; one channel) become
  // colour first: by quads at downscale 2, else debayered; either way
  // white-balanced.
  cv::Mat Shrink(const cv::Mat& image, int c) const {
    if (image.empty()) return image;
    const bool mosaic = options.raw_rggb && image.type() == CV_8UC1;
    if (mosaic && halve_quads) return core::HalveRggb(image, quad_gains[c]);
    cv::Mat colour = mosaic ? capture::DebayerRggb(image) : image;
    if (mosaic && quad_gains[c] != cv::Vec3f(1, 1, 1))
      cv::multiply(colour, cv::Scalar(quad_gains[c]), colour);
    if (options.downscale == 1) return colour;
    const core::Camera& small = processing_rig.cameras[c];
    cv::Mat shrunk;
    cv::resize(colour, shrunk, cv::Size(small.width, small.height), 0, 0, cv::INTER_AREA);
    return shrunk;
  }
  // options.raw_rggb and HalvesRawMosaics: raw frames go by quads.
  bool halve_quads = false;
  // Per camera, B, G, R: options.raw_gains_rgb, or 1.
  std::vector<cv::Vec3f> quad_gains;
  // How the segmenter gets its images (made once, in Init): shrunk, and in
  // parts (only what a camera segmented within its region reads) where the
  // images are halved, since OpenCV's area halving is core::ShrinkByBlocks
  // to the bit, so that a part is as in the whole, and only the masks and
  // vertex colours read them (the colours read within the silhouettes; an
  // atlas around them).
  segment::FrameSegmenter::Prepare prepare_images;
  segment::FrameSegmenter::Prepare MakePrepare() const {
    segment::FrameSegmenter::Prepare prepare;
    if (options.downscale == 1 && !options.raw_rggb) return prepare;
    prepare.whole = [this](int c, const cv::Mat& image) { return Shrink(image, c); };
    // Halving by blocks or by quads, the same condition.
    const bool in_parts = HalvesRawMosaics(rig, options.downscale) &&
                          options.texture != TextureChoice::kAtlas;
    if (!in_parts) return prepare;
    prepare.size = [this](int c) {
      return cv::Size(processing_rig.cameras[c].width, processing_rig.cameras[c].height);
    };
    if (options.raw_rggb) {
      prepare.type = [](int) { return CV_8UC3; };
      prepare.fill = [this](int c, const cv::Mat& mosaic, const cv::Rect& rect,
                            int row_step, cv::Mat* bgr) {
        core::HalveRggb(mosaic, rect, bgr, row_step, quad_gains[c]);
      };
    } else {
      prepare.fill = [this](int, const cv::Mat& image, const cv::Rect& rect, int row_step,
                            cv::Mat* shrunk) {
        core::ShrinkByBlocks(image, options.downscale, rect, shrunk, row_step);
      };
    }
    return prepare;
  }
  // The stages from `images` (segmented first) or from `given` masks.
  FrameResult Run(int index, const std::vector<cv::Mat>* images,
                  std::vector<cv::Mat>* given, const texture::TemporalState* previous);
};

void FrameProcessor::Impl::Init(const core::Rig& rig_in,
                                const FrameProcessorOptions& options_in) {
  options_in.Check();
  rig_in.Check();
  rig = rig_in;
  options = options_in;
  processing_rig = rig;
  for (core::Camera& camera : processing_rig.cameras)
    camera = core::DownscaledCamera(camera, options.downscale);
  for (const core::Camera& camera : rig.cameras) names.push_back(camera.name);
  halve_quads = options.raw_rggb && HalvesRawMosaics(rig, options.downscale);
  if (!options.raw_gains_rgb.empty() &&
      static_cast<int>(options.raw_gains_rgb.size()) != rig.size()) {
    ThrowInputError("{} cameras' white balance for a rig of {}",
                    options.raw_gains_rgb.size(), rig.size());
  }
  quad_gains.assign(rig.size(), cv::Vec3f(1, 1, 1));
  for (size_t c = 0; c < options.raw_gains_rgb.size(); ++c) {
    const std::array<double, 3>& g = options.raw_gains_rgb[c];
    quad_gains[c] = cv::Vec3f(static_cast<float>(g[2]), static_cast<float>(g[1]),
                              static_cast<float>(g[0]));
  }
  if (options.texture != TextureChoice::kOff) {
    texture::TextureOptions t = options.texturing;
    t.mode = options.texture == TextureChoice::kVertex ? texture::Mode::kVertex
                                                       : texture::Mode::kAtlas;
    texturer = std::make_unique<texture::Texturer>(processing_rig, t);
  }
  prepare_images = MakePrepare();
  // One state now, so that a hull that cannot be made fails before the
  // first frame.
  pool.Release(MakeState());
}

FrameProcessor::FrameProcessor(const core::Rig& rig,
                               std::vector<std::vector<cv::Mat>> backgrounds,
                               const FrameProcessorOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->Init(rig, options);
  if (static_cast<int>(backgrounds.size()) != rig.size()) {
    ThrowInputError("{} cameras have background frames, the rig has {}",
                    backgrounds.size(), rig.size());
  }
  if (options.downscale > 1 || options.raw_rggb) {
    for (int c = 0; c < rig.size(); ++c) {
      for (cv::Mat& image : backgrounds[c]) image = impl_->Shrink(image, c);
    }
  }
  impl_->segmenter = std::make_unique<segment::FrameSegmenter>(
      impl_->names, std::move(backgrounds), options.segment);
}

FrameProcessor::FrameProcessor(const core::Rig& rig, const FrameProcessorOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->Init(rig, options);
}

FrameProcessor::~FrameProcessor() = default;

const core::Rig& FrameProcessor::rig() const { return impl_->rig; }
const core::Rig& FrameProcessor::processing_rig() const { return impl_->processing_rig; }
const FrameProcessorOptions& FrameProcessor::options() const { return impl_->options; }

void FrameProcessor::Reserve(int frames) const {
  impl_->pool.Reserve(frames, [&] { return impl_->MakeState(); });
  if (impl_->segmenter) impl_->segmenter->Reserve(frames);
}

FrameResult FrameProcessor::Process(const capture::FrameSet& frame,
                                    const texture::TemporalState* previous) const {
  S4D_CHECK(impl_->segmenter, "a FrameProcessor of given masks: call ProcessMasks");
  const int nc = impl_->rig.size();
  if (static_cast<int>(frame.images.size()) != nc) {
    ThrowInputError("frame {}: {} images for {} cameras", frame.index,
                    frame.images.size(), nc);
  }
  if (frame.num_missing() > 0) {
    // Without a camera's mask the hull would be carved by the others only
    // and be wrong; such a frame is skipped and reported.
    FrameResult result;
    result.index = frame.index;
    result.ok = false;
    result.error = fmt::format("frame {} skipped: {}", frame.index,
                               frame.MissingSummary(impl_->names));
    return result;
  }
  const bool raw = frame.bayer == capture::Bayer::kRGGB;
  S4D_CHECK(
      raw == impl_->options.raw_rggb,
      "frame {}: raw mosaics {}, FrameProcessorOptions::raw_rggb {}: the driver must "
      "read the take as the processor's options say",
      frame.index, raw, impl_->options.raw_rggb);
  for (int c = 0; c < nc; ++c) {
    const core::Camera& cam = impl_->rig.cameras[c];
    if (raw && frame.images[c].type() != CV_8UC1) {
      ThrowInputError(
          "frame {}: camera '{}' image is not a raw mosaic (8-bit, one channel)",
          frame.index, cam.name);
    }
    if (frame.images[c].cols != cam.width || frame.images[c].rows != cam.height) {
      ThrowInputError(
          "frame {}: camera '{}' image is {}x{} but the calibration says {}x{}; is this "
          "the right calibration?",
          frame.index, cam.name, frame.images[c].cols, frame.images[c].rows, cam.width,
          cam.height);
    }
  }
  return impl_->Run(frame.index, &frame.images, nullptr, previous);
}

FrameResult FrameProcessor::ProcessMasks(int index, std::vector<cv::Mat> masks,
                                         const std::vector<cv::Mat>& images,
                                         const texture::TemporalState* previous) const {
  const int nc = impl_->rig.size();
  S4D_CHECK(static_cast<int>(masks.size()) == nc, "frame {}: {} masks for {} cameras",
            index, masks.size(), nc);
  S4D_CHECK(!impl_->options.raw_rggb,
            "ProcessMasks takes colour images, not raw mosaics");
  S4D_CHECK(!impl_->texturer || static_cast<int>(images.size()) == nc,
            "frame {}: texturing needs the {} cameras' images", index, nc);
  return impl_->Run(index, images.empty() ? nullptr : &images, &masks, previous);
}

FrameResult FrameProcessor::Impl::Run(int index, const std::vector<cv::Mat>* images,
                                      std::vector<cv::Mat>* given,
                                      const texture::TemporalState* previous) {
  const auto start = Clock::now();
  FrameResult result;
  result.index = index;
  const int nc = rig.size();
  const core::Borrowed<WorkerState> state(pool, [&] { return MakeState(); });

  // The stages, on the caller's threads or within this frame's own arena.
  const auto stages = [&] {
    // 1. Masks, cameras in parallel (segment::FrameSegmenter), unless given.
    auto phase = Clock::now();
    std::vector<cv::Mat> masks;
    segment::FrameMasks segmented;
    const std::vector<cv::Mat>* texture_images = images;
    if (given) {
      masks = std::move(*given);
    } else {
      try {
        segmented = segmenter->Segment(*images, prepare_images, TakeRegions());
      } catch (const InputError& e) {
        ThrowInputError("frame {}: {}", index, e.what());
      }
      masks = std::move(segmented.masks);
      KeepRegions(masks, segmented.infos);
      for (const segment::SegmentInfo& info : segmented.infos) {
        result.cameras_within_region += info.within_region;
        result.region_overflows += info.region_overflow;
      }
      if (options.downscale > 1 || options.raw_rggb) texture_images = &segmented.images;
      result.mask_foreground_fraction = segmented.mean_foreground_fraction;
      for (int c = 0; c < nc; ++c) {
        if (!segmented.infos[c].warning.empty()) {
          result.warnings.push_back(
              fmt::format("camera {}: {}", names[c], segmented.infos[c].warning));
        }
      }
    }
    result.times.segment_ms = MsSince(phase);

    // 2. Hull and marching cubes.
    phase = Clock::now();
    hull::HullResult hull_result;
    // The segmenter's foreground boxes spare the hull a pass over each whole
    // mask (given masks have none).
    std::vector<cv::Rect> foreground_boxes;
    for (const segment::SegmentInfo& info : segmented.infos) {
      foreground_boxes.push_back(info.foreground_box);
    }
    try {
      hull_result = state->hull->Compute(masks, foreground_boxes);
    } catch (const InputError& e) {
      ThrowInputError("frame {}: {}", index, e.what());
    } catch (const std::bad_alloc&) {
      ThrowInputError(
          "frame {}: out of memory for the hull at {:.3g} m voxels; use a larger "
          "--voxel, a smaller --bbox or fewer --threads",
          index, options.hull.voxel_size);
    }
    result.hull = hull_result.summary;
    result.times.hull_ms = MsSince(phase);

    // 3. Cleanup.
    phase = Clock::now();
    mesh::Mesh& mesh = hull_result.mesh;
    const CleanupOptions& cleanup = options.cleanup;
    const mesh::ComponentFilterStats components =
        mesh::CleanMesh(&mesh, {cleanup.min_component_area_fraction, 0, 0}).components;
    result.components_removed = components.components_removed;
    result.triangles_removed = components.triangles_removed;
    // Smoothed inside the hull (smooth.h), then decimated, its collapses
    // chosen on the mesh before the normal rounds (mesh::Decimate).
    std::vector<Eigen::Vector3f> after_pairs;
    const bool decimate_it =
        cleanup.target_triangles > 0 && mesh.num_triangles() > cleanup.target_triangles;
    if (cleanup.smooth_iterations > 0) {
      hull::HullSmoothingOptions smoothing;
      smoothing.iterations = cleanup.smooth_iterations;
      smoothing.normal_rounds = cleanup.normal_rounds;
      result.smoothing = hull::SmoothInsideHull(
          *state->hull, result.hull.voxel_size, smoothing, &mesh,
          decimate_it && cleanup.normal_rounds > 0 ? &after_pairs : nullptr);
    }
    bool topology_known = false;
    if (decimate_it) {
      mesh::DecimateOptions decimate;
      decimate.target_triangles = cleanup.target_triangles;
      const mesh::DecimateStats decimated =
          mesh::Decimate(&mesh, decimate, after_pairs.empty() ? nullptr : &after_pairs);
      if (decimated.topology_checked) {
        result.topology = decimated.topology;
        topology_known = true;
      }
      if (mesh.has_normals()) mesh.ComputeNormals();
      if (decimated.stopped_for_topology) {
        result.warnings.push_back(
            fmt::format("--decimate {}: stopped at {} triangles, the fewest that keep "
                        "the mesh closed and in {} piece(s)",
                        cleanup.target_triangles, decimated.triangles_after,
                        decimated.topology.components));
      }
    }
    if (options.analyze_topology && !topology_known) {
      result.topology = mesh::AnalyzeTopology(mesh);
    }
    result.empty = mesh.num_triangles() == 0;
    if (result.empty) result.warnings.push_back(kEmptyHullWarning);
    if (!result.empty && result.hull.CutAboveTheFloor()) {
      result.warnings.push_back(
          "the hull reaches the box's faces, so the mesh is cut there; widen --bbox (or "
          "capture.json's \"volume\")");
    }
    result.times.cleanup_ms = MsSince(phase);

    // 4. Texture.
    phase = Clock::now();
    if (texturer && !result.empty) {
      texture::TextureResult textured =
          texturer->Texture(mesh, *texture_images, masks, previous);
      result.texture = textured.summary;
      for (const std::string& w : textured.summary.warnings) result.warnings.push_back(w);
      result.labels = std::move(textured.labels);
      result.mesh = std::move(textured.mesh);
    } else {
      result.mesh = std::move(mesh);
    }
    result.times.texture_ms = MsSince(phase);
    // Where a frame's cleanup and texture time went, for STUDIO4D_LOG_LEVEL=debug
    // (the summaries formatted only then: live calls this 25 times a second).
    if (spdlog::should_log(spdlog::level::debug)) {
      if (result.smoothing.vertices > 0)
        spdlog::debug("frame {}: {}", index, result.smoothing.ToString());
      if (texturer && !result.empty)
        spdlog::debug("frame {}: {}", index, result.texture.ToString());
    }
    if (options.keep_masks) result.masks = std::move(masks);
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
