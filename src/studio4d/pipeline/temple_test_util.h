// Middlebury's templeSparseRing (../shared/data) from its own files to a mesh,
// by the same library calls as the commands of docs/real-data.md: import the
// par file, make a capture, segment with the dark method, reconstruct with
// the defaults chosen from the rig. Shared by the tests of that worked
// example (the hull's box, the texture's leave-one-out PSNR).
#pragma once

#include <filesystem>

#include "studio4d/capture/capture.h"
#include "studio4d/capture/make_capture.h"
#include "studio4d/core/rig.h"
#include "studio4d/core/rig_formats.h"
#include "studio4d/pipeline/reconstruct.h"
#include "studio4d/segment/segment_capture.h"

namespace studio4d::pipeline::testing {

struct TempleRun {
  core::Rig rig;  // the par file's order
  capture::CaptureInfo capture;
  segment::SegmentCaptureReport segmentation;
  ReconstructReport reconstruction;
  std::filesystem::path out_dir;  // masks/ and meshes/
};

// `temple`: the data set's folder; `work`: an empty folder for the results.
inline TempleRun ReconstructTemple(const std::filesystem::path& temple,
                                   const std::filesystem::path& work,
                                   int max_missing = 0) {
  TempleRun run;
  // import-calib --in templeSR_par.txt
  run.rig = core::ImportCalibration({temple / "templeSR_par.txt"}, {}).rig;
  core::WriteCalibJson(run.rig, work / "calib.json");
  // make-capture --images DIR --calib calib.json
  capture::MakeCaptureOptions make;
  make.images_dir = temple;
  make.calib_path = work / "calib.json";
  make.out_dir = work / "temple";
  capture::MakeCapture(make);
  run.capture = capture::OpenCapture(make.out_dir);
  // segment --method dark
  run.out_dir = work / "out";
  segment::SegmentCaptureOptions seg;
  seg.segment.method = segment::Method::kDark;
  run.segmentation = segment::SegmentCapture(run.capture, seg, run.out_dir);
  // reconstruct --capture temple --calib calib.json --masks out/masks
  ReconstructOptions options;
  options.capture_dir = make.out_dir;
  options.calib_path = make.calib_path;
  options.masks_dir = run.out_dir / "masks";
  options.out_dir = run.out_dir;
  options.auto_min_views = true;
  options.auto_voxel = true;
  options.hull.max_missing = max_missing;
  run.reconstruction = Reconstruct(options);
  return run;
}

}  // namespace studio4d::pipeline::testing
