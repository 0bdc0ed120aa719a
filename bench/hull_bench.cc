// Visual hull + marching cubes per frame, as the pipeline runs it, on 13
// cameras of the reference studio (12 on a 5 m ring, one on top, 1624x1236,
// wide-angle distortion):
//  - BM_HullSynth*: the synthetic studio's studio preset (synth/studio.h),
//    truth masks of the articulated actor, frame 0;
//  - BM_HullCapsules*: a person-sized union of capsules in a plain ring rig.
// *StudioBox carves the capture volume (4 x 4 x 2.25 m); *AutoBox finds the
// box from the silhouette cones first. One core; masks are prepared once, the
// timed loop is VisualHull::Compute (mask packing, octree, surface, normals).
// BM_MarchingCubesActorSdf: mesh::MarchingCubes alone on the dense signed
// distance of the same actor (the volume bench/peers.sh gives VTK's flying
// edges), without normals.
// BM_TaubinSmooth: mesh::TaubinSmooth alone (the hull smoothing's 30 pairs,
// no constraint) on the 5 mm hull of BM_HullSynthStudioBox; BM_SmoothInsideHull:
// the whole smoothing `run` applies to that hull (the pairs held inside it
// every 5, then one normal-guided round). BM_RemoveSmallComponents: the
// component filter every frame's cleanup runs (min_component 0.01) on the
// hull of frame 0 at 10 mm (the live mode's) and 5 mm (run's).
//
//   taskset -c 0 build/bench/hull_bench --benchmark_counters_tabular=true
#include <map>
#include <memory>

#include <benchmark/benchmark.h>
#include <tbb/parallel_for.h>

#include "studio4d/hull/scene.h"
#include "studio4d/hull/smooth.h"
#include "studio4d/hull/visual_hull.h"
#include "studio4d/mesh/cleanup.h"
#include "studio4d/mesh/marching_cubes.h"
#include "studio4d/synth/studio.h"

