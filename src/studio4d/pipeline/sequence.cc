// sequence.json (see sequence.h).
#include "studio4d/pipeline/sequence.h"

#include <nlohmann/json.hpp>

namespace studio4d::pipeline {

namespace {
nlohmann::json MatrixJson(const Eigen::Matrix3d& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2)});
  return rows;
}
}  // namespace

std::string SequenceJson(const core::Rig& rig, const SequenceInfo& info) {
  using nlohmann::json;
  json frames = json::array();
  for (const SequenceFrame& f : info.frames) {
    frames.push_back(
        {{"index", f.index}, {"time", f.time_s}, {"file", f.file}, {"bytes", f.bytes}});
  }
  json cameras = json::array();
  for (const core::Camera& c : rig.cameras) {
    cameras.push_back({{"name", c.name},
                       {"width", c.width},
                       {"height", c.height},
                       {"K", MatrixJson(c.K)},
                       {"dist", c.dist},
                       {"R", MatrixJson(c.R)},
                       {"t", {c.t.x(), c.t.y(), c.t.z()}}});
  }
  json sequence = {{"format", "studio4d-sequence"},
                   {"version", 1},
                   {"fps", info.fps},
                   {"units", "m"},
                   {"up", "z"},
                   {"frames", frames},
                   {"bbox", {{"min", info.bbox_min}, {"max", info.bbox_max}}},
                   {"cameras", cameras}};
  if (info.live) sequence["live"] = true;
  if (!info.report.empty()) sequence["report"] = info.report;
  return sequence.dump(1) + "\n";
}

}  // namespace studio4d::pipeline
