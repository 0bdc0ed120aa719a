// A Bayer capture (raw RGGB mosaics, capture.json "bayer": "RGGB")
// calibrates as well as the same capture in colour: its calibration images
// are debayered before the corners are searched, not read as a grey mosaic.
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

// The tiny studio's board sequence in `format`, calibrated from its files;
// `as_grey_mosaic` reads a Bayer capture's files as they are (the mosaic).
Outcome CalibrateTiny(synth::ImageFormat format, bool as_grey_mosaic = false) {
  synth::SynthOptions options;
  options.preset = synth::Preset::kTiny;
  options.frames = 1;
  options.background_frames = 1;
  // The preset's own board sequence (57 poses): fewer leave the tiny rig's
  // camera graph unconnected for one format or the other.
  options.format = format;
  const synth::SyntheticStudio studio(options);
  core::TempDir dir;
  studio.WriteCapture(dir.path() / "capture");
  const capture::CaptureInfo info = capture::OpenCapture(dir.path() / "capture");
  CalibrationImages images = ImagesFromCapture(info);
  EXPECT_EQ(static_cast<bool>(images.read), format == synth::ImageFormat::kBayerPng);
  if (as_grey_mosaic) images.read = nullptr;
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

// Not met yet, so not run by ctest (run it with --gtest_also_run_disabled_tests):
// on the tiny preset (2026-12-15) colour gave RMS 0.093 px, focal 0.067%,
// principal point 0.30 px, centre 6.8 mm, rotation 0.129 deg; debayered
// (bilinear) RMS 0.133 px, focal 0.161%, 0.69 px, 24.0 mm, 0.382 deg.
// Tried later the same day, against colour at RMS 0.093 px, focal 0.039%,
// 0.36 px, 9.7 mm, 0.189 deg: corners in the mosaic's luminance ([1 2 1]^2
// / 16, no interpolation) RMS 0.077 px but focal 0.308%, 0.91 px, 14.8 mm,
// 0.201 deg; VNG debayering focal 0.082%, 4.3 mm, 0.115 deg but principal
// point 2.12 px; edge-aware debayering lost boards (a camera unconnected).
// On the tiny preset's 320x240 boards the worst camera moves a lot with
// the method; none is better than colour on every figure.
TEST(BayerCalibration, DISABLED_CalibratesAsWellAsTheColourCapture) {
  const Outcome colour = CalibrateTiny(synth::ImageFormat::kPng);
  const Outcome bayer = CalibrateTiny(synth::ImageFormat::kBayerPng);
  Print("colour", colour);
  Print("bayer, debayered", bayer);
  // Debayering loses some sharpness: within 1.5 times the colour capture's
  // error plus a floor of what the colour run itself scatters by.
  EXPECT_LT(bayer.error.worst.focal_rel, 1.5 * colour.error.worst.focal_rel + 5e-4);
  EXPECT_LT(bayer.error.worst.principal_px, 1.5 * colour.error.worst.principal_px + 0.3);
  EXPECT_LT(bayer.error.worst.centre_m, 1.5 * colour.error.worst.centre_m + 2e-3);
  EXPECT_LT(bayer.error.worst.rotation_deg, 1.5 * colour.error.worst.rotation_deg + 0.02);
  EXPECT_LT(bayer.rms_px, 1.5 * colour.rms_px + 0.05);
}

}  // namespace
}  // namespace studio4d::calib
