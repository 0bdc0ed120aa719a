// Segmentation speed at the reference studio's resolution (1624x1236), one
// core: each step of the paper's spherical method (PAPER.md 3.2) in ns/pixel,
// the whole method per image, and the two baselines beside it. The bar is the
// whole spherical method within 10 ms per image on one core.
// Run: taskset -c 0 build/bench/segment_bench
#include <array>
#include <memory>

#include <benchmark/benchmark.h>
#include <tbb/global_control.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/shrink.h"
#include "studio4d/segment/background_model.h"
#include "studio4d/segment/morphology.h"
#include "studio4d/segment/photometric.h"
#include "studio4d/segment/segmenter.h"
#include "studio4d/segment/spherical.h"
#include "studio4d/segment/test_scene.h"

namespace studio4d::segment {
namespace {

const testing::Scene& StudioScene() {
  static const testing::Scene scene = [] {
    testing::SceneOptions o;
    o.width = 1624;
    o.height = 1236;
    return testing::MakeScene(o);
  }();
  return scene;
}

void SetPerPixel(benchmark::State& state) {
  const double pixels = static_cast<double>(StudioScene().frame.total());
  // Seconds per pixel (the table shows it as e.g. "1.5n" = 1.5 ns/pixel).
  state.counters["per_pixel"] =
      benchmark::Counter(pixels, benchmark::Counter::kIsIterationInvariantRate |
                                     benchmark::Counter::kInvert);
}

void BM_Step1_ToSpherical(benchmark::State& state) {
  const cv::Mat& frame = StudioScene().frame;
  SphericalPlanes planes;
  ToSpherical(frame, &planes);  // builds the tables once
  for (auto _ : state) {
    ToSpherical(frame, &planes);
    benchmark::DoNotOptimize(planes.phi.data);
  }
  SetPerPixel(state);
}
BENCHMARK(BM_Step1_ToSpherical)->Unit(benchmark::kMillisecond);

struct Prepared {
  SphericalOptions options;
  SphericalPlanes frame;
  SphericalBackground background;
  cv::Mat diff, mask;
  RobustThreshold threshold;
  Prepared() {
    ToSpherical(StudioScene().frame, &frame);
    background = MakeSphericalBackground(StudioScene().background[0]);
    SphericalDifference(frame, background, options, &diff);
    threshold = ComputeRobustThreshold(diff, options);
    ThresholdDifference(diff, threshold.threshold, &mask);
  }
};
const Prepared& GetPrepared() {
  static const Prepared p;
  return p;
}

void BM_Step2_Difference(benchmark::State& state) {
  const Prepared& p = GetPrepared();
  cv::Mat diff;
  for (auto _ : state) {
    SphericalDifference(p.frame, p.background, p.options, &diff);
    benchmark::DoNotOptimize(diff.data);
  }
  SetPerPixel(state);
}
BENCHMARK(BM_Step2_Difference)->Unit(benchmark::kMillisecond);

void BM_Step3_Medians(benchmark::State& state) {
  const Prepared& p = GetPrepared();
  for (auto _ : state) {
    benchmark::DoNotOptimize(ComputeRobustThreshold(p.diff, p.options));
  }
  SetPerPixel(state);
}
BENCHMARK(BM_Step3_Medians)->Unit(benchmark::kMillisecond);

void BM_Step4_Threshold(benchmark::State& state) {
  const Prepared& p = GetPrepared();
  cv::Mat mask;
  for (auto _ : state) {
    ThresholdDifference(p.diff, p.threshold.threshold, &mask);
    benchmark::DoNotOptimize(mask.data);
  }
  SetPerPixel(state);
}
BENCHMARK(BM_Step4_Threshold)->Unit(benchmark::kMillisecond);

void BM_Step5_Morphology(benchmark::State& state) {
  const Prepared& p = GetPrepared();
  const CleanOptions clean;
  cv::Mat mask;
  for (auto _ : state) {
    p.mask.copyTo(mask);
    CleanMask(clean, &mask);
    benchmark::DoNotOptimize(mask.data);
  }
  SetPerPixel(state);
}
BENCHMARK(BM_Step5_Morphology)->Unit(benchmark::kMillisecond);

void BM_Whole(benchmark::State& state, Method method) {
  SegmentOptions options;
  options.method = method;
  auto segmenter = MakeSegmenter(StudioScene().background, options);
  for (auto _ : state) {
    benchmark::DoNotOptimize(segmenter->Segment(StudioScene().frame).data);
  }
  SetPerPixel(state);
}
BENCHMARK_CAPTURE(BM_Whole, spherical, Method::kSpherical)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Whole, rgb, Method::kRgb)->Unit(benchmark::kMillisecond);

// The spherical method without its photometric compensation (the scene's 8%
// illumination change makes the compensation run), to price it.
void BM_WholeUncompensated(benchmark::State& state) {
  SegmentOptions options;
  options.spherical.photometric_compensation = false;
  auto segmenter = MakeSegmenter(StudioScene().background, options);
  for (auto _ : state) {
    benchmark::DoNotOptimize(segmenter->Segment(StudioScene().frame).data);
  }
  SetPerPixel(state);
}
BENCHMARK(BM_WholeUncompensated)->Unit(benchmark::kMillisecond);

// The live path's half-size images: a full frame shrunk by 2x2 block means
// (ours), by OpenCV's area resize, and ours over what a camera segmented
// within its region reads (a box of a fifth of the image and every 8th row).
void BM_ShrinkHalf(benchmark::State& state, int variant) {
  const cv::Mat& frame = StudioScene().frame;
  const cv::Size half(frame.cols / 2, frame.rows / 2);
  cv::Mat shrunk(half, frame.type());
  const cv::Rect box(half.width / 3, half.height / 5, half.width / 3,
                     half.height * 3 / 5);
  for (auto _ : state) {
    if (variant == 0) {
      core::ShrinkByBlocks(frame, 2, cv::Rect(cv::Point(), half), &shrunk);
    } else if (variant == 1) {
      cv::resize(frame, shrunk, half, 0, 0, cv::INTER_AREA);
    } else {
      core::ShrinkByBlocks(frame, 2, cv::Rect(0, 4, half.width, half.height - 4), &shrunk,
                           8);
      core::ShrinkByBlocks(frame, 2, box, &shrunk);
    }
    benchmark::DoNotOptimize(shrunk.data);
  }
  SetPerPixel(state);
}
BENCHMARK_CAPTURE(BM_ShrinkHalf, blocks, 0)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ShrinkHalf, opencv_area, 1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ShrinkHalf, blocks_region_and_rows, 2)
    ->Unit(benchmark::kMillisecond);

