// Reading a matrix from an OpenCV FileStorage node (YAML/XML calibration
// files) without trusting its header: shared by the readers of rig.cc and
// rig_formats.cc.
#pragma once

#include <algorithm>
#include <string>
#include <string_view>

#include <opencv2/core.hpp>

#include "studio4d/core/error.h"

namespace studio4d::core {

// Refuses what OpenCV 4.6's YAML parser never returns from (both found by
// fuzzing):
//   - a second %YAML directive after the first (one glued to a "---" marker
//     loops forever); OpenCV writes one document with the directive on the
//     first line;
//   - a line indented less than the document's first (the smallest:
//     "%YAML:1.0\n r:3\n:s--\ni"), which is not YAML either: the top level's
//     indentation is that of its first line. Lines inside a flow sequence or
//     map ([ ... ] over several lines, as OpenCV wraps long matrices) are not
//     held to it.
// XML text (its first character '<') is left to the XML parser.
inline void CheckStorageText(const std::string& text, const std::string& source) {
  const size_t second = text.find("%YAML", 1);
  if (second != std::string::npos) {
    const size_t line = 1 + std::count(text.begin(), text.begin() + second, '\n');
    ThrowInputError(
        "{}: a second %YAML header at line {}; an OpenCV YAML file holds one document",
        source, line);
  }
  const size_t first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos || text[first] == '<') return;
  size_t top = std::string::npos;  // the top level's indentation
  int flow_depth = 0;              // open [ and { at the start of the line
  size_t line_number = 0;
  for (size_t begin = 0; begin < text.size();) {
    size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    ++line_number;
    const std::string_view line(text.data() + begin, end - begin);
    begin = end + 1;
    const size_t indent = line.find_first_not_of(' ');
    if (indent == std::string_view::npos) continue;
    const std::string_view rest = line.substr(indent);
    const bool structure = rest[0] == '#' || rest[0] == '\r' || rest[0] == '%' ||
                           rest.substr(0, 3) == "---" || rest.substr(0, 3) == "...";
    if (flow_depth == 0 && !structure) {
      if (top == std::string::npos) {
        top = indent;
      } else if (indent < top) {
        ThrowInputError(
            "{}: line {} is indented less than the document's first line ({} spaces "
            "against {}); indent the top-level keys alike",
            source, line_number, indent, top);
      }
    }
    // Brackets outside quotes and comments carry over to the next lines.
    char quote = 0;
    for (size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (quote != 0) {
        if (c == quote) quote = 0;
      } else if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == '#' && (i == 0 || line[i - 1] == ' ')) {
        break;
      } else if (c == '[' || c == '{') {
        ++flow_depth;
      } else if ((c == ']' || c == '}') && flow_depth > 0) {
        --flow_depth;
      }
    }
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
