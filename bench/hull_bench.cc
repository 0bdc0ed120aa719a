// Visual hull + marching cubes per frame, as the pipeline runs it: 13 cameras
// of the reference studio (12 on a 5 m ring, one on top, 1624x1236, mild
// barrel distortion), silhouettes of a person-sized union of capsules, the
// studio's capture volume as the box. One core; masks are prepared once, the
// timed loop is VisualHull::Compute (integral images, octree, surface).
//
//   taskset -c 0 build/bench/hull_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include "studio4d/hull/scene.h"
#include "studio4d/hull/visual_hull.h"

namespace studio4d::hull {
namespace {

struct Studio {
  core::Rig rig;
  std::vector<cv::Mat> masks;
};

const Studio& GetStudio() {
  static const Studio studio = [] {
    Studio s;
    s.rig = MakeRingRig(RingRigOptions{});
    s.masks = RenderMasks(s.rig, HumanLikeScene());
    return s;
  }();
  return studio;
}

void RunHull(benchmark::State& state, bool automatic_box) {
  const Studio& studio = GetStudio();
  HullOptions options;
  options.voxel_size = state.range(0) / 1000.0;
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
}

void BM_HullStudioBox(benchmark::State& state) { RunHull(state, false); }
void BM_HullAutoBox(benchmark::State& state) { RunHull(state, true); }

// Voxel edge in millimetres.
BENCHMARK(BM_HullStudioBox)->Arg(20)->Arg(10)->Arg(5)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HullAutoBox)->Arg(20)->Arg(10)->Arg(5)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace studio4d::hull

BENCHMARK_MAIN();
