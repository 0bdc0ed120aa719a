// sequence.json, what the viewer reads to play a result (docs/viewer.md has
// the format): the fps, the frames and their GLB files, the rig with each
// camera's pose and intrinsics, the bounding box, units and up axis. `run`
// writes it into the result folder; `live` serves it with no frames.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "studio4d/core/rig.h"

namespace studio4d::pipeline {

struct SequenceFrame {
  int index = 0;
  double time_s = 0;
  std::string file;  // relative to the result folder
  int64_t bytes = 0;
};

struct SequenceInfo {
  double fps = 25;
  std::vector<SequenceFrame> frames;
  std::array<float, 3> bbox_min{}, bbox_max{};
  // "live": true for a stream: frames come from /live/next, not files.
  bool live = false;
  std::string report;  // "report.html", or empty for none
};

std::string SequenceJson(const core::Rig& rig, const SequenceInfo& info);

}  // namespace studio4d::pipeline
