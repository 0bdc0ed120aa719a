// Texturing one frame of the reference studio: the synthetic studio's studio
// preset (13 cameras at 1624x1236, wide-angle lenses), frame 0, its visual
// hull at 7.8 mm (about 100k triangles; `BM_TextureAtlas5mm` the 5 mm hull,
// 248k), truth masks. The timed loop is
// Texturer::Texture (depth buffers, visibility, labelling, seam levelling,
// atlas) on all cores TBB sees; the atlas' JPEG encoding is timed apart.
// BM_TextureAtlas5mmSingleTriangles labels triangle by triangle instead of
// in groups (AlphaExpansionOptions::group_size).
// Counters give the time per phase (ms) and the atlas size.
//
//   build/bench/texture_bench --benchmark_counters_tabular=true
#include <sys/resource.h>

#include <benchmark/benchmark.h>
#include <opencv2/imgcodecs.hpp>

#include "studio4d/hull/visual_hull.h"
#include "studio4d/mesh/gltf.h"
#include "studio4d/synth/studio.h"
#include "studio4d/texture/texturer.h"

namespace studio4d::texture {
namespace {

struct Frame {
  core::Rig rig;
  std::vector<cv::Mat> images, masks;
  mesh::Mesh mesh;
};

// Frame 0 of the studio preset with its hull at `voxel` metres.
Frame MakeStudioFrame(double voxel) {
  synth::SynthOptions options;
  options.preset = synth::Preset::kStudio;
  options.frames = 1;
  options.calibration_frames = 1;
  options.background_frames = 1;
  const synth::SyntheticStudio studio(options);
  synth::FrameImages images = studio.RenderFrame(0);
  Frame f;
  f.rig = studio.rig();
  f.images = std::move(images.images);
  f.masks = std::move(images.masks);
  hull::HullOptions hull;
  hull.voxel_size = voxel;
  f.mesh = hull::ComputeVisualHull(f.rig, f.masks, hull).mesh;
  f.mesh.ComputeNormals();
  return f;
}

// The hull at 7.8 mm is a closed mesh of about 100k triangles as it comes
// (decimating the 5 mm hull's 249k keeps it closed only down to 131k).
const Frame& StudioFrame() {
  static const Frame frame = MakeStudioFrame(0.0078);
  return frame;
}

// The 5 mm hull of `run`'s quality workload: 248k triangles.
const Frame& StudioFrame5mm() {
  static const Frame frame = MakeStudioFrame(0.005);
  return frame;
}

// CPU time of the whole process (all threads), ms: on a shared machine a
// steadier figure than wall time.
double ProcessCpuMs() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return 1e3 * (usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-3 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

double PeakRssMb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;
}

// group_size 0: the texturer's default (AlphaExpansionOptions::group_size).
void BM_Texture(benchmark::State& state, Mode mode, bool splat = true,
                const Frame& f = StudioFrame(), int group_size = 0) {
  TextureOptions options;
  options.mode = mode;
  options.splat_visibility = splat;
  if (group_size > 0) options.expansion.group_size = group_size;
  const Texturer texturer(f.rig, options);
  TextureSummary summary;
  std::vector<double> phases(4, 0.0);
  int64_t bytes = 0;
  double cpu_ms = 0;
  for (auto _ : state) {
    const double cpu_start = ProcessCpuMs();
    const TextureResult r = texturer.Texture(f.mesh, f.images, f.masks);
    cpu_ms += ProcessCpuMs() - cpu_start;
    summary = r.summary;
    phases[0] += summary.visibility_ms;
    phases[1] += summary.labeling_ms;
    phases[2] += summary.leveling_ms;
    phases[3] += summary.atlas_ms;
    benchmark::DoNotOptimize(r.mesh.positions.data());
    if (mode == Mode::kAtlas) {
      state.PauseTiming();
      std::vector<uchar> jpeg;
      cv::imencode(".jpg", r.mesh.texture, jpeg, {cv::IMWRITE_JPEG_QUALITY, 90});
      bytes = static_cast<int64_t>(jpeg.size());
      state.ResumeTiming();
    }
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["triangles"] = summary.triangles;
  state.counters["cpu_ms"] = cpu_ms / n;
  state.counters["visibility_ms"] = phases[0] / n;
  state.counters["labels_ms"] = phases[1] / n;
  state.counters["leveling_ms"] = phases[2] / n;
  state.counters["atlas_ms"] = phases[3] / n;
  state.counters["atlas_w"] = summary.atlas_width;
  state.counters["atlas_h"] = summary.atlas_height;
  state.counters["charts"] = summary.charts;
  state.counters["cycles"] = summary.expansion_cycles;
  state.counters["cg_iters"] = summary.leveling.iterations;
  state.counters["energy_drop_pct"] =
      summary.initial_energy > 0
          ? 100.0 * (summary.initial_energy - summary.final_energy) /
                summary.initial_energy
          : 0.0;
  state.counters["energy"] = static_cast<double>(summary.final_energy);
  state.counters["unseen_pct"] = 100 * summary.unseen_share();
  state.counters["splatted"] = summary.splatted_views;
  state.counters["jpeg_MB"] = bytes / 1e6;
  state.counters["peak_rss_MB"] = PeakRssMb();
}

void BM_TextureAtlas(benchmark::State& state) { BM_Texture(state, Mode::kAtlas); }
void BM_TextureVertex(benchmark::State& state) { BM_Texture(state, Mode::kVertex); }
void BM_TextureAtlas5mm(benchmark::State& state) {
  BM_Texture(state, Mode::kAtlas, true, StudioFrame5mm());
}
// The labelling's moves on single triangles rather than groups: the ratio to
// BM_TextureAtlas5mm in labels_ms is what the grouping saves, and in energy
// what it costs.
void BM_TextureAtlas5mmSingleTriangles(benchmark::State& state) {
  BM_Texture(state, Mode::kAtlas, true, StudioFrame5mm(), 1);
}
// Vertex mode with its visibility from rasterized triangles instead of
// splatted vertices: the ratio to BM_TextureVertex is what splatting saves.
void BM_TextureVertexRasterized(benchmark::State& state) {
  BM_Texture(state, Mode::kVertex, false);
}

void BM_AtlasJpeg(benchmark::State& state) {
  const Frame& f = StudioFrame();
  const TextureResult r =
      Texturer(f.rig, TextureOptions()).Texture(f.mesh, f.images, f.masks);
  for (auto _ : state) {
    std::vector<uchar> jpeg;
    cv::imencode(".jpg", r.mesh.texture, jpeg, {cv::IMWRITE_JPEG_QUALITY, 90});
    benchmark::DoNotOptimize(jpeg.data());
  }
}

BENCHMARK(BM_TextureAtlas)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_TextureAtlas5mm)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_TextureAtlas5mmSingleTriangles)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_TextureVertex)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_TextureVertexRasterized)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_AtlasJpeg)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace studio4d::texture

BENCHMARK_MAIN();
