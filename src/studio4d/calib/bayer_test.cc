// A Bayer capture (raw RGGB mosaics, capture.json "bayer": "RGGB")
// calibrates as well as the same capture in colour: the corners are searched
// in the debayered images and refined in the levelled mosaics
// (DetectChessboardInMosaic), not read off a mosaic as if it were grey.
#include <cstdio>

#include <gtest/gtest.h>

#include "studio4d/calib/calibrate.h"
#include "studio4d/core/test_util.h"
#include "studio4d/eval/rig_error.h"
#include "studio4d/synth/studio.h"

namespace studio4d::calib {
namespace {

struct Outcome {
  eval::RigError error;
  double rms_px = 0;
};

// The small studio's board sequence (the 13-camera rig at 406x309) in
// `format`, calibrated from its files.
Outcome CalibrateSmall(synth::ImageFormat format) {
  synth::SynthOptions options;
  options.preset = synth::Preset::kSmall;
  options.frames = 1;
  options.background_frames = 1;
  // The preset's own board sequence (183 poses).
  options.format = format;
  const synth::SyntheticStudio studio(options);
  core::TempDir dir;
  studio.WriteCapture(dir.path() / "capture");
  const capture::CaptureInfo info = capture::OpenCapture(dir.path() / "capture");
  CalibrationImages images = ImagesFromCapture(info);
  EXPECT_EQ(images.read_gives_rggb_mosaics, format == synth::ImageFormat::kBayerPng);
  CalibrateOptions calibrate;
  calibrate.num_threads = 2;
  const CalibrationResult result = Calibrate(images, calibrate);
  return {eval::CompareRigs(result.rig, studio.rig()), result.summary.rms_px};
}

void Print(const char* name, const Outcome& o) {
  std::printf(
      "%-22s RMS %.3f px; worst camera: focal %.3f%%, principal point %.2f px, centre "
      "%.1f mm, rotation %.3f deg\n",
      name, o.rms_px, o.error.worst.focal_rel * 100, o.error.worst.principal_px,
      o.error.worst.centre_m * 1e3, o.error.worst.rotation_deg);
}

// Measured 2026-12-15 (small preset): colour RMS 0.064 px, worst camera
// focal 0.020%, principal point 0.09 px, centre 2.8 mm, rotation 0.027 deg;
// Bayer refined in the mosaic RMS 0.069 px, 0.039%, 0.07 px, 3.1 mm,
// 0.031 deg. Refined in the (bilinear) debayered image instead: RMS
// 0.102 px, 0.027%, 0.19 px, 12.2 mm, 0.229 deg, which fails the centre and
// rotation bounds below by 2x and 4x.
// On the tiny preset (320x240, boards of 6 px squares) the debayered search
// finds about half of colour's boards, and no method tried (bilinear, VNG,
// edge-aware, the mosaic's luminance) matched colour there.
TEST(BayerCalibration, CalibratesAsWellAsTheColourCapture) {
  const Outcome colour = CalibrateSmall(synth::ImageFormat::kPng);
  const Outcome bayer = CalibrateSmall(synth::ImageFormat::kBayerPng);
  Print("colour", colour);
  Print("bayer", bayer);
  // A mosaic has a third of the samples, each with one channel's noise:
  // within 1.5 times the colour capture's error plus a small floor (the
  // worst camera of 13 moves by about that between board sequences).
  EXPECT_LT(bayer.error.worst.focal_rel, 1.5 * colour.error.worst.focal_rel + 2e-4);
  EXPECT_LT(bayer.error.worst.principal_px, 1.5 * colour.error.worst.principal_px + 0.1);
  EXPECT_LT(bayer.error.worst.centre_m, 1.5 * colour.error.worst.centre_m + 1e-3);
  EXPECT_LT(bayer.error.worst.rotation_deg, 1.5 * colour.error.worst.rotation_deg + 0.01);
  EXPECT_LT(bayer.rms_px, 1.5 * colour.rms_px + 0.02);
}

}  // namespace
}  // namespace studio4d::calib
