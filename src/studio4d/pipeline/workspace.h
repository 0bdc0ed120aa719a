// The result folder of a run: the one place that knows its layout,
//
//   calib.json                     the rig used (calibrated or given)
//   meshes/NNNNNN.glb              one (textured) mesh per frame
//   masks/<camera>/NNNNNN.png      only when asked for (--save-masks)
//   records/NNNNNN.json            what each frame's run found (resume)
//   sequence.json                  what a viewer needs: fps, frames, rig, box
//   report.json, report.html       timings, counts, quality figures
//   run.json                       the fingerprints of the take and the setup
//
// and the rules that keep it whole: every file is written atomically (a
// crash leaves at most a temporary, removed by the next Open), a folder
// always describes its last run (outputs of frames that the last run did not
// produce are removed), and it holds one take only.
//
// Resume rests on fingerprints (core::Fingerprint): run.json names the take
// (capture.json and the first frame's bytes) and what the calibration and
// the frames' setup were made from; each frame's record carries the key of
// everything its outputs depend on (setup, the frame's own input bytes), and
// is written after the frame's outputs: a record whose key matches means the
// frame is done.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace studio4d::pipeline {

// What run.json holds.
struct RunFingerprint {
  // The take: another take's results are never mixed with this one's.
  std::string take;
  std::string capture;  // its folder when written (named in errors)
  // What calib.json was made from (calibration images, board, options, or
  // the given file's bytes) and the summary line to report when reused.
  std::string calibration;
  std::string calibration_summary;
  double calibration_rms_px = 0;
  // What the calibration warned of (RunReport::warnings), said again when
  // it is reused.
  std::vector<std::string> calibration_warnings;
  // False when the world is a camera's frame (no floor-board view).
  bool studio_frame = true;
  // Everything every frame depends on: software version, options that
  // change outputs, the rig, the background images.
  std::string setup;
};

class Workspace {
 public:
  explicit Workspace(std::filesystem::path root);
  const std::filesystem::path& root() const { return root_; }

  // "000012": the six-digit stem every per-frame file uses.
  static std::string FrameStem(int index);

  std::filesystem::path CalibPath() const { return root_ / "calib.json"; }
  std::filesystem::path MeshPath(int index, const std::string& extension = ".glb") const;
  std::filesystem::path MaskPath(const std::string& camera, int index) const;
  std::filesystem::path MasksDir() const { return root_ / "masks"; }
  std::filesystem::path RecordPath(int index) const;
  std::filesystem::path SequencePath() const { return root_ / "sequence.json"; }
  std::filesystem::path ReportJsonPath() const { return root_ / "report.json"; }
  std::filesystem::path ReportHtmlPath() const { return root_ / "report.html"; }
  std::filesystem::path RunPath() const { return root_ / "run.json"; }
  // "meshes/000012.glb", relative to the root (what sequence.json lists).
  static std::string RelativeMeshPath(int index);

  // Creates the folder (InputError if the path is a file or cannot be made).
  void Create() const;
  // Create(), then: InputError if run.json names another take than `take`
  // (naming that take's capture folder); removes the temporaries a killed
  // run left; returns the previous run.json, if any.
  std::optional<RunFingerprint> Open(const std::string& take) const;
  std::optional<RunFingerprint> ReadFingerprint() const;
  void WriteFingerprint(const RunFingerprint& fingerprint) const;

  // records/NNNNNN.json: {"key": key, "frame": <frame_json>}, atomically.
  void WriteRecord(int index, const std::string& key,
                   const std::string& frame_json) const;
  // The frame JSON of the record of `index` if its key is `key`; nullopt if
  // there is none, it is unreadable or it was made from something else.
  std::optional<std::string> ReadRecord(int index, const std::string& key) const;
  // records/NNNNNN.state: binary side data of a frame that the next frame
  // needs (texture labels for temporal stability).
  std::filesystem::path StatePath(int index) const;
  // Removes masks/ whole (a run without --save-masks keeps none).
  void RemoveMasks() const;
  // Removes per-frame outputs (meshes, records, masks) of frames not in
  // `keep`, so a rerun over fewer frames leaves no stale results.
  void RemoveFramesExcept(const std::vector<int>& keep) const;
  // Frame indices that have a mesh file, ascending.
  std::vector<int> MeshIndices(const std::string& extension = ".glb") const;

 private:
  std::filesystem::path root_;
};

}  // namespace studio4d::pipeline