// A tracked region read cold, as the live path reads it: the take's frames
// are far more than the caches hold, so every camera's region and sample
// rows come from memory. The frame is copied into 32 buffers (200 MB) and
// each iteration takes the next one; a region of 15% of the image (the
// studio actor's box with its margins) and every 15th row are shrunk, the
// gains estimated and the region compensated and differenced against the
// half-size background, as SphericalSegmenter::RawMaskWithin does.
void BM_RegionCold(benchmark::State& state) {
  const cv::Mat& frame = StudioScene().frame;
  constexpr int kCopies = 32;
  std::vector<cv::Mat> frames(kCopies);
  for (cv::Mat& f : frames) f = frame.clone();
  const cv::Size half(frame.cols / 2, frame.rows / 2);
  const cv::Mat background = core::ShrinkByBlocks(
      BackgroundModel::FromFrames(StudioScene().background).median(), 2);
  const SphericalBackground planes = MakeSphericalBackground(background);
  const cv::Rect region(half.width * 3 / 8, half.height / 5, half.width / 4,
                        half.height * 3 / 5);
  const SphericalBackground within{
      {planes.planes.rho(region), planes.planes.theta(region), planes.planes.phi(region)},
      planes.median_rho};
  const SphericalOptions options;
  std::vector<int> rows;
  for (int y = 7; y < half.height; y += 15) rows.push_back(y);
  const int n = static_cast<int>(rows.size());
  cv::Mat background_rows(n, half.width, frame.type()),
      sampled(n, half.width, frame.type());
  for (int i = 0; i < n; ++i) background.row(rows[i]).copyTo(background_rows.row(i));
  cv::Mat shrunk(half, frame.type()), compensated, diff;
  int next = 0;
  for (auto _ : state) {
    const cv::Mat& f = frames[next++ % kCopies];
    core::ShrinkByBlocks(f, 2, cv::Rect(0, 7, half.width, half.height - 7), &shrunk, 15);
    for (int i = 0; i < n; ++i) shrunk.row(rows[i]).copyTo(sampled.row(i));
    core::ShrinkByBlocks(f, 2, region, &shrunk);
    const ChannelGains gains = EstimateChannelGains(sampled, background_rows, 4000);
    CompensateFrame(shrunk(region), background(region), gains, &compensated);
    SphericalDifference(compensated, within, options, &diff, nullptr);
    benchmark::DoNotOptimize(diff.data);
  }
  state.counters["region_px"] = region.area();
}
BENCHMARK(BM_RegionCold)->Unit(benchmark::kMillisecond);

