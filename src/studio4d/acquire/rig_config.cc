// RIG.json reader: every field is type-checked and range-checked here, so a
// mistyped rig fails before any camera is touched.
#include "studio4d/acquire/rig_config.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"

namespace studio4d::acquire {

using nlohmann::json;

const char* PixelFormatName(PixelFormat format) {
  switch (format) {
    case PixelFormat::kMono8:
      return "Mono8";
    case PixelFormat::kBayerRG8:
      return "BayerRG8";
    case PixelFormat::kRGB8:
      return "RGB8";
  }
  return "?";
}

PixelFormat ParsePixelFormat(const std::string& name, const std::string& where) {
  for (PixelFormat f :
       {PixelFormat::kBayerRG8, PixelFormat::kRGB8, PixelFormat::kMono8}) {
    if (name == PixelFormatName(f)) return f;
  }
  ThrowInputError(
      "{}: '{}' is not a pixel format studio4d records (BayerRG8, RGB8, Mono8)", where,
      name);
}

std::optional<PixelFormat> PixelFormatFromCode(uint32_t code) {
  for (PixelFormat f :
       {PixelFormat::kBayerRG8, PixelFormat::kRGB8, PixelFormat::kMono8}) {
    if (static_cast<uint32_t>(f) == code) return f;
  }
  return std::nullopt;
}

int BytesPerPixel(PixelFormat format) { return format == PixelFormat::kRGB8 ? 3 : 1; }

int RigConfig::Find(const std::string& name) const {
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

void RigConfig::Check() const {
  if (!(fps > 0 && fps <= 1000)) {
    ThrowInputError("{}: fps: {} is not a frame rate in (0, 1000]", source, fps);
  }
  if (trigger.empty()) {
    ThrowInputError("{}: trigger: empty; use \"off\" or a trigger line (\"Line0\")",
                    source);
  }
  if (cameras.empty()) {
    ThrowInputError(
        "{}: cameras: no cameras listed; add {{\"name\": \"cam00\", \"id\": ...}}",
        source);
  }
  std::set<std::string> names, ids;
  for (size_t i = 0; i < cameras.size(); ++i) {
    const CameraConfig& c = cameras[i];
    const std::string at = fmt::format("{}: cameras[{}]", source, i);
    if (c.name.empty()) ThrowInputError("{}.name: empty; every camera needs a name", at);
    if (c.name.find_first_of("/\\ ,") != std::string::npos) {
      ThrowInputError("{}.name: '{}' has a '/', '\\', ',' or space; names become folders",
                      at, c.name);
    }
    if (!names.insert(c.name).second) {
      ThrowInputError("{}.name: '{}' appears twice; names must be unique", at, c.name);
    }
    if (c.id.empty()) {
      ThrowInputError("{} ({}).id: empty; give the camera's address, serial or device id",
                      at, c.name);
    }
    if (!ids.insert(c.id).second) {
      ThrowInputError("{} ({}).id: '{}' names the same camera as another entry", at,
                      c.name, c.id);
    }
    if (c.exposure_us && !(*c.exposure_us > 0 && std::isfinite(*c.exposure_us))) {
      ThrowInputError("{} ({}).exposure_us: {} must be positive", at, c.name,
                      *c.exposure_us);
    }
    if (c.exposure_us && *c.exposure_us >= 1e6 / fps) {
      ThrowInputError(
          "{} ({}).exposure_us: {} us does not fit in a frame period of {:.0f} us", at,
          c.name, *c.exposure_us, 1e6 / fps);
    }
    if (c.gain && !(std::isfinite(*c.gain) && *c.gain >= 0)) {
      ThrowInputError("{} ({}).gain: {} must be >= 0", at, c.name, *c.gain);
    }
    if ((c.width && *c.width <= 0) || (c.height && *c.height <= 0)) {
      ThrowInputError("{} ({}).{}: must be positive", at, c.name,
                      c.width && *c.width <= 0 ? "width" : "height");
    }
    if (c.packet_size < 0) {
      ThrowInputError("{} ({}).packet_size: {} must be >= 0 (0 negotiates)", at, c.name,
                      c.packet_size);
    }
    for (double g : c.white_balance) {
      if (!(g > 0 && g <= 16)) {
        ThrowInputError("{} ({}).white_balance: gains [{}] must be in (0, 16]", at,
                        c.name, fmt::join(c.white_balance, ", "));
      }
    }
  }
}

namespace {

const std::set<std::string> kCameraKeys = {"name",        "id",          "pixel_format",
                                           "exposure_us", "gain",        "width",
                                           "height",      "packet_size", "white_balance"};
const std::set<std::string> kTopKeys = {
    "fps",  "trigger", "cameras", "pixel_format", "exposure_us",
    "gain", "width",   "height",  "packet_size",  "white_balance"};

void CheckKeys(const json& object, const std::set<std::string>& known,
               const std::string& where) {
  for (const auto& [key, value] : object.items()) {
    if (!known.count(key)) {
      ThrowInputError("{}: unknown field '{}' (known: {})", where, key,
                      fmt::join(known, ", "));
    }
  }
}

double GetNumber(const json& j, const std::string& where) {
  if (!j.is_number()) ThrowInputError("{}: {} is not a number", where, j.dump());
  return j.get<double>();
}

int GetInt(const json& j, const std::string& where) {
  if (!j.is_number_integer())
    ThrowInputError("{}: {} is not an integer", where, j.dump());
  return j.get<int>();
}

std::string GetString(const json& j, const std::string& where) {
  if (!j.is_string()) ThrowInputError("{}: {} is not a string", where, j.dump());
  return j.get<std::string>();
}

// "RIG.json: cameras[0] (cam00)" + "gain" -> "... (cam00).gain"; the top
// level ("RIG.json: ") takes the bare field name.
std::string Field(const std::string& where, const char* name) {
  return where.back() == ' ' ? where + name : where + "." + name;
}

// Applies the fields present in `j` over `c` (top-level defaults first, then
// the camera's own entry).
void ApplyCameraFields(const json& j, const std::string& where, CameraConfig* c) {
  if (j.contains("pixel_format")) {
    c->pixel_format =
        ParsePixelFormat(GetString(j["pixel_format"], Field(where, "pixel_format")),
                         Field(where, "pixel_format"));
  }
  if (j.contains("exposure_us"))
    c->exposure_us = GetNumber(j["exposure_us"], Field(where, "exposure_us"));
  if (j.contains("gain")) c->gain = GetNumber(j["gain"], Field(where, "gain"));
  if (j.contains("width")) c->width = GetInt(j["width"], Field(where, "width"));
  if (j.contains("height")) c->height = GetInt(j["height"], Field(where, "height"));
  if (j.contains("packet_size"))
    c->packet_size = GetInt(j["packet_size"], Field(where, "packet_size"));
  if (j.contains("white_balance")) {
    const json& wb = j["white_balance"];
    if (!wb.is_array() || wb.size() != 3) {
      ThrowInputError("{}: {} is not three gains [R, G, B]",
                      Field(where, "white_balance"), wb.dump());
    }
    for (int k = 0; k < 3; ++k) {
      c->white_balance[k] =
          GetNumber(wb[k], fmt::format("{}[{}]", Field(where, "white_balance"), k));
    }
  }
}

}  // namespace

RigConfig ParseRigConfig(const std::string& text, const std::string& source) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::parse_error& e) {
    ThrowInputError("{}: not valid JSON ({}); fix the file", source, e.what());
  }
  if (!root.is_object()) ThrowInputError("{}: the top level must be an object", source);
  CheckKeys(root, kTopKeys, source);
  RigConfig rig;
  rig.source = source;
  if (root.contains("fps")) rig.fps = GetNumber(root["fps"], source + ": fps");
  if (root.contains("trigger"))
    rig.trigger = GetString(root["trigger"], source + ": trigger");
  CameraConfig defaults;
  ApplyCameraFields(root, source + ": ", &defaults);
  if (!root.contains("cameras") || !root["cameras"].is_array()) {
    ThrowInputError("{}: cameras: missing or not a list of cameras", source);
  }
  const json& cams = root["cameras"];
  for (size_t i = 0; i < cams.size(); ++i) {
    const std::string where = fmt::format("{}: cameras[{}]", source, i);
    if (!cams[i].is_object()) ThrowInputError("{}: not an object", where);
    CheckKeys(cams[i], kCameraKeys, where);
    CameraConfig c = defaults;
    if (cams[i].contains("name")) c.name = GetString(cams[i]["name"], where + ".name");
    if (cams[i].contains("id")) c.id = GetString(cams[i]["id"], where + ".id");
    ApplyCameraFields(cams[i], where + (c.name.empty() ? "" : " (" + c.name + ")"), &c);
    rig.cameras.push_back(std::move(c));
  }
  rig.Check();
  return rig;
}

RigConfig ReadRigConfig(const std::filesystem::path& path) {
  return ParseRigConfig(core::ReadTextFile(path), path.string());
}

RigConfig SelectCameras(const RigConfig& rig, const std::vector<std::string>& names) {
  if (names.empty()) return rig;
  RigConfig out = rig;
  out.cameras.clear();
  for (const std::string& name : names) {
    const int i = rig.Find(name);
    if (i < 0) {
      std::vector<std::string> known;
      for (const auto& c : rig.cameras) known.push_back(c.name);
      ThrowInputError("--cameras: '{}' is not a camera of {} (it has {})", name,
                      rig.source, fmt::join(known, ", "));
    }
    out.cameras.push_back(rig.cameras[i]);
  }
  out.Check();
  return out;
}

std::vector<std::string> SplitCameraList(const std::string& list) {
  std::vector<std::string> out;
  if (list.empty()) return out;
  size_t start = 0;
  while (true) {
    const size_t comma = list.find(',', start);
    const std::string item = list.substr(start, comma - start);
    if (item.empty()) ThrowInputError("--cameras: '{}' has an empty name", list);
    out.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

}  // namespace studio4d::acquire
