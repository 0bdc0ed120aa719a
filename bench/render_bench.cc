// Rasterizer benchmarks: a closed 100k-triangle mesh of actor size into the
// reference studio's 1624x1236 camera with its wide-angle distortion, on one
// thread (issue bar: under 20 ms) and with all threads.
#include <cmath>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "studio4d/core/camera.h"
#include "studio4d/render/rasterizer.h"

namespace {

using namespace studio4d;

// A UV ellipsoid of actor size (0.5 x 0.35 x 1.75 m) with about `triangles`
// triangles, standing on the floor.
mesh::Mesh ActorSizedEllipsoid(int triangles) {
  const int rings = static_cast<int>(std::sqrt(triangles / 2.0));
  const int segments = triangles / (2 * rings);
  mesh::Mesh m;
  m.positions.emplace_back(0.0f, 0.0f, 1.75f);
  for (int r = 1; r < rings; ++r) {
    const float theta = float(M_PI) * r / rings;
    for (int s = 0; s < segments; ++s) {
      const float phi = 2.0f * float(M_PI) * s / segments;
      m.positions.emplace_back(0.25f * std::sin(theta) * std::cos(phi),
                               0.175f * std::sin(theta) * std::sin(phi),
                               0.875f + 0.875f * std::cos(theta));
    }
  }
  m.positions.emplace_back(0.0f, 0.0f, 0.0f);
  const int last = static_cast<int>(m.positions.size()) - 1;
  auto ring = [&](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  for (int s = 0; s < segments; ++s)
    m.triangles.emplace_back(0, ring(1, s), ring(1, s + 1));
  for (int r = 1; r < rings - 1; ++r) {
    for (int s = 0; s < segments; ++s) {
      m.triangles.emplace_back(ring(r, s), ring(r + 1, s), ring(r + 1, s + 1));
      m.triangles.emplace_back(ring(r, s), ring(r + 1, s + 1), ring(r, s + 1));
    }
  }
  for (int s = 0; s < segments; ++s) {
    m.triangles.emplace_back(last, ring(rings - 1, s + 1), ring(rings - 1, s));
  }
  m.colors.assign(m.positions.size(), Eigen::Vector3f(0.6f, 0.3f, 0.2f));
  m.ComputeNormals();
  return m;
}

core::Camera StudioCamera() {
  core::Camera c;
  c.name = "cam00";
  c.width = 1624;
  c.height = 1236;
  c.K << 1050, 0, 811.5, 0, 1050, 617.5, 0, 0, 1;
  c.dist = {-0.26, 0.09, 0.0, 0.0, 0.0};
  const Eigen::Vector3d centre(2.5, 0.0, 2.3);
  c.R = core::LookAtRotation(centre, Eigen::Vector3d(0, 0, 0.9));
  c.t = -c.R * centre;
  return c;
}

void BM_Render100k(benchmark::State& state) {
  const mesh::Mesh actor = ActorSizedEllipsoid(100000);
  const render::Rasterizer rasterizer(StudioCamera());
  render::RenderOptions options;
  options.parallel = state.range(0) != 0;
  options.shade = state.range(1) != 0;
  options.lights = {{Eigen::Vector3f(0, 0, 3), 0.6f}};
  int covered = 0;
  for (auto _ : state) {
    const render::RenderResult result = rasterizer.Render(actor, options);
    benchmark::DoNotOptimize(result.depth.data);
    covered = cv::countNonZero(result.Mask());
  }
  state.counters["triangles"] = actor.num_triangles();
  state.counters["covered_px"] = covered;
}
BENCHMARK(BM_Render100k)
    ->ArgNames({"parallel", "shade"})
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond);

// A depth test's render as the texturer makes it, 13 a frame: one thread,
// no shading, into buffers kept from the render before; with and without
// the triangle ids.
void BM_DepthTest100k(benchmark::State& state) {
  const mesh::Mesh actor = ActorSizedEllipsoid(100000);
  const render::Rasterizer rasterizer(StudioCamera());
  render::RenderOptions options;
  options.parallel = false;
  options.shade = false;
  options.triangle_ids = state.range(0) != 0;
  render::RenderResult result;
  for (auto _ : state) {
    rasterizer.Render(actor, options, &result);
    benchmark::DoNotOptimize(result.depth.data);
  }
  state.counters["covered_px"] = cv::countNonZero(result.Mask());
}
BENCHMARK(BM_DepthTest100k)
    ->ArgName("ids")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond);

void BM_RasterizerSetup(benchmark::State& state) {
  const core::Camera camera = StudioCamera();
  for (auto _ : state) {
    const render::Rasterizer rasterizer(camera);
    benchmark::DoNotOptimize(rasterizer.undistorted_map().data);
  }
}
BENCHMARK(BM_RasterizerSetup)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
