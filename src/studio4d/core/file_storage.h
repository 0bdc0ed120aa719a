// Reading a matrix from an OpenCV FileStorage node (YAML/XML calibration
// files) without trusting its header: shared by the readers of rig.cc and
// rig_formats.cc.
#pragma once

#include <algorithm>
#include <string>

#include <opencv2/core.hpp>

#include "studio4d/core/error.h"

namespace studio4d::core {

// Refuses what OpenCV 4.6's YAML parser never returns from: a second %YAML
// directive after the first (one glued to a "---" marker loops forever,
// found by fuzzing). OpenCV writes one document with the directive on the
// first line.
inline void CheckStorageText(const std::string& text, const std::string& source) {
  const size_t second = text.find("%YAML", 1);
  if (second != std::string::npos) {
    const size_t line = 1 + std::count(text.begin(), text.begin() + second, '\n');
    ThrowInputError(
        "{}: a second %YAML header at line {}; an OpenCV YAML file holds one document",
        source, line);
  }
}

// The matrix at `node` (a `!!opencv-matrix` map or a plain sequence), as
// OpenCV reads it; InputError naming `source` and `key` if it is not one.
// OpenCV allocates the rows x cols a map's header claims before reading a
// value, so a corrupt file could ask for gigabytes (a fuzzed input asked
// for 16 GiB): a calibration's matrices are small, so the header must say
// 1..64 rows and columns first.
inline cv::Mat ReadStorageMatrix(const cv::FileNode& node, const std::string& source,
                                 const char* key) {
  auto small = [](const cv::FileNode& n) {
    return n.isInt() && static_cast<int>(n) >= 1 && static_cast<int>(n) <= 64;
  };
  cv::Mat m;
  try {
    if (node.isMap() && (!small(node["rows"]) || !small(node["cols"]))) {
      ThrowInputError(
          "{}: field '{}' is not a matrix (its rows and cols must be integers in 1..64)",
          source, key);
    }
    node >> m;
  } catch (const cv::Exception& e) {
    ThrowInputError("{}: field '{}' is not a matrix: {}", source, key, e.err);
  }
  if (m.empty()) ThrowInputError("{}: field '{}' is not a matrix", source, key);
  return m;
}

}  // namespace studio4d::core
