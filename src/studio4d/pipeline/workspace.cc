// Result-folder layout (see workspace.h).
#include "studio4d/pipeline/workspace.h"

#include <algorithm>
#include <charconv>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"

namespace fs = std::filesystem;

namespace studio4d::pipeline {

namespace {
// The frame index of "000012.glb" (or -1 for anything else).
int IndexOfStem(const fs::path& path) {
  const std::string stem = path.stem().string();
  int index = -1;
  const auto [end, err] = std::from_chars(stem.data(), stem.data() + stem.size(), index);
  if (err != std::errc() || end != stem.data() + stem.size() || stem.size() != 6)
    return -1;
  return index;
}
}  // namespace

Workspace::Workspace(fs::path root) : root_(std::move(root)) {}

std::string Workspace::FrameStem(int index) { return fmt::format("{:06d}", index); }

fs::path Workspace::MeshPath(int index, const std::string& extension) const {
  return root_ / "meshes" / (FrameStem(index) + extension);
}

fs::path Workspace::MaskPath(const std::string& camera, int index) const {
  return root_ / "masks" / camera / (FrameStem(index) + ".png");
}

fs::path Workspace::RecordPath(int index) const {
  return root_ / "records" / (FrameStem(index) + ".json");
}

std::string Workspace::RelativeMeshPath(int index) {
  return "meshes/" + FrameStem(index) + ".glb";
}

void Workspace::Create() const {
  if (fs::exists(root_) && !fs::is_directory(root_)) {
    ThrowInputError("{}: exists and is not a folder; choose another --out",
                    root_.string());
  }
  std::error_code ec;
  fs::create_directories(root_ / "meshes", ec);
  if (ec) {
    ThrowInputError("{}: cannot create the result folder ({}); choose another --out",
                    root_.string(), ec.message());
  }
}

void Workspace::RemoveFramesExcept(const std::vector<int>& keep) const {
  const std::set<int> kept(keep.begin(), keep.end());
  auto sweep = [&](const fs::path& folder) {
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) return;
    for (const auto& entry : fs::directory_iterator(folder, ec)) {
      if (!entry.is_regular_file()) continue;
      const int index = IndexOfStem(entry.path());
      if (index >= 0 && !kept.count(index)) fs::remove(entry.path(), ec);
    }
  };
  sweep(root_ / "meshes");
  sweep(root_ / "records");
  std::error_code ec;
  if (fs::is_directory(root_ / "masks", ec)) {
    for (const auto& entry : fs::directory_iterator(root_ / "masks", ec)) {
      if (entry.is_directory()) sweep(entry.path());
    }
  }
}

fs::path Workspace::StatePath(int index) const {
  return root_ / "records" / (FrameStem(index) + ".state");
}

std::optional<RunFingerprint> Workspace::ReadFingerprint() const {
  std::error_code ec;
  if (!fs::exists(RunPath(), ec)) return std::nullopt;
  try {
    const nlohmann::json j = nlohmann::json::parse(core::ReadTextFile(RunPath()));
    RunFingerprint f;
    f.take = j.at("take").get<std::string>();
    f.capture = j.value("capture", "");
    f.calibration = j.value("calibration", "");
    f.calibration_summary = j.value("calibration_summary", "");
    f.calibration_rms_px = j.value("calibration_rms_px", 0.0);
    f.calibration_warnings = j.value("calibration_warnings", std::vector<std::string>{});
    f.setup = j.value("setup", "");
    f.studio_frame = j.value("world", "studio") == "studio";
    return f;
  } catch (const nlohmann::json::exception& e) {
    ThrowInputError(
        "{}: not a run.json of studio4d ({}); is --out another program's folder? "
        "Choose another --out",
        RunPath().string(), e.what());
  }
}

void Workspace::WriteFingerprint(const RunFingerprint& f) const {
  const nlohmann::json j = {{"format", "studio4d-run"},
                            {"take", f.take},
                            {"capture", f.capture},
                            {"calibration", f.calibration},
                            {"calibration_summary", f.calibration_summary},
                            {"calibration_rms_px", f.calibration_rms_px},
                            {"calibration_warnings", f.calibration_warnings},
                            {"world", f.studio_frame ? "studio" : "camera"},
                            {"setup", f.setup}};
  core::WriteFileAtomic(RunPath(), j.dump(1) + "\n");
}

std::optional<RunFingerprint> Workspace::Open(const std::string& take) const {
  Create();
  std::optional<RunFingerprint> previous = ReadFingerprint();
  if (previous && previous->take != take) {
    ThrowInputError(
        "{}: holds the results of another take (capture {}); choose another --out or "
        "remove that folder",
        root_.string(), previous->capture);
  }
  // What a killed run left half-written.
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(root_, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (it->is_regular_file() && core::IsTemporaryPath(it->path())) {
      std::error_code ignored;
      fs::remove(it->path(), ignored);
    }
  }
  return previous;
}

void Workspace::WriteRecord(int index, const std::string& key,
                            const std::string& frame_json) const {
  // The frame JSON goes in as text so that it reads back exactly as written.
  core::WriteFileAtomic(RecordPath(index),
                        fmt::format("{{\"key\": {},\n\"frame\": {}}}\n",
                                    nlohmann::json(key).dump(), frame_json));
}

std::optional<std::string> Workspace::ReadRecord(int index,
                                                 const std::string& key) const {
  std::error_code ec;
  if (!fs::exists(RecordPath(index), ec)) return std::nullopt;
  try {
    const nlohmann::json j = nlohmann::json::parse(core::ReadTextFile(RecordPath(index)));
    if (j.at("key").get<std::string>() != key) return std::nullopt;
    return j.at("frame").dump();
  } catch (const std::exception&) {
    return std::nullopt;  // not ours or damaged: the frame is redone
  }
}

void Workspace::RemoveMasks() const {
  std::error_code ec;
  fs::remove_all(MasksDir(), ec);
}

std::vector<int> Workspace::MeshIndices(const std::string& extension) const {
  std::vector<int> indices;
  std::error_code ec;
  if (!fs::is_directory(root_ / "meshes", ec)) return indices;
  for (const auto& entry : fs::directory_iterator(root_ / "meshes", ec)) {
    if (entry.path().extension() != extension) continue;
    const int index = IndexOfStem(entry.path());
    if (index >= 0) indices.push_back(index);
  }
  std::sort(indices.begin(), indices.end());
  return indices;
}

}  // namespace studio4d::pipeline
