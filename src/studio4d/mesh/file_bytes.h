// Whole-file reads and word splitting for the mesh readers (internal to the
// mesh module).
//
// core::ReadTextFile streams through a std::ostringstream, which copies a
// file several times while its buffer grows: reading a 100k-triangle OBJ
// (9 MB) took 124 ms of CPU with it and 48 ms with this (bench/mesh_io_bench).
// This reads a regular file with one allocation and one read, and leaves
// every error (missing, a folder, unreadable) to core::ReadTextFile so the
// messages stay the project's.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "studio4d/core/file_io.h"

namespace studio4d::mesh::internal {

inline std::string ReadFileBytes(const std::filesystem::path& path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && std::filesystem::is_regular_file(path, ec)) {
    std::ifstream in(path, std::ios::binary);
    std::string data(static_cast<size_t>(size), '\0');
    if (in && in.read(data.data(), static_cast<std::streamsize>(size)) &&
        in.peek() == std::char_traits<char>::eof()) {
      return data;
    }
  }
  // Not a plain readable file, or it changed size while being read.
  return core::ReadTextFile(path);
}

// The words of a header or text line, split on spaces and tabs (views into
// `line`).
inline std::vector<std::string_view> SplitWords(std::string_view line) {
  std::vector<std::string_view> words;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) words.push_back(line.substr(start, i - start));
  }
  return words;
}

}  // namespace studio4d::mesh::internal
