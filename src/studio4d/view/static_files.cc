// Path resolution and content types for the viewer's HTTP server.
#include "studio4d/view/static_files.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <system_error>
#include <utility>

namespace studio4d::view {
namespace fs = std::filesystem;

namespace {

// True when `path` is `root` or below it, compared component by component
// (a string prefix would let /data/result2 pass for /data/result).
bool IsInside(const fs::path& root, const fs::path& path) {
  auto r = root.begin();
  auto p = path.begin();
  for (; r != root.end(); ++r, ++p) {
    if (p == path.end() || *r != *p) return false;
  }
  return true;
}

}  // namespace

Resolved ResolveUnder(const fs::path& root, std::string_view relative,
                      bool directory_index) {
  fs::path candidate = root;
  size_t start = 0;
  while (start <= relative.size()) {
    size_t end = relative.find('/', start);
    if (end == std::string_view::npos) end = relative.size();
    const std::string_view segment = relative.substr(start, end - start);
    start = end + 1;
    if (segment.empty() || segment == ".") continue;
    // ".." is refused outright rather than normalised away: no legitimate
    // viewer request needs it, and refusing it leaves nothing to get wrong.
    if (segment == "..") return {403, {}};
    // Control characters (a decoded %00 among them) and backslashes have no
    // business in our file names and would confuse the file system calls.
    const bool odd = std::any_of(segment.begin(), segment.end(), [](char c) {
      return static_cast<unsigned char>(c) < 0x20 || c == '\\' || c == 0x7f;
    });
    if (odd) return {403, {}};
    candidate /= fs::path(std::string(segment));
  }
  std::error_code error;
  // canonical() resolves every symlink on the way, so the containment check
  // below sees where the file really is.
  fs::path real = fs::canonical(candidate, error);
  if (error) return {404, {}};
  if (!IsInside(root, real)) return {403, {}};
  if (fs::is_directory(real, error)) {
    if (!directory_index) return {404, {}};
    real = fs::canonical(real / "index.html", error);
    if (error) return {404, {}};
    if (!IsInside(root, real)) return {403, {}};
  }
  if (!fs::is_regular_file(real, error)) return {403, {}};
  return {200, std::move(real)};
}

std::string ContentTypeFor(const fs::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  static constexpr std::array<std::pair<std::string_view, std::string_view>, 18> kTypes =
      {{
          {".html", "text/html; charset=utf-8"},
          {".htm", "text/html; charset=utf-8"},
          {".js", "text/javascript; charset=utf-8"},
          {".mjs", "text/javascript; charset=utf-8"},
          {".css", "text/css; charset=utf-8"},
          {".json", "application/json"},
          {".map", "application/json"},
          {".glb", "model/gltf-binary"},
          {".gltf", "model/gltf+json"},
          {".bin", "application/octet-stream"},
          {".png", "image/png"},
          {".jpg", "image/jpeg"},
          {".jpeg", "image/jpeg"},
          {".svg", "image/svg+xml"},
          {".ico", "image/x-icon"},
          {".txt", "text/plain; charset=utf-8"},
          {".wasm", "application/wasm"},
          {".ply", "application/octet-stream"},
      }};
  for (const auto& [extension, type] : kTypes) {
    if (ext == extension) return std::string(type);
  }
  return "application/octet-stream";
}

}  // namespace studio4d::view
