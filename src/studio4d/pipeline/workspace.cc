// Result-folder layout (see workspace.h).
#include "studio4d/pipeline/workspace.h"

#include <algorithm>
#include <charconv>
#include <set>

#include <fmt/format.h>

#include "studio4d/core/error.h"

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
