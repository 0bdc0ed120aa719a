// Which file a URL path names inside a served folder, and its content type.
// The one place that decides what `studio4d view` may hand out: a path is
// served only when its real location (symlinks resolved) lies inside the
// folder, so neither "..", nor its percent-encoded forms (the server decodes
// before calling), nor a symlink pointing elsewhere can reach other files.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace studio4d::view {

struct Resolved {
  // 200: `file` is a regular file inside the root; 403: the path tries to
  // leave the root (or names something that is not a plain file); 404: no
  // such file.
  int status = 404;
  std::filesystem::path file;
};

// Resolves `relative` (a decoded URL path below the folder's mount point,
// '/'-separated, leading '/' allowed) against `root`, which must be
// canonical (std::filesystem::canonical). A directory resolves to its
// index.html when `directory_index` is set, else 404 (no listings).
Resolved ResolveUnder(const std::filesystem::path& root, std::string_view relative,
                      bool directory_index);

// The Content-Type for a file name, by its (case-insensitive) extension;
// application/octet-stream when unknown.
std::string ContentTypeFor(const std::filesystem::path& file);

}  // namespace studio4d::view
