// Calibration benchmarks (issue 4): the whole studio calibration (13 cameras x
// 40 images at 1624x1236: PNG decode, chessboard detection, Zhang 2000
// intrinsics, Ceres bundle adjustment after Triggs et al. 2000), and the
// detector alone against OpenCV's findChessboardCorners + cornerSubPix and
// findChessboardCornersSB on OpenCV's real sample photos. Accuracy against
// ground truth is reported as counters next to the time.
#include <filesystem>
#include <random>

#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/calib/board_test_util.h"
#include "studio4d/calib/calibrate.h"
#include "studio4d/calib/chessboard.h"
#include "studio4d/synth/studio.h"

namespace studio4d::calib {
namespace {

namespace fs = std::filesystem;

// A rendered studio calibration: the 13-camera rig, 39 board poses in the
// volume plus the floor board, rendered once into a temporary folder.
struct StudioData {
  fs::path dir;
  Board board{9, 6, 0.06};
  std::vector<core::Camera> cameras;
  std::vector<Pose> boards;
  CalibrationImages images;
  double detector_noise_px = 0;  // RMS of detected minus true corners

  StudioData() {
    dir = fs::temp_directory_path() / "studio4d_calib_bench_v2";
    cameras = testing::StudioRig(12, true, 1624, 1236, 1050, 3);
    boards = testing::ShownToPairs(cameras, board, 39, 4);
    boards.push_back(testing::FloorBoardPose(board));
    const int nc = static_cast<int>(cameras.size()), nv = static_cast<int>(boards.size());
    images.board = board;
    for (int v = 0; v < nv; ++v) images.view_names.push_back(fmt::format("{:06d}", v));
    images.cameras.resize(nc);
    for (int c = 0; c < nc; ++c) {
      images.cameras[c].name = cameras[c].name;
      fs::create_directories(dir / cameras[c].name);
      for (int v = 0; v < nv; ++v) {
        images.cameras[c].images.push_back(dir / cameras[c].name /
                                           (images.view_names[v] + ".png"));
      }
    }
    tbb::parallel_for(0, nc * nv, [&](int job) {
      const int c = job / nv, v = job % nv;
      const fs::path& path = images.cameras[c].images[v];
      if (fs::exists(path)) return;  // rendered by an earlier run
      const core::Camera& cam = cameras[c];
      const Pose cam_from_board = Pose{cam.R, cam.t} * boards[v];
      const Eigen::Vector3d to_cam =
          (cam.CentreInWorld() - boards[v] * board.Centre()).normalized();
      testing::RenderOptions render;
      render.supersample = 3;
      render.seed = job + 1;
      cv::Mat image;
      if (-boards[v].R.col(2).dot(to_cam) > 0.05 && cam_from_board.t.z() > 0) {
        image =
            testing::RenderBoard(cam, cam_from_board.R, cam_from_board.t, board, render);
      } else {  // its back or nothing: the empty room
        image = cv::Mat(cam.height, cam.width, CV_8U, cv::Scalar(render.background));
        cv::Mat noise(image.size(), CV_8U);
        cv::randn(noise, 0, render.noise_sigma);
        image += noise;
      }
      cv::imwrite(path.string(), image, {cv::IMWRITE_PNG_COMPRESSION, 1});
    });
  }
};

StudioData& Data() {
  static StudioData data;
  return data;
}

// The counters both rig benchmarks report: worst camera against the truth
// (focal per axis, principal point per axis), RMS against the corner noise
// the detector sees (`noise_sum` of squared errors over `corners` corners),
// and the stage times.
void ReportAgainstTruth(const CalibrationResult& result,
                        const std::vector<core::Camera>& truth, double noise_sum,
                        int corners, int corners_per_board, benchmark::State* state) {
  double focal = 0, pp = 0, centre = 0, rotation = 0;
  for (size_t c = 0; c < truth.size(); ++c) {
    const core::Camera& t = truth[c];
    const core::Camera& g = result.rig.cameras[c];
    focal =
        std::max({focal, std::abs(g.fx() / t.fx() - 1), std::abs(g.fy() / t.fy() - 1)});
    pp = std::max({pp, std::abs(g.cx() - t.cx()), std::abs(g.cy() - t.cy())});
    centre = std::max(centre, (g.CentreInWorld() - t.CentreInWorld()).norm());
    rotation = std::max(rotation, core::RotationAngleDeg(g.R, t.R));
  }
  auto& counters = state->counters;
  counters["rms_mpx"] = 1000 * result.rig.rms_px;
  counters["detector_noise_mpx"] =
      corners > 0 ? 1000 * std::sqrt(noise_sum / corners) : 0.0;
  counters["max_focal_err_pct"] = 100 * focal;
  counters["max_pp_err_px"] = pp;
  counters["max_centre_err_mm"] = 1000 * centre;
  counters["max_rot_err_deg"] = rotation;
  counters["detect_s"] = result.summary.detect_seconds;
  counters["intrinsics_s"] = result.summary.intrinsics_seconds;
  counters["bundle_s"] = result.summary.bundle_seconds;
  counters["observations"] = corners / corners_per_board;
}

void BM_CalibrateStudio(benchmark::State& state) {
  StudioData& data = Data();
  CalibrateOptions options;
  options.num_threads = static_cast<int>(state.range(0));
  CalibrationResult result;
  for (auto _ : state) {
    result = Calibrate(data.images, options);
    benchmark::DoNotOptimize(result.rig.cameras.data());
  }
  // Corner noise the detector sees: detected minus true projection.
  double sum = 0;
  int n = 0;
  const RigDetections det = DetectRig(data.images, options.detector, options.num_threads);
  for (size_t c = 0; c < data.cameras.size(); ++c) {
    for (size_t v = 0; v < data.boards.size(); ++v) {
      const auto& corners = det.cameras[c].views[v];
      for (size_t k = 0; k < corners.size(); ++k) {
        Eigen::Vector2d px;
        data.cameras[c].Project(data.boards[v] * data.board.Corner(static_cast<int>(k)),
                                &px);
        sum += (px - corners[k]).squaredNorm();
        ++n;
      }
    }
  }
  ReportAgainstTruth(result, data.cameras, sum, n, data.board.num_corners(), &state);
}
BENCHMARK(BM_CalibrateStudio)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

// The synthetic studio's own calibration sequence (synth preset "studio": 13
// cameras at 1624x1236, 57 board poses, the last on the floor), read from a
// capture folder written once, calibrated through the files as the CLI does.
void BM_CalibrateSynthStudio(benchmark::State& state) {
  synth::SynthOptions synth_options;
  synth_options.preset = synth::Preset::kStudio;
  synth_options.frames = 1;
  synth_options.background_frames = 1;
  const synth::SyntheticStudio studio(synth_options);
  const fs::path dir = fs::temp_directory_path() / "studio4d_calib_bench_synth_studio";
  if (!fs::exists(dir / "capture.json")) studio.WriteCapture(dir);
  const CalibrationImages images = ImagesFromCapture(capture::OpenCapture(dir));
  CalibrateOptions options;
  options.num_threads = static_cast<int>(state.range(0));
  options.world.board_height_m = studio.board_poses().back().t.z();
  CalibrationResult result;
  for (auto _ : state) {
    result = Calibrate(images, options);
    benchmark::DoNotOptimize(result.rig.cameras.data());
  }
  const core::Rig& truth = studio.rig();
  // Corner noise the detector sees (our corner (i, j) is synth's (i, rows-1-j)).
  const RigDetections det = DetectRig(images, options.detector, options.num_threads);
  double sum = 0;
  int n = 0;
  const auto& spec = studio.options().board;
  for (int c = 0; c < truth.size(); ++c) {
    for (size_t v = 0; v < studio.board_poses().size(); ++v) {
      const auto& corners = det.cameras[c].views[v];
      for (size_t k = 0; k < corners.size(); ++k) {
        const int i = static_cast<int>(k) % spec.cols,
                  j = static_cast<int>(k) / spec.cols;
        Eigen::Vector2d px;
        truth.cameras[c].Project(
            studio.board_poses()[v].Corner(spec, i, spec.rows - 1 - j), &px);
        sum += (px - corners[k]).squaredNorm();
        ++n;
      }
    }
  }
  ReportAgainstTruth(result, truth.cameras, sum, n, spec.cols * spec.rows, &state);
  std::fprintf(stderr, "%s", result.summary.Table().c_str());
}
BENCHMARK(BM_CalibrateSynthStudio)
    ->Arg(2)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

// OpenCV's own detection as in its calibration sample: findChessboardCorners
// (adaptive threshold, normalised) then cornerSubPix 11x11, 30 iterations.
std::vector<cv::Point2f> OpenCvDetect(const cv::Mat& image) {
  std::vector<cv::Point2f> corners;
  if (cv::findChessboardCorners(
          image, cv::Size(9, 6), corners,
          cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
    cv::cornerSubPix(
        image, corners, cv::Size(11, 11), cv::Size(-1, -1),
        cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 1e-4));
  }
  return corners;
}

// Detection alone on one 1624x1236 studio image holding a board.
cv::Mat StudioImage() {
  StudioData& data = Data();
  for (size_t v = 0; v < data.boards.size(); ++v) {
    if (testing::SeesBoard(data.cameras[0], data.boards[v], data.board)) {
      return cv::imread(data.images.cameras[0].images[v].string(), cv::IMREAD_GRAYSCALE);
    }
  }
  return {};
}

void BM_DetectStudioImage(benchmark::State& state) {
  const cv::Mat image = StudioImage();
  for (auto _ : state)
    benchmark::DoNotOptimize(DetectChessboard(image, Data().board).found);
}
BENCHMARK(BM_DetectStudioImage)->Unit(benchmark::kMillisecond);

void BM_DetectStudioImageOpenCv(benchmark::State& state) {
  const cv::Mat image = StudioImage();
  for (auto _ : state) {
    std::vector<cv::Point2f> corners = OpenCvDetect(image);
    benchmark::DoNotOptimize(corners.data());
  }
}
BENCHMARK(BM_DetectStudioImageOpenCv)->Unit(benchmark::kMillisecond);

void BM_DetectStudioImageSB(benchmark::State& state) {
  const cv::Mat image = StudioImage();
  for (auto _ : state) {
    std::vector<cv::Point2f> corners;
    benchmark::DoNotOptimize(cv::findChessboardCornersSB(
        image, cv::Size(9, 6), corners,
        cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY));
  }
}
BENCHMARK(BM_DetectStudioImageSB)->Unit(benchmark::kMillisecond);

// The real photos (OpenCV's left01..14.jpg, 640x480): per-image detection time.
std::vector<cv::Mat> RealImages() {
  std::vector<cv::Mat> out;
  for (int i = 1; i <= 14; ++i) {
    const cv::Mat m = cv::imread(
        fmt::format("/usr/share/doc/opencv-doc/examples/data/left{:02d}.jpg", i),
        cv::IMREAD_GRAYSCALE);
    if (!m.empty()) out.push_back(m);
  }
  return out;
}

void BM_DetectRealOurs(benchmark::State& state) {
  const auto images = RealImages();
  if (images.empty()) return state.SkipWithError("opencv-doc not installed");
  for (auto _ : state) {
    for (const auto& m : images)
      benchmark::DoNotOptimize(DetectChessboard(m, Board{9, 6, 0.025}).found);
  }
  state.counters["images"] = static_cast<double>(images.size());
}
BENCHMARK(BM_DetectRealOurs)->Unit(benchmark::kMillisecond);

void BM_DetectRealOpenCv(benchmark::State& state) {
  const auto images = RealImages();
  if (images.empty()) return state.SkipWithError("opencv-doc not installed");
  for (auto _ : state) {
    for (const auto& m : images) {
      std::vector<cv::Point2f> corners = OpenCvDetect(m);
      benchmark::DoNotOptimize(corners.data());
    }
  }
}
BENCHMARK(BM_DetectRealOpenCv)->Unit(benchmark::kMillisecond);

void BM_DetectRealSB(benchmark::State& state) {
  const auto images = RealImages();
  if (images.empty()) return state.SkipWithError("opencv-doc not installed");
  for (auto _ : state) {
    for (const auto& m : images) {
      std::vector<cv::Point2f> corners;
      benchmark::DoNotOptimize(cv::findChessboardCornersSB(m, cv::Size(9, 6), corners,
                                                           cv::CALIB_CB_NORMALIZE_IMAGE |
                                                               cv::CALIB_CB_EXHAUSTIVE |
                                                               cv::CALIB_CB_ACCURACY));
    }
  }
}
BENCHMARK(BM_DetectRealSB)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace studio4d::calib

BENCHMARK_MAIN();
