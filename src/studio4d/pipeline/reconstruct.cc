// Per-frame reconstruction over a capture folder: read masks, the frame path
// from the hull on, write (see reconstruct.h).
#include "studio4d/pipeline/reconstruct.h"

#include <algorithm>
#include <chrono>
#include <mutex>

#include <unistd.h>

#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/rig.h"
#include "studio4d/mesh/gltf.h"
#include "studio4d/mesh/ply.h"
#include "studio4d/pipeline/workspace.h"

namespace studio4d::pipeline {
namespace {

using hull::Box;
using hull::HullOptions;
using hull::HullSummary;
using hull::VisualHull;

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

std::string BoxText(const Box& b) {
  // Millimetres matter for small objects: four decimals of a metre.
  return fmt::format(
      "[{:.4f}, {:.4f}, {:.4f}]..[{:.4f}, {:.4f}, {:.4f}] m ({:.1f} x "
      "{:.1f} x {:.1f} cm)",
      b.min.x(), b.min.y(), b.min.z(), b.max.x(), b.max.y(), b.max.z(),
      100 * b.size().x(), 100 * b.size().y(), 100 * b.size().z());
}

// The size of a pixel at the box's centre (m).
double PixelFootprint(const core::Rig& rig, const Box& box) {
  return hull::PixelFootprint(rig, 0.5 * (box.min + box.max));
}

// The automatic box of one frame, refined: the first carve runs at
// hull.auto_voxel_size (4 cm, for a studio), which leaves a box several
// centimetres too large on each side; for an object a few of those across, the
// carve is repeated inside that box at a voxel of the object's scale.
// Returns the box and sets options->auto_voxel_size / auto_search_box to what
// the frames' own automatic boxes should use.
Box RefinedAutoBox(const core::Rig& rig, const std::vector<cv::Mat>& masks,
                   HullOptions* options) {
  Box box;
  for (int pass = 0; pass < 3; ++pass) {
    VisualHull hull(rig, *options);
    const Box next = hull.AutoBoundingBox(masks);
    if (!next.valid()) return box;
    box = next;
    const double scale = std::max(box.size().maxCoeff() / 48.0, PixelFootprint(rig, box));
    if (!(scale < 0.75 * options->auto_voxel_size)) break;
    spdlog::debug("automatic box {} at voxel {:.4g} m; again at {:.4g} m", BoxText(box),
                  options->auto_voxel_size, scale);
    // The next carve looks only a little beyond this box (its slack is a voxel).
    const Eigen::Vector3d pad = Eigen::Vector3d::Constant(options->auto_voxel_size);
    options->auto_search_box = Box{box.min - pad, box.max + pad};
    options->auto_voxel_size = scale;
  }
  return box;
}

// A mask as the hull wants it (0/255). Masks saved as 0/1 (numpy, some
// matting tools) would carve everything: they are rescaled, and the returned
// sentence says so (empty when the mask was fine).
cv::Mat ReadMask(const fs::path& path, std::string* warning) {
  cv::Mat mask = core::ReadGrayImage(path);
  double lo = 0, hi = 0;
  cv::minMaxLoc(mask, &lo, &hi);
  if (hi == 1) {
    mask *= 255;
    *warning = fmt::format(
        "{} holds only 0 and 1, not 0/255; read as 0/255 (save masks with 255 for "
        "foreground)",
        path.string());
  } else if (hi > 1 && hi <= 127) {
    *warning = fmt::format(
        "{}: no pixel above 127, so the mask is all background (its largest value is "
        "{}); masks are 0/255",
        path.string(), hi);
  }
  return mask;
}

nlohmann::json SummaryJson(const HullSummary& s) {
  nlohmann::json levels = nlohmann::json::array();
  for (const auto& l : s.levels) {
    levels.push_back({{"cell_size", l.cell_size},
                      {"visited", l.visited},
                      {"inside", l.inside},
                      {"outside", l.outside},
                      {"border", l.border}});
  }
  return {{"bbox",
           {{"min", {s.bbox.min.x(), s.bbox.min.y(), s.bbox.min.z()}},
            {"max", {s.bbox.max.x(), s.bbox.max.y(), s.bbox.max.z()}}}},
          {"grid", {s.grid.x(), s.grid.y(), s.grid.z()}},
          {"voxel_size", s.voxel_size},
          {"levels", levels},
          {"border_blocks", s.border_blocks},
          {"point_tests", s.point_tests},
          {"cell_tests", s.cell_tests},
          {"surface_cells", s.surface_cells},
          {"vertices", s.vertices},
          {"triangles", s.triangles},
          {"touches_bbox", s.touches_bbox},
          {"cut_above_the_floor", s.CutAboveTheFloor()},
          {"prepare_ms", s.prepare_ms},
          {"carve_ms", s.carve_ms},
          {"surface_ms", s.surface_ms},
          {"total_ms", s.total_ms}};
}

fs::path MaskFile(const ReconstructOptions& options, const std::string& camera,
                  int index) {
  return options.masks_dir / camera / (Workspace::FrameStem(index) + ".png");
}

// The frames to reconstruct. Masks alone suffice: a capture made from a data
// set's images may have no frames/ (or the take was deleted once segmented);
// then the masks' own indices are the frames. Every mask must be there
// before any work starts: a missing one is the commonest mistake (a wrong
// --masks folder) and should not cost a run.
std::vector<int> FramesWithMasks(const ReconstructOptions& options,
                                 const capture::CaptureInfo& capture) {
  const std::vector<int> available =
      capture.frame_indices.empty()
          ? capture::IndexCameraFolders(options.masks_dir, capture.cameras)
          : capture.frame_indices;
  const std::vector<int> frames = capture::SelectFrames(available, options.frames);
  if (frames.empty()) {
    ThrowInputError("{}: no frames in range '{}' (the capture has {})",
                    options.capture_dir.string(), options.frames, available.size());
  }
  for (int index : frames) {
    for (const auto& name : capture.cameras) {
      const fs::path path = MaskFile(options, name, index);
      if (!fs::exists(path)) {
        ThrowInputError(
            "mask of camera '{}' for frame {} not found: {}; --masks must hold "
            "<camera>/NNNNNN.png for every camera and frame",
            name, index, path.string());
      }
    }
  }
  return frames;
}

// Warns when the grid is far too coarse or too fine for `box`; with
// auto_voxel, chooses the voxel from the box and the cameras' pixels first.
void SizeVoxels(const ReconstructOptions& options, const core::Rig& rig, const Box& box,
                HullOptions* hull_options) {
  const double longest = box.size().maxCoeff();
  const double footprint = PixelFootprint(rig, box);
  const double suggested = std::max(footprint, longest / kAutoGridVoxels);
  if (options.auto_voxel) {
    const double chosen = std::min(hull_options->voxel_size, suggested);
    if (chosen < hull_options->voxel_size) {
      spdlog::info(
          "hull: voxel {:.4g} m for a {:.3g} m box (a pixel is {:.3g} m there; "
          "--voxel to choose)",
          chosen, longest, footprint);
    }
    hull_options->voxel_size = chosen;
  }
  const double across = longest / hull_options->voxel_size;
  if (across < 24) {
    spdlog::warn(
        "hull: the grid is only {:.0f} voxels across the {:.3g} m box, so the mesh "
        "will be coarse; try --voxel {:.2g}",
        across, longest, suggested);
  } else if (across > 2000) {
    spdlog::warn(
        "hull: the grid is {:.0f} voxels across the {:.3g} m box, which is slow and "
        "far finer than the {:.2g} m pixels; try --voxel {:.2g}",
        across, longest, footprint, suggested);
  }
}

// The hull's options for this rig and take: the given ones, with what the
// user left to be chosen chosen (views, box, voxel), and the box that sizes
// the voxel: the given one, or the refined automatic box of the first frame
// (each frame still finds its own).
HullOptions ChooseHullOptions(const ReconstructOptions& options, const core::Rig& rig,
                              const capture::CaptureInfo& capture,
                              const std::vector<int>& frames) {
  HullOptions hull_options = options.hull;
  if (options.auto_min_views) {
    hull_options.min_views = std::max(2, rig.size() / 2 + 1);
    spdlog::info("hull: a voxel must be seen by {} of the {} cameras (--min-views)",
                 hull_options.min_views, rig.size());
  }
  // Say it before reading masks; VisualHull refuses these too.
  hull::CheckViewCounts(hull_options, rig.size());
  if (!hull_options.bbox && capture.volume) {
    hull_options.bbox = VolumeBox(*capture.volume);
  }
  Box sizing_box;
  if (hull_options.bbox) {
    sizing_box = *hull_options.bbox;
    spdlog::info("hull box {}", BoxText(sizing_box));
  } else {
    std::vector<cv::Mat> masks;
    for (const auto& name : capture.cameras) {
      std::string ignored;  // warned about when the frame itself runs
      masks.push_back(ReadMask(MaskFile(options, name, frames.front()), &ignored));
    }
    try {
      sizing_box = RefinedAutoBox(rig, masks, &hull_options);
    } catch (const InputError& e) {
      ThrowInputError("frame {}: {}", frames.front(), e.what());
    }
    if (sizing_box.valid()) {
      spdlog::info("hull box from the silhouette cones of frame {}: {}", frames.front(),
                   BoxText(sizing_box));
      if (frames.size() == 1) {
        hull_options.bbox = sizing_box;  // found already; not again in the loop
      } else {
        // Later frames may move out of this frame's box: they search the
        // whole space again, at the refined scale.
        hull_options.auto_search_box.reset();
      }
    }
  }
  if (sizing_box.valid()) SizeVoxels(options, rig, sizing_box, &hull_options);
  spdlog::info("hull: voxel {:.4g} m, min views {}, max missing {}",
               hull_options.voxel_size, hull_options.min_views, hull_options.max_missing);
  return hull_options;
}

// This run's meshes go to a staging folder that replaces meshes/ only when
// the run succeeds (Install): a failed run leaves no meshes/ of its own and
// the last run's intact, and the result folder too if this run made it; a
// successful one leaves no mesh of an earlier run (a frame empty now, or not
// selected now).
class MeshStaging {
 public:
  explicit MeshStaging(const fs::path& out_dir)
      : final_dir_(out_dir / "meshes"),
        dir_(out_dir / fmt::format(".meshes.partial-{}", static_cast<long>(getpid()))),
        made_out_(fs::exists(out_dir) ? fs::path() : out_dir) {
    std::error_code ec;
    fs::remove_all(dir_, ec);
    fs::create_directories(dir_, ec);
    if (ec) {
      ThrowInputError("{}: cannot create the result folder: {}", out_dir.string(),
                      ec.message());
    }
  }
  ~MeshStaging() {
    if (installed_) return;
    std::error_code ec;
    fs::remove_all(dir_, ec);
    if (!made_out_.empty() && fs::is_empty(made_out_, ec)) fs::remove(made_out_, ec);
  }
  MeshStaging(const MeshStaging&) = delete;
  MeshStaging& operator=(const MeshStaging&) = delete;

