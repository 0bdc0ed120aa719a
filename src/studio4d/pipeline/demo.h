// The demo: the whole chain on a synthetic capture, every stage measured
// against the synthetic studio's ground truth.
//
//   synth -> calibrate -> segment -> reconstruct -> compare with truth
//
// It runs the same library functions as the individual commands (no stage is
// special-cased for the demo) and writes everything a run on real data would,
// plus report.json with the quality figures. `make demo` runs it.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "studio4d/eval/rig_error.h"
#include "studio4d/synth/studio.h"

namespace studio4d::pipeline {

struct DemoOptions {
  // Everything goes here: capture/, calib.json, masks/, meshes/, report.json.
  std::filesystem::path out_dir = "out/demo";
  // The synthetic capture. Defaults: small preset, 10 frames of "mixed".
  synth::Preset preset = synth::Preset::kSmall;
  synth::Motion motion = synth::Motion::kMixed;
  int frames = 10;
  uint64_t seed = 1;
  // Voxel size of the hull (m). Default 1 cm.
  double voxel_m = 0.01;
  void Check() const;
};

struct DemoFrame {
  int index = 0;
  int triangles = 0;
  bool watertight = false;
  double chamfer_mm = 0;        // symmetric mean, hull mesh vs true surface
  double hull_to_truth_mm = 0;  // one way: how far the hull bulges out
  double truth_to_hull_mm = 0;  // one way: what the hull misses
};

struct DemoReport {
  int num_cameras = 0;
  double synth_s = 0, calibrate_s = 0, segment_s = 0, reconstruct_s = 0, evaluate_s = 0;
  double calib_rms_px = 0;
  eval::RigError calib_error;
  double mask_mean_f1 = 0, mask_min_f1 = 0;
  std::vector<DemoFrame> frames;
  // A table for a person.
  std::string ToString() const;
};

// Runs the chain; InputError from any stage propagates (nothing is faked).
DemoReport RunDemo(const DemoOptions& options);

}  // namespace studio4d::pipeline
