// Mesh file IO speed: writing and reading a 100k-triangle frame (positions,
// normals, colours) as PLY, OBJ and GLB, encoding it as GLB in memory (as
// live mode does for the viewer), and a textured GLB (1024x1024
// texture) at several PNG compression levels, which is what a sequence
// writer pays per frame. Files go to the system temp folder (page cache, so
// these are encode/decode costs more than disk speed).
#include <unistd.h>

#include <filesystem>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "studio4d/mesh/gltf.h"
#include "studio4d/mesh/obj.h"
#include "studio4d/mesh/ply.h"
#include "studio4d/mesh/test_meshes.h"

namespace studio4d::mesh {
namespace {

namespace fs = std::filesystem;

// 224 rings x 224 segments: 99,904 triangles, 49,954 vertices.
const Mesh& Frame() {
  static const Mesh mesh = testing::MakeUvSphere(224, 224, /*colors=*/true);
  return mesh;
}

// A camera texture is neither noise nor flat: the test pattern plus mild
// noise gives PNG something in between to compress.
const Mesh& TexturedFrame() {
  static const Mesh mesh = [] {
    Mesh m = testing::MakeUvSphere(224, 224, /*colors=*/false, /*texture=*/true);
    m.texture = testing::MakeTestTexture(1024, 1024);
    cv::Mat noise(m.texture.size(), CV_8UC3);
    cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(6));
    m.texture += noise;
    return m;
  }();
  return mesh;
}

fs::path TempFile(const char* name) {
  const fs::path dir =
      fs::temp_directory_path() / ("studio4d_mesh_io_bench_" + std::to_string(getpid()));
  fs::create_directories(dir);
  return dir / name;
}

void BM_WritePly(benchmark::State& state) {
  const fs::path path = TempFile("frame.ply");
  for (auto _ : state) WritePly(path, Frame());
  state.SetBytesProcessed(state.iterations() * fs::file_size(path));
  state.counters["MB"] = fs::file_size(path) / 1e6;
}
BENCHMARK(BM_WritePly)->Unit(benchmark::kMillisecond);

void BM_ReadPly(benchmark::State& state) {
  const fs::path path = TempFile("frame.ply");
  WritePly(path, Frame());
  for (auto _ : state) benchmark::DoNotOptimize(ReadPly(path));
  state.SetBytesProcessed(state.iterations() * fs::file_size(path));
}
BENCHMARK(BM_ReadPly)->Unit(benchmark::kMillisecond);

void BM_WriteObj(benchmark::State& state) {
  const fs::path path = TempFile("frame.obj");
  for (auto _ : state) WriteObj(path, Frame());
  state.SetBytesProcessed(state.iterations() * fs::file_size(path));
  state.counters["MB"] = fs::file_size(path) / 1e6;
}
BENCHMARK(BM_WriteObj)->Unit(benchmark::kMillisecond);

void BM_ReadObj(benchmark::State& state) {
  const fs::path path = TempFile("frame.obj");
  WriteObj(path, Frame());
  for (auto _ : state) benchmark::DoNotOptimize(ReadObj(path));
  state.SetBytesProcessed(state.iterations() * fs::file_size(path));
}
BENCHMARK(BM_ReadObj)->Unit(benchmark::kMillisecond);

// Arg: quantize (0 or 1).
void BM_WriteGlb(benchmark::State& state) {
  const fs::path path = TempFile("frame.glb");
  GlbWriteOptions options;
  options.quantize = state.range(0) != 0;
  for (auto _ : state) WriteGlb(path, Frame(), options);
  state.SetBytesProcessed(state.iterations() * fs::file_size(path));
  state.counters["MB"] = fs::file_size(path) / 1e6;
}
BENCHMARK(BM_WriteGlb)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// In memory, with the default options: what `live` sends the viewer for
// every frame (its meshes are about 31k vertices; this one is 50k).
void BM_EncodeGlb(benchmark::State& state) {
  size_t bytes = 0;
  for (auto _ : state) {
    const std::string glb = EncodeGlb(Frame());
    bytes = glb.size();
    benchmark::DoNotOptimize(glb.data());
  }
  state.SetBytesProcessed(state.iterations() * bytes);
}
BENCHMARK(BM_EncodeGlb)->Unit(benchmark::kMillisecond);

void BM_ReadGlb(benchmark::State& state) {
  const fs::path path = TempFile("frame.glb");
  WriteGlb(path, Frame());
  for (auto _ : state) benchmark::DoNotOptimize(ReadGltf(path));
  state.SetBytesProcessed(state.iterations() * fs::file_size(path));
}
BENCHMARK(BM_ReadGlb)->Unit(benchmark::kMillisecond);

// Arg: PNG compression level.
void BM_WriteTexturedGlb(benchmark::State& state) {
  const fs::path path = TempFile("textured.glb");
  GlbWriteOptions options;
  options.png_compression = static_cast<int>(state.range(0));
  for (auto _ : state) WriteGlb(path, TexturedFrame(), options);
  state.SetBytesProcessed(state.iterations() * fs::file_size(path));
  state.counters["MB"] = fs::file_size(path) / 1e6;
}
BENCHMARK(BM_WriteTexturedGlb)
    ->Arg(1)
    ->Arg(3)
    ->Arg(6)
    ->Arg(9)
    ->Unit(benchmark::kMillisecond);

void BM_ReadTexturedGlb(benchmark::State& state) {
  const fs::path path = TempFile("textured.glb");
  WriteGlb(path, TexturedFrame());
  for (auto _ : state) benchmark::DoNotOptimize(ReadGltf(path));
  state.SetBytesProcessed(state.iterations() * fs::file_size(path));
}
BENCHMARK(BM_ReadTexturedGlb)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace studio4d::mesh

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::error_code ec;
  std::filesystem::remove_all(studio4d::mesh::TempFile("x").parent_path(), ec);
  return 0;
}
