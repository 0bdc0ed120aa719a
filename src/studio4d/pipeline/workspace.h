// The result folder of a run: the one place that knows its layout,
//
//   calib.json                     the rig used (calibrated or given)
//   meshes/NNNNNN.glb              one (textured) mesh per frame
//   masks/<camera>/NNNNNN.png      only when asked for (--save-masks)
//   records/NNNNNN.json            what each frame's run found (resume)
//   sequence.json                  what a viewer needs: fps, frames, rig, box
//   report.json, report.html       timings, counts, quality figures
//   run.json                       the fingerprint of options and inputs
//
// and the rules that keep it whole: every file is written atomically, and a
// folder always describes its last run (outputs of frames that the last run
// did not produce are removed).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace studio4d::pipeline {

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
  // Removes per-frame outputs (meshes, records, masks) of frames not in
  // `keep`, so a rerun over fewer frames leaves no stale results.
  void RemoveFramesExcept(const std::vector<int>& keep) const;
  // Frame indices that have a mesh file, ascending.
  std::vector<int> MeshIndices(const std::string& extension = ".glb") const;

 private:
  std::filesystem::path root_;
};

}  // namespace studio4d::pipeline