// The live path's whole call per camera: a half-size image segmented within
// the actor's box (the truth's box widened by 8 pixels, as the previous
// frame's silhouette gives it), threshold from every 15th row, cleaned, and
// the whole-image mask made. The masks are kept for 3 iterations, as 3
// frames in flight keep theirs while later frames are segmented.
void BM_SegmentWithin(benchmark::State& state) {
  const cv::Size half(StudioScene().frame.cols / 2, StudioScene().frame.rows / 2);
  std::vector<cv::Mat> background;
  for (const cv::Mat& b : StudioScene().background) {
    background.push_back(core::ShrinkByBlocks(b, 2));
  }
  const cv::Mat frame = core::ShrinkByBlocks(StudioScene().frame, 2);
  cv::Mat truth;
  cv::resize(StudioScene().truth, truth, half, 0, 0, cv::INTER_NEAREST);
  const cv::Rect box = cv::boundingRect(truth);
  const cv::Rect region =
      cv::Rect(box.x - 8, box.y - 8, box.width + 16, box.height + 16) &
      cv::Rect(cv::Point(), half);
  const std::unique_ptr<Segmenter> segmenter =
      MakeSegmenter(background, SegmentOptions{});
  std::array<cv::Mat, 3> held;
  int next = 0;
  for (auto _ : state) {
    held[next++ % 3] = segmenter->SegmentWithin(frame, region, 15);
    benchmark::DoNotOptimize(held[0].data);
  }
  state.counters["region_share"] = static_cast<double>(region.area()) / half.area();
}
BENCHMARK(BM_SegmentWithin)->Unit(benchmark::kMillisecond);

void BM_GainEstimate(benchmark::State& state) {
  const cv::Mat background =
      BackgroundModel::FromFrames(StudioScene().background).median();
  for (auto _ : state) {
    benchmark::DoNotOptimize(EstimateChannelGains(StudioScene().frame, background));
  }
  SetPerPixel(state);
}
BENCHMARK(BM_GainEstimate)->Unit(benchmark::kMillisecond);

void BM_Compensate(benchmark::State& state) {
  const cv::Mat background =
      BackgroundModel::FromFrames(StudioScene().background).median();
  const ChannelGains gains = EstimateChannelGains(StudioScene().frame, background);
  cv::Mat out;
  for (auto _ : state) {
    CompensateFrame(StudioScene().frame, background, gains, &out);
    benchmark::DoNotOptimize(out.data);
  }
  SetPerPixel(state);
}
BENCHMARK(BM_Compensate)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Whole, mog2, Method::kMog2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace studio4d::segment

int main(int argc, char** argv) {
  // Single-core figures: OpenCV's own threads off, TBB limited to one.
  cv::setNumThreads(1);
  tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
