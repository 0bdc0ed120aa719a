// `studio4d run`: a capture folder to a textured 4D sequence in one call.
//
//   calibrate (unless a calibration is given) -> background models ->
//   for every frame, in memory: segment -> hull -> cleanup -> texture -> GLB
//   -> sequence.json, report.json, report.html
//
// Frames stream through a TBB pipeline: a few are in flight at once (the
// take is never held in memory), each uses the cores its stages can, and
// results are written in frame order, each file atomically. The threads come
// from the caller (an arena of RunOptions::threads), progress goes to the
// caller's callback: the library draws no progress bar.
//
// Resume: a run into a folder that a killed run left continues it. Each
// frame's record is keyed by a fingerprint of everything its outputs depend
// on (see workspace.h); frames whose record matches are kept as they are,
// the others are done, and the calibration is reused when its inputs are
// unchanged. Outputs depend on nothing else (not the thread count, not the
// order frames finish in), so a resumed run's meshes, masks, calib.json and
// sequence.json are byte for byte those of an uninterrupted run; report.json
// and report.html differ only in timings and the count of frames reused.
#pragma once

#include <array>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "studio4d/pipeline/frame_processor.h"
#include "studio4d/pipeline/workspace.h"

namespace studio4d::pipeline {

struct RunOptions {
  std::filesystem::path capture_dir;
  std::filesystem::path out_dir;
  // calib.json to use; empty: calibrate from the capture's calibration/
  // images and write OUT/calib.json.
  std::filesystem::path calib_path;
  // When calibrating: height of the floor board's printed face above the
  // floor (the plate's thickness), so that Z = 0 is the floor (default 0).
  double board_height_m = 0.0;
  // Frame range "A:B" (B exclusive), "A:" or "" for all.
  std::string frames;
  FrameProcessorOptions processor;
  // Write OUT/masks/<camera>/NNNNNN.png too (default false: masks stay in
  // memory).
  bool save_masks = false;
  // Worker threads (default 0: every core).
  int threads = 0;
  // Frames in flight per thread (default 1: each frame already spreads its
  // cameras over the cores, and every frame in flight holds a worker's
  // segmenters and hull tables). Bounds the memory whatever the take's
  // length.
  int frames_per_thread = 1;
  // JPEG quality of the atlas inside each GLB (default 90).
  int jpeg_quality = 90;
  void Check() const;  // InputError naming the field
};

struct RunFrame {
  int index = 0;
  bool ok = true;
  std::string error;
  bool empty = false;
  int triangles = 0;
  int vertices = 0;
  bool watertight = false;
  int64_t bytes = 0;  // of the GLB
  double unseen_share = 0;
  int charts = 0;
  int atlas_width = 0, atlas_height = 0;
  StageTimes times;
  double write_ms = 0;
  std::vector<std::string> warnings;
  // The mesh's bounding box (for sequence.json).
  std::array<float, 3> bounds_min{}, bounds_max{};
  // Kept from an earlier, interrupted run with the same inputs (its times
  // are that run's).
  bool reused = false;
};

struct RunReport {
  std::string calibration;  // "calibrated (RMS 0.064 px)" or "given: FILE"
  double calibration_rms_px = 0;
  double calibrate_s = 0;
  std::vector<RunFrame> frames;
  int frames_done = 0, frames_skipped = 0, frames_empty = 0;
  int frames_reused = 0;  // of frames_done + frames_skipped
  bool calibration_reused = false;
  // Of the set-up, not of a frame: the world frame fell back to a camera's,
  // the calibration's adjustment stopped before converging.
  std::vector<std::string> warnings;
  RunFingerprint fingerprint;  // as written to run.json
  double seconds = 0;
  // Of `seconds`: before the first frame (calibration, background models,
  // set-up) and the frames themselves (read, processed, written).
  double setup_seconds = 0, frames_seconds = 0;
  int threads = 0;
  std::string ToString() const;  // a short table for a person
};

// Called after each frame is written, from one thread at a time.
using RunProgress = std::function<void(const RunFrame& frame, int done, int total)>;

// InputError on a bad capture, calibration or options, an --out that is a
// file or holds another take's results. Frames whose images cannot be read are skipped
// and reported; the run goes on.
RunReport RunPipeline(const RunOptions& options, const RunProgress& progress = nullptr);

}  // namespace studio4d::pipeline