  const fs::path& dir() const { return dir_; }
  // This run's meshes in place of the last run's.
  void Install() {
    std::error_code ec;
    fs::remove_all(final_dir_, ec);
    if (!ec) fs::rename(dir_, final_dir_, ec);
    if (ec) {
      ThrowInputError("{}: cannot replace the meshes folder: {}", final_dir_.string(),
                      ec.message());
    }
    installed_ = true;
  }

 private:
  fs::path final_dir_, dir_, made_out_;
  bool installed_ = false;
};

// A reflection of x, with the winding turned back (a reflection turns it
// inside out; swapping two corners turns it back).
void MirrorX(mesh::Mesh* mesh) {
  for (auto& p : mesh->positions) p.x() = -p.x();
  for (auto& n : mesh->normals) n.x() = -n.x();
  for (auto& t : mesh->triangles) std::swap(t[1], t[2]);
}

// One frame: its masks read, the frame path from the hull on, the mesh
// written to `mesh_dir`.
FrameReport ReconstructFrame(const ReconstructOptions& options,
                             const capture::CaptureInfo& capture,
                             const FrameProcessor& processor, int index, bool unmirror,
                             const fs::path& mesh_dir) {
  FrameReport fr;
  fr.index = index;
  std::vector<cv::Mat> masks;
  std::vector<std::string> empty_masks;
  for (const auto& name : capture.cameras) {
    std::string warning;
    masks.push_back(ReadMask(MaskFile(options, name, index), &warning));
    if (!warning.empty()) fr.warnings.push_back(warning);
    if (cv::countNonZero(masks.back() > 127) == 0) empty_masks.push_back(name);
  }
  const int num_masks = static_cast<int>(masks.size());
  FrameResult result = processor.ProcessMasks(index, std::move(masks));
  fr.hull = result.hull;
  mesh::Mesh& mesh = result.mesh;
  fr.components_removed = result.components_removed;
  fr.triangles_removed = result.triangles_removed;
  fr.triangles_after_decimation = mesh.num_triangles();
  fr.topology = result.topology;
  fr.cleanup_ms = result.times.cleanup_ms;
  fr.empty = result.empty;
  for (std::string& w : result.warnings) {
    // An empty frame is said below, with its cause.
    if (w != kEmptyHullWarning) fr.warnings.push_back(std::move(w));
  }
  const auto write_start = Clock::now();
  if (!fr.empty) {
    if (unmirror) MirrorX(&mesh);
    const std::string stem = Workspace::FrameStem(index);
    mesh::WritePly(mesh_dir / (stem + ".ply"), mesh);
    if (options.write_glb) mesh::WriteGlb(mesh_dir / (stem + ".glb"), mesh);
  } else {
    std::string cause = "no camera agreement";
    if (!empty_masks.empty()) {
      cause = fmt::format("{} of the {} masks are empty, e.g. camera '{}'",
                          empty_masks.size(), num_masks, empty_masks.front());
    }
    spdlog::warn("frame {}: empty visual hull ({}); no mesh written", index, cause);
  }
  for (const std::string& w : fr.warnings) spdlog::warn("frame {}: {}", index, w);
  fr.write_ms = MsSince(write_start);
  spdlog::debug(
      "frame {}: {}; removed {} components ({} triangles); {} triangles written, {}",
      index, fr.hull.ToString(), fr.components_removed, fr.triangles_removed,
      fr.triangles_after_decimation,
      fr.topology.IsClosedManifold() ? "watertight" : fr.topology.ToString());
  return fr;
}

// The totals for the log; per frame they are in reconstruct.json (and in
// the debug log).
void LogTotals(const ReconstructOptions& options, const ReconstructReport& report) {
  int64_t hull_triangles = 0, written = 0, components = 0, removed = 0;
  double hull_ms = 0;
  for (const FrameReport& fr : report.frames) {
    hull_triangles += fr.hull.triangles;
    written += fr.triangles_after_decimation;
    components += fr.components_removed;
    removed += fr.triangles_removed;
    hull_ms += fr.hull.total_ms;
  }
  spdlog::info(
      "hull: {} triangles over {} frames ({:.1f} ms/frame); cleanup removed {} small "
      "components ({} triangles){}{}; {} triangles written",
      hull_triangles, report.frames.size(), hull_ms / report.frames.size(), components,
      removed,
      options.cleanup.smooth_iterations > 0
          ? fmt::format(", smoothed x{}", options.cleanup.smooth_iterations)
          : std::string(),
      options.cleanup.target_triangles > 0
          ? fmt::format(", decimated to <= {}", options.cleanup.target_triangles)
          : std::string(),
      written);
}

nlohmann::json ReportJson(const ReconstructReport& report, const HullOptions& hull,
                          bool unmirror) {
  nlohmann::json frames = nlohmann::json::array();
  for (const FrameReport& fr : report.frames) {
    frames.push_back({{"index", fr.index},
                      {"empty", fr.empty},
                      {"hull", SummaryJson(fr.hull)},
                      {"components_removed", fr.components_removed},
                      {"triangles_removed", fr.triangles_removed},
                      {"triangles", fr.triangles_after_decimation},
                      {"watertight", fr.topology.IsClosedManifold()},
                      {"components", fr.topology.components},
                      {"genus", fr.topology.genus},
                      {"cleanup_ms", fr.cleanup_ms},
                      {"write_ms", fr.write_ms},
                      {"warnings", fr.warnings}});
  }
  return {{"voxel_size", hull.voxel_size},
          {"max_missing", hull.max_missing},
          {"min_views", hull.min_views},
          {"dataset_frame", unmirror},
          {"frames", frames},
          {"empty_frames", report.empty_frames},
          {"non_watertight_frames", report.non_watertight_frames},
          {"seconds", report.seconds}};
}

// With --strict, warnings and empty frames fail the run once it is written.
void FailIfStrict(const ReconstructOptions& options, const ReconstructReport& report) {
  if (!options.strict || (report.warnings == 0 && report.empty_frames == 0)) return;
  std::string first;
  for (const FrameReport& fr : report.frames) {
    if (!fr.warnings.empty()) {
      first = fmt::format("frame {}: {}", fr.index, fr.warnings.front());
    } else if (fr.empty) {
      first = fmt::format("frame {} is empty", fr.index);
    }
    if (!first.empty()) break;
  }
  ThrowInputError(
      "--strict: {} warning(s) and {} empty frame(s) (first: {}); the results are in "
      "{} but the run failed",
      report.warnings, report.empty_frames, first, options.out_dir.string());
}

}  // namespace

void ReconstructOptions::Check() const {
  FrameProcessorOptions frame;
  frame.hull = hull;
  frame.cleanup = cleanup;
  frame.texture = TextureChoice::kOff;
  frame.Check();
  if (threads < 0) ThrowInputError("--threads must be >= 0, got {}", threads);
}

ReconstructReport Reconstruct(const ReconstructOptions& options,
                              const std::function<void(int, int)>& progress) {
  options.Check();
  const auto start = Clock::now();
  // Before any work: an --out that cannot be a folder fails now, not after
  // the hulls are computed.
  for (const fs::path& dir : {options.out_dir, options.out_dir / "meshes"}) {
    if (fs::exists(dir) && !fs::is_directory(dir)) {
      ThrowInputError("{}: exists and is not a folder; choose another --out",
                      dir.string());
    }
  }
  capture::OpenCaptureOptions open_options;
  open_options.check_all_sizes = false;  // only the masks are read here
  const capture::CaptureInfo capture =
      capture::OpenCapture(options.capture_dir, open_options);
  const core::Rig calib = core::ReadCalibJson(options.calib_path);
  // The rig in the capture's camera order.
  core::Rig rig;
  rig.rms_px = calib.rms_px;
  for (const auto& name : capture.cameras) rig.cameras.push_back(calib.Get(name));
  const std::vector<int> frames = FramesWithMasks(options, capture);
  const HullOptions hull_options = ChooseHullOptions(options, rig, capture, frames);
  const bool unmirror = options.dataset_frame && calib.mirrored_x;
  if (options.dataset_frame) {
    spdlog::info(unmirror
                     ? "meshes in the data set's frame: x mirrored back (X = -x')"
                     : "the calibration's frame is the data set's: meshes as they are");
  }
  MeshStaging staging(options.out_dir);

  // The frame path from the hull on. Its frames run nested in this loop's
  // tasks, so a single frame (a data set's one instant) still uses every core.
  FrameProcessorOptions frame_options;
  frame_options.hull = hull_options;
  frame_options.cleanup = options.cleanup;
  frame_options.texture = TextureChoice::kOff;
  const FrameProcessor processor(rig, frame_options);

  ReconstructReport report;
  report.frames.resize(frames.size());
  std::mutex progress_mutex;
  int done = 0;
  // The frames run in an arena of their own, so --threads limits this call
  // only (a process-wide tbb::global_control would limit every caller's
  // loops, the tests' included, until it is destroyed).
  tbb::task_arena arena(options.threads > 0 ? options.threads
                                            : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(size_t{0}, frames.size(), [&](size_t f) {
      report.frames[f] = ReconstructFrame(options, capture, processor, frames[f],
                                          unmirror, staging.dir());
      if (progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        progress(++done, static_cast<int>(frames.size()));
      }
    });
  });
  for (const FrameReport& fr : report.frames) {
    report.empty_frames += fr.empty;
    report.warnings += static_cast<int>(fr.warnings.size());
    report.non_watertight_frames += !fr.empty && !fr.topology.IsClosedManifold();
  }
  report.seconds = MsSince(start) / 1000.0;
  LogTotals(options, report);
  staging.Install();
  core::WriteFileAtomic(options.out_dir / "reconstruct.json",
                        ReportJson(report, hull_options, unmirror).dump(2) + "\n");
  FailIfStrict(options, report);
  return report;
}

}  // namespace studio4d::pipeline
