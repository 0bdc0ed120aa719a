// Decoding a capture's frames: one camera image of the reference studio
// (the synthetic studio's studio preset, 1624x1236 RGB, frame 0 of camera 0)
// as PNG, the file a take holds 13 of per frame. core::DecodeImage (the fast
// path of core/png_decode.h) against OpenCV's cv::imdecode (libpng and zlib)
// on the same bytes, one thread each. Then the same image as a camera
// delivers it, an RGGB mosaic, made into the live path's half-size colour
// image: by quads (core::HalveRggb) against OpenCV's debayering at full size
// (bilinear, and the edge-aware one the camera source uses) then halving.
//
//   build/bench/image_io_bench
#include <benchmark/benchmark.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/capture/capture.h"
#include "studio4d/core/file_io.h"
#include "studio4d/core/shrink.h"
#include "studio4d/synth/studio.h"

namespace studio4d::core {
namespace {

const std::string& StudioPng() {
  static const std::string png = [] {
    synth::SynthOptions options;
    options.preset = synth::Preset::kStudio;
    options.frames = 1;
    options.calibration_frames = 1;
    options.background_frames = 1;
    const synth::SyntheticStudio studio(options);
    const cv::Mat image = studio.RenderFrame(0).images[0];
    std::vector<uchar> encoded;
    cv::imencode(".png", image, encoded);  // as `synth` writes a take
    return std::string(encoded.begin(), encoded.end());
  }();
  return png;
}

void BM_DecodePng(benchmark::State& state) {
  const std::string& png = StudioPng();
  for (auto _ : state) {
    const cv::Mat image = DecodeImage(png, "frame.png");
    benchmark::DoNotOptimize(image.data);
  }
  state.counters["MB"] = png.size() / 1e6;
}

void BM_DecodePngOpenCv(benchmark::State& state) {
  const std::string& png = StudioPng();
  const std::vector<uchar> buffer(png.begin(), png.end());
  for (auto _ : state) {
    const cv::Mat image = cv::imdecode(buffer, cv::IMREAD_UNCHANGED);
    benchmark::DoNotOptimize(image.data);
  }
}

const cv::Mat& StudioMosaic() {
  static const cv::Mat mosaic =
      capture::MosaicRggb(DecodeImage(StudioPng(), "frame.png"));
  return mosaic;
}

void BM_HalveRggb(benchmark::State& state) {
  const cv::Mat& mosaic = StudioMosaic();
  cv::Mat half(mosaic.rows / 2, mosaic.cols / 2, CV_8UC3);
  for (auto _ : state) {
    HalveRggb(mosaic, cv::Rect(0, 0, half.cols, half.rows), &half);
    benchmark::DoNotOptimize(half.data);
  }
}

// OpenCV's debayering at full size (its "BG" codes are RGGB), then halved.
void BM_DebayerThenHalve(benchmark::State& state) {
  const cv::Mat& mosaic = StudioMosaic();
  const int code = state.range(0) ? cv::COLOR_BayerBG2BGR_EA : cv::COLOR_BayerBG2BGR;
  cv::Mat bgr, half(mosaic.rows / 2, mosaic.cols / 2, CV_8UC3);
  for (auto _ : state) {
    cv::cvtColor(mosaic, bgr, code);
    ShrinkByBlocks(bgr, 2, cv::Rect(0, 0, half.cols, half.rows), &half);
    benchmark::DoNotOptimize(half.data);
  }
  state.SetLabel(state.range(0) ? "edge-aware" : "bilinear");
}

BENCHMARK(BM_DecodePng)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HalveRggb)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DebayerThenHalve)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DecodePngOpenCv)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace studio4d::core

BENCHMARK_MAIN();