namespace studio4d::hull {
namespace {

struct Studio {
  core::Rig rig;
  std::vector<cv::Mat> masks;
};

const Studio& Capsules() {
  static const Studio studio = [] {
    Studio s;
    s.rig = MakeRingRig(RingRigOptions{});
    s.masks = RenderMasks(s.rig, HumanLikeScene());
    return s;
  }();
  return studio;
}

const Studio& Synth() {
  static const Studio studio = [] {
    synth::SynthOptions options;
    options.preset = synth::Preset::kStudio;
    options.frames = 1;
    options.calibration_frames = 1;
    options.background_frames = 1;
    const synth::SyntheticStudio synthetic(options);
    Studio s;
    s.rig = synthetic.rig();
    s.masks = synthetic.RenderFrame(0).masks;
    return s;
  }();
  return studio;
}

void RunHull(benchmark::State& state, const Studio& studio, bool automatic_box,
             int block_size = HullOptions{}.block_size) {
  HullOptions options;
  options.voxel_size = state.range(0) / 1000.0;
  options.block_size = block_size;
  if (!automatic_box) {
    options.bbox =
        Box{Eigen::Vector3d(-1.2, -1.2, -0.05), Eigen::Vector3d(1.2, 1.2, 2.2)};
  }
  VisualHull hull(studio.rig, options);
  HullSummary summary;
  for (auto _ : state) {
    HullResult result = hull.Compute(studio.masks);
    summary = result.summary;
    benchmark::DoNotOptimize(result.mesh.positions.data());
  }
  state.counters["triangles"] = summary.triangles;
  state.counters["blocks"] = static_cast<double>(summary.border_blocks);
  state.counters["point_tests"] = static_cast<double>(summary.point_tests);
  state.counters["cell_tests"] = static_cast<double>(summary.cell_tests);
  state.counters["prepare_ms"] = summary.prepare_ms;
  state.counters["carve_ms"] = summary.carve_ms;
  state.counters["surface_ms"] = summary.surface_ms;
  state.counters["corners"] = static_cast<double>(summary.corner_labels);
  state.counters["surface_cells"] = static_cast<double>(summary.surface_cells);
  state.counters["crossings"] = static_cast<double>(summary.crossing_edges);
}

void BM_HullSynthStudioBox(benchmark::State& state) { RunHull(state, Synth(), false); }
void BM_HullSynthAutoBox(benchmark::State& state) { RunHull(state, Synth(), true); }
// The octree down to blocks of 2 voxels instead of 4 (same mesh).
void BM_HullSynthStudioBoxBlock2(benchmark::State& state) {
  RunHull(state, Synth(), false, 2);
}
void BM_HullCapsulesStudioBox(benchmark::State& state) {
  RunHull(state, Capsules(), false);
}
void BM_HullCapsulesAutoBox(benchmark::State& state) { RunHull(state, Capsules(), true); }

// Voxel edge in millimetres.
// The actor's signed distance at voxel centres over its bounds padded by
// 8 cm (as bench/peers_bench.cc samples it).
mesh::ScalarVolume ActorSdf(int voxel_mm) {
  synth::SynthOptions options;
  options.preset = synth::Preset::kStudio;
  options.frames = 1;
  options.calibration_frames = 1;
  const synth::Actor actor = synth::SyntheticStudio(options).ActorAt(0);
  const Eigen::AlignedBox3d bounds = actor.Bounds();
  const double voxel = voxel_mm / 1000.0;
  const Eigen::Vector3d lo = ((bounds.min().array() - 0.08) * 100).floor() / 100;
  const Eigen::Vector3d hi = ((bounds.max().array() + 0.08) * 100).ceil() / 100;
  mesh::ScalarVolume volume;
  volume.dims = (((hi - lo) * 100).array().round() * (10.0 / voxel_mm)).cast<int>();
  volume.origin = lo + Eigen::Vector3d::Constant(voxel / 2);
  volume.voxel = voxel;
  volume.values.resize(static_cast<size_t>(volume.dims.prod()));
  // Sampled on every core: 17 M distances at 5 mm take a minute on one.
  tbb::parallel_for(0, volume.dims.z(), [&](int k) {
    size_t n = static_cast<size_t>(k) * volume.dims.y() * volume.dims.x();
    for (int j = 0; j < volume.dims.y(); ++j) {
      for (int i = 0; i < volume.dims.x(); ++i) {
        volume.values[n++] = static_cast<float>(
            actor.Sdf(volume.origin + voxel * Eigen::Vector3d(i, j, k)));
      }
    }
  });
  return volume;
}

void BM_MarchingCubesActorSdf(benchmark::State& state) {
  // Sampled once per voxel size, not once per repetition.
  static std::map<int, mesh::ScalarVolume> volumes;
  const int voxel_mm = static_cast<int>(state.range(0));
  if (!volumes.count(voxel_mm)) volumes[voxel_mm] = ActorSdf(voxel_mm);
  const mesh::ScalarVolume& volume = volumes[voxel_mm];
  mesh::MarchingCubesOptions options;
  options.compute_normals = false;
  mesh::Mesh mesh = mesh::MarchingCubes(volume, options);  // first-touch pages
  for (auto _ : state) {
    mesh = mesh::MarchingCubes(volume, options);
    benchmark::DoNotOptimize(mesh.positions.data());
  }
  state.counters["triangles"] = mesh.num_triangles();
  state.counters["points"] = static_cast<double>(volume.values.size());
  // A digest of the mesh, vertex order and all, to compare variants by.
  double digest = 0;
  for (size_t v = 0; v < mesh.positions.size(); ++v)
    digest += (v % 7 + 1) * mesh.positions[v].dot(Eigen::Vector3f(1, 2, 3));
  for (size_t t = 0; t < mesh.triangles.size(); ++t)
    digest += (t % 5 + 1) * 1e-6 * (mesh.triangles[t][0] + 2 * mesh.triangles[t][1]);
  state.counters["digest"] = digest;
}

// The 5 mm hull of frame 0 in the capture volume, and the hull object that
// carved it (its masks are what the smoothing is held inside).
struct Hull5mm {
  std::unique_ptr<VisualHull> hull;
  mesh::Mesh mesh;
};

const Hull5mm& StudioHull5mm() {
  static const Hull5mm h = [] {
    HullOptions options;
    options.voxel_size = 0.005;
    options.bbox =
        Box{Eigen::Vector3d(-1.2, -1.2, -0.05), Eigen::Vector3d(1.2, 1.2, 2.2)};
    Hull5mm out;
    out.hull = std::make_unique<VisualHull>(Synth().rig, options);
    out.mesh = out.hull->Compute(Synth().masks).mesh;
    return out;
  }();
  return h;
}

// A digest of the positions, to tell a variant that moves a vertex.
double PositionDigest(const mesh::Mesh& mesh) {
  double digest = 0;
  for (size_t v = 0; v < mesh.positions.size(); ++v)
    digest +=
        (v % 7 + 1) * mesh.positions[v].cast<double>().dot(Eigen::Vector3d(1, 2, 3));
  return digest;
}

void BM_TaubinSmooth(benchmark::State& state) {
  const Hull5mm& h = StudioHull5mm();
  mesh::TaubinOptions options;
  const HullSmoothingOptions hull_defaults;
  options.iterations = hull_defaults.iterations;
  options.lambda = hull_defaults.lambda;
  options.mu = hull_defaults.mu;
  options.update_normals = false;
  mesh::Mesh mesh;
  for (auto _ : state) {
    state.PauseTiming();
    mesh = h.mesh;
    state.ResumeTiming();
    mesh::TaubinSmooth(&mesh, options);
    benchmark::DoNotOptimize(mesh.positions.data());
  }
  state.counters["vertices"] = mesh.num_vertices();
  state.counters["digest"] = PositionDigest(mesh);
}

void BM_SmoothInsideHull(benchmark::State& state) {
  const Hull5mm& h = StudioHull5mm();
  mesh::Mesh mesh;
  HullSmoothingStats stats;
  for (auto _ : state) {
    state.PauseTiming();
    mesh = h.mesh;
    state.ResumeTiming();
    stats = SmoothInsideHull(*h.hull, 0.005, HullSmoothingOptions{}, &mesh);
    benchmark::DoNotOptimize(mesh.positions.data());
  }
  state.counters["vertices"] = mesh.num_vertices();
  state.counters["held_back"] = static_cast<double>(stats.held_back);
  state.counters["digest"] = PositionDigest(mesh);
}

// The 5 mm hull filtered and smoothed as `run` does it, then decimated to the
// triangles a frame keeps (Arg), its collapses chosen on the positions before
// the normal round (mesh::Decimate's collapse_positions). The topology
// reports that keep the mesh closed are inside the timed loop.
void BM_Decimate5mm(benchmark::State& state) {
  static const std::pair<mesh::Mesh, std::vector<Eigen::Vector3f>> smoothed = [] {
    const Hull5mm& h = StudioHull5mm();
    std::pair<mesh::Mesh, std::vector<Eigen::Vector3f>> out;
    out.first = h.mesh;
    mesh::RemoveSmallComponents(&out.first, mesh::ComponentFilterOptions{});
    SmoothInsideHull(*h.hull, 0.005, HullSmoothingOptions{}, &out.first, &out.second);
    return out;
  }();
  mesh::DecimateOptions options;
  options.target_triangles = static_cast<int>(state.range(0));
  mesh::Mesh mesh;
  mesh::DecimateStats stats;
  for (auto _ : state) {
    state.PauseTiming();
    mesh = smoothed.first;
    state.ResumeTiming();
    stats = mesh::Decimate(&mesh, options, &smoothed.second);
    benchmark::DoNotOptimize(mesh.triangles.data());
  }
  state.counters["before"] = stats.triangles_before;
  state.counters["after"] = stats.triangles_after;
  state.counters["stopped"] = stats.stopped_for_topology;
  state.counters["guarded"] = stats.guarded_passes;
  state.counters["guarded_tris"] = stats.guarded_triangles;
  state.counters["error_mm"] = 1e3 * stats.error;
}

void BM_RemoveSmallComponents(benchmark::State& state) {
  const int mm = static_cast<int>(state.range(0));
  static std::map<int, mesh::Mesh> meshes;
  if (!meshes.count(mm)) {
    HullOptions options;
    options.voxel_size = mm / 1000.0;
    options.bbox =
        Box{Eigen::Vector3d(-1.2, -1.2, -0.05), Eigen::Vector3d(1.2, 1.2, 2.2)};
    meshes[mm] = VisualHull(Synth().rig, options).Compute(Synth().masks).mesh;
  }
  mesh::ComponentFilterOptions options;
  options.min_area_fraction = 0.01;
  mesh::Mesh mesh;
  mesh::ComponentFilterStats stats;
  for (auto _ : state) {
    state.PauseTiming();
    mesh = meshes[mm];
    state.ResumeTiming();
    stats = mesh::RemoveSmallComponents(&mesh, options);
    benchmark::DoNotOptimize(mesh.triangles.data());
  }
  state.counters["triangles"] = mesh.num_triangles();
  state.counters["components"] = stats.components;
  state.counters["removed"] = stats.components_removed;
}

BENCHMARK(BM_RemoveSmallComponents)->Arg(10)->Arg(5)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TaubinSmooth)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Decimate5mm)
    ->Arg(150000)
    ->Arg(100000)
    ->Arg(60000)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SmoothInsideHull)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MarchingCubesActorSdf)->Arg(10)->Arg(5)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HullSynthStudioBox)->Arg(20)->Arg(10)->Arg(5)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HullSynthAutoBox)->Arg(20)->Arg(10)->Arg(5)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HullSynthStudioBoxBlock2)
    ->Arg(20)
    ->Arg(10)
    ->Arg(5)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HullCapsulesStudioBox)
    ->Arg(20)
    ->Arg(10)
    ->Arg(5)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HullCapsulesAutoBox)
    ->Arg(20)
    ->Arg(10)
    ->Arg(5)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace studio4d::hull

BENCHMARK_MAIN();
