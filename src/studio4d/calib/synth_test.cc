// Issue 4's accuracy on the synthetic studio (synth/studio.h): its rendered
// calibration sequence (boards shown to pairs of cameras, the last one lying
// on the floor and defining the world frame) through the whole calibration,
// compared with the true rig. Focal length within 0.2%, principal point
// within 1 px, camera centre within 5 mm, rotation within 0.05 degrees, and
// the RMS within 10% of the corner noise the detector sees (RMS of detected
// minus true projected corners).
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "studio4d/calib/calibrate.h"
#include "studio4d/core/test_util.h"
#include "studio4d/synth/studio.h"

namespace studio4d::calib {
namespace {

struct Outcome {
  core::Rig truth;
  core::Rig oracle;  // the adjustment started from the truth
  CalibrationResult result;
  double detector_noise_px = 0;
  int detections = 0;
  // Views where the printed face is turned to the camera by less than 53
  // degrees and every corner is 10 px inside the image (what synth places
  // for a pair), and how many of them the detector found.
  int presented = 0, presented_found = 0;
};

Outcome CalibrateSynthetic(synth::Preset preset) {
  synth::SynthOptions options;
  options.preset = preset;
  options.frames = 1;
  options.background_frames = 1;
  const synth::SyntheticStudio studio(options);
  Outcome out;
  out.truth = studio.rig();
  const auto& poses = studio.board_poses();
  const capture::BoardSpec& spec = studio.options().board;
  const Board board{spec.cols, spec.rows, spec.square};
  const int nc = studio.num_cameras(), nv = static_cast<int>(poses.size());
  // Through the files, as `studio4d calibrate --capture` reads them.
  core::TempDir dir;
  studio.WriteCapture(dir.path() / "capture");
  const CalibrationImages images =
      ImagesFromCapture(capture::OpenCapture(dir.path() / "capture"));
  EXPECT_EQ(images.board.square, board.square);
  const RigDetections det = DetectRig(images, DetectorOptions{});
  double sum = 0;
  for (int c = 0; c < nc; ++c) {
    for (int v = 0; v < nv; ++v) {
      const auto& corners = det.cameras[c].views[v];
      const core::Camera& cam = out.truth.cameras[c];
      bool presented =
          poses[v].R.col(2).dot((cam.CentreInWorld() - poses[v].t).normalized()) > 0.6;
      for (int k = 0; k < board.num_corners() && presented; ++k) {
        Eigen::Vector2d px;
        presented =
            cam.Project(poses[v].Corner(spec, k % board.cols, k / board.cols), &px) &&
            px.x() > 10 && px.y() > 10 && px.x() < cam.width - 11 &&
            px.y() < cam.height - 11;
      }
      out.presented += presented;
      out.presented_found += presented && !corners.empty();
      if (corners.empty()) continue;
      ++out.detections;
      for (int k = 0; k < board.num_corners(); ++k) {
        // Our corner (i, j) is synth's (i, rows - 1 - j): our board Y runs
        // opposite to synth's (ours has Z into the board, synth's out of it).
        const int i = k % board.cols, j = k / board.cols;
        Eigen::Vector2d truth;
        EXPECT_TRUE(out.truth.cameras[c].Project(
            poses[v].Corner(spec, i, board.rows - 1 - j), &truth));
        sum += (corners[k] - truth).squaredNorm();
      }
    }
  }
  out.detector_noise_px = std::sqrt(sum / (out.detections * board.num_corners()));
  {
    // Oracle: the bundle adjustment started from the truth, on the same
    // detections. Its errors are what the data allow (it is the maximum
    // likelihood estimate for Gaussian corner noise).
    BundleProblem p;
    p.board = board;
    p.cameras = out.truth.cameras;
    const Eigen::Matrix3d D = Eigen::Vector3d(1, -1, -1).asDiagonal();
    const Eigen::Vector3d shift(-board.Centre().x(), board.Centre().y(), 0);
    for (int v = 0; v < nv; ++v)
      p.boards.push_back({poses[v].R * D, poses[v].R * shift + poses[v].t});
    p.board_fixed.assign(nv, 0);
    p.board_fixed.back() = 1;
    for (int c = 0; c < nc; ++c) {
      for (int v = 0; v < nv; ++v) {
        if (!det.cameras[c].views[v].empty())
          p.observations.push_back({c, v, det.cameras[c].views[v]});
      }
    }
    SolveBundle(BundleOptions{}, &p);
    // The same rule as the pipeline for a k3 that folds the lens model.
    if (const std::vector<int> folded = FoldedCameras(p.cameras); !folded.empty()) {
      for (int c : folded) p.cameras[c].dist[4] = 0.0;
      p.fix_k3 = true;
      SolveBundle(BundleOptions{}, &p);
    }
    out.oracle.cameras = p.cameras;
  }
  CalibrateOptions calibrate;
  calibrate.world.board_height_m = poses.back().t.z();  // the plate's thickness
  out.result = CalibrateRig(det, calibrate);
  return out;
}

struct Bars {
  double focal = 0.002;  // relative
  double pp_px = 1.0;
  double centre_m = 0.005;
  double rotation_deg = 0.05;
};

void ExpectBars(const Outcome& o, const Bars& bars) {
  const core::Rig& rig = o.result.rig;
  ASSERT_EQ(rig.size(), o.truth.size());
  double focal = 0, pp = 0, centre = 0, rotation = 0;
  for (int c = 0; c < rig.size(); ++c) {
    const core::Camera& t = o.truth.cameras[c];
    const core::Camera& g = rig.cameras[c];
    EXPECT_EQ(g.name, t.name);
    EXPECT_NEAR(g.fx(), t.fx(), bars.focal * t.fx()) << t.name;
    EXPECT_NEAR(g.fy(), t.fy(), bars.focal * t.fy()) << t.name;
    EXPECT_NEAR(g.cx(), t.cx(), bars.pp_px) << t.name;
    EXPECT_NEAR(g.cy(), t.cy(), bars.pp_px) << t.name;
    EXPECT_LT((g.CentreInWorld() - t.CentreInWorld()).norm(), bars.centre_m) << t.name;
    EXPECT_LT(core::RotationAngleDeg(g.R, t.R), bars.rotation_deg) << t.name;
    focal =
        std::max({focal, std::abs(g.fx() / t.fx() - 1), std::abs(g.fy() / t.fy() - 1)});
    pp = std::max({pp, std::abs(g.cx() - t.cx()), std::abs(g.cy() - t.cy())});
    centre = std::max(centre, (g.CentreInWorld() - t.CentreInWorld()).norm());
    rotation = std::max(rotation, core::RotationAngleDeg(g.R, t.R));
  }
  EXPECT_NEAR(rig.rms_px, o.detector_noise_px, 0.1 * o.detector_noise_px);
  // The pipeline reaches the oracle's optimum: what is left is the data's.
  for (int c = 0; c < rig.size(); ++c) {
    const core::Camera& g = rig.cameras[c];
    const core::Camera& best = o.oracle.cameras[c];
    EXPECT_NEAR(g.fx(), best.fx(), 1e-4 * best.fx()) << g.name;
    EXPECT_LT((g.CentreInWorld() - best.CentreInWorld()).norm(), 1e-4) << g.name;
    EXPECT_LT(core::RotationAngleDeg(g.R, best.R), 1e-3) << g.name;
  }
  // The board stays detectable where it is shown.
  EXPECT_GT(o.presented_found, 0.9 * o.presented);
  std::printf(
      "%d detections (%d of %d boards shown face-on within 53 degrees), detector "
      "noise %.4f px, RMS %.4f px; worst: focal %.4f%%, principal point %.3f px, "
      "centre %.2f mm, rotation %.4f deg\n%s",
      o.detections, o.presented_found, o.presented, o.detector_noise_px, rig.rms_px,
      100 * focal, pp, 1000 * centre, rotation, o.result.summary.Table().c_str());
}

// The small preset (406x309): its calibration sequence (183 poses of an
// 11x8 board with 11 cm squares, tilted 30-45 degrees and spread over each
// camera's image; synth/studio.h) meets the issue's bars. What limits it is
// the world frame: the floor board, 3.4 m from the ring cameras with squares
// of ~5 px, fixes the rig's tilt to ~0.02 degrees, about half the rotation
// bar. The studio preset is measured by bench/calib_bench.cc
// (BM_CalibrateSynthStudio; docs/BENCHMARKS.md). The tiny preset is smaller
// still and not tested here.
TEST(SynthStudio, SmallPresetMeetsTheIssueBars) {
  ExpectBars(CalibrateSynthetic(synth::Preset::kSmall), Bars{});
}

}  // namespace
}  // namespace studio4d::calib
