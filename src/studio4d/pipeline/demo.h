// The demo: `run` on a synthetic capture of the virtual studio, every stage
// measured against its ground truth.
//
//   synth -> run (calibrate, segment, hull, cleanup, texture, GLB) -> eval
//
// It runs the same library functions as `studio4d run` and `studio4d eval`
// (no stage is special-cased for the demo) and writes what a run on real
// data would, plus the quality figures in report.json and report.html.
// `make demo` runs it.
#pragma once

#include <filesystem>
#include <string>

#include "studio4d/pipeline/evaluate.h"
#include "studio4d/pipeline/run.h"
#include "studio4d/synth/studio.h"

namespace studio4d::pipeline {

struct DemoOptions {
  // The capture goes to OUT/capture, the result to OUT itself.
  std::filesystem::path out_dir = "out/demo";
  // The synthetic capture. Defaults: small preset, 10 frames of "mixed".
  synth::Preset preset = synth::Preset::kSmall;
  synth::Motion motion = synth::Motion::kMixed;
  int frames = 10;
  uint64_t seed = 1;
  // Voxel size of the hull (m). Default 1 cm.
  double voxel_m = 0.01;
  TextureChoice texture = TextureChoice::kAtlas;
  int threads = 0;
  void Check() const;  // InputError naming the field
};

struct DemoReport {
  double synth_s = 0, run_s = 0, evaluate_s = 0;
  RunReport run;
  EvaluateReport quality;
  std::string ToString() const;  // a short table for a person
};

// Runs the chain; InputError from any stage propagates (nothing is faked).
DemoReport RunDemo(const DemoOptions& options);

}  // namespace studio4d::pipeline
