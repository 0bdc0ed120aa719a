// Scene reading and the GLB assembly behind `studio4d compose`.
#include "studio4d/view/compose.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <numbers>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/mesh/gltf.h"
#include "studio4d/mesh/mesh.h"

namespace studio4d::view {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

struct Sequence {
  fs::path dir;
  double fps = 25;
  std::vector<fs::path> files;  // in frame order
};

struct Instance {
  std::string name;
  int sequence = 0;
  Eigen::Affine3d transform = Eigen::Affine3d::Identity();  // studio frame
  double offset = 0;
  double speed = 1;
};

struct Scene {
  std::vector<Sequence> sequences;
  std::vector<Instance> instances;
  bool floor = true;
  double floor_radius = 15;
  double duration = 0;  // seconds until every instance has played through
};

json ParseJsonFile(const fs::path& path, const char* what) {
  json j = json::parse(core::ReadTextFile(path), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    ThrowInputError("{}: not a valid {} (JSON object expected)", path.string(), what);
  }
  return j;
}

// A number field within [lo, hi] (finite: scene times and placements are cast
// to frame indices and written to glTF, which has no infinities).
double Number(const json& object, const char* key, double fallback, const fs::path& file,
              const std::string& where, double lo = -1e6, double hi = 1e6) {
  if (!object.is_object() || !object.contains(key)) return fallback;
  if (!object[key].is_number()) {
    ThrowInputError("{}: {} \"{}\" must be a number", file.string(), where, key);
  }
  const double value = object[key].get<double>();
  if (!(value >= lo && value <= hi)) {
    ThrowInputError("{}: {} \"{}\" is {}; it must be in [{}, {}]", file.string(), where,
                    key, value, lo, hi);
  }
  return value;
}

// What a field must be, for a file whose JSON has a field of another type
// (nlohmann's own exception names no file).
template <typename Read>
auto ReadingFields(const fs::path& file, Read&& read) {
  try {
    return read();
  } catch (const json::exception& e) {
    ThrowInputError(
        "{}: a field has the wrong type ({}); docs/viewer.md shows the format",
        file.string(), e.what());
  }
}

// The longest scene `compose --animated` writes: an hour of 25 fps steps.
constexpr double kMaxSceneSeconds = 3600;

Sequence ReadSequence(const fs::path& dir) {
  const fs::path path = dir / "sequence.json";
  const json j = ParseJsonFile(path, "sequence.json");
  return ReadingFields(path, [&] {
    if (j.value("format", "") != "studio4d-sequence") {
      ThrowInputError("{}: not a studio4d-sequence file", path.string());
    }
    Sequence sequence;
    sequence.dir = dir;
    sequence.fps = Number(j, "fps", 25, path, "the sequence's", 1e-3, 1000);
    const json frames_json = j.value("frames", json::array());
    if (!frames_json.is_array()) {
      ThrowInputError("{}: \"frames\" must be a list", path.string());
    }
    std::vector<std::pair<int, fs::path>> frames;
    for (const auto& frame : frames_json) {
      if (!frame.is_object() || !frame.contains("file") || !frame["file"].is_string()) {
        ThrowInputError("{}: a frame has no \"file\"", path.string());
      }
      const double index = Number(frame, "index", 0, path, "a frame's", 0, 1e9);
      frames.emplace_back(static_cast<int>(index),
                          dir / frame["file"].get<std::string>());
    }
    if (frames.empty())
      ThrowInputError("{}: no frames; nothing to compose", path.string());
    std::sort(frames.begin(), frames.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    for (auto& frame : frames) sequence.files.push_back(std::move(frame.second));
    return sequence;
  });
}

Scene ReadScene(const fs::path& path) {
  const json j = ParseJsonFile(path, "scene file");
  return ReadingFields(path, [&] {
    if (j.value("format", "") != "studio4d-scene" || j.value("version", 0) != 1) {
      ThrowInputError("{}: not a studio4d-scene version 1 file (\"format\", \"version\")",
                      path.string());
    }
    Scene scene;
    const json environment = j.value("environment", json::object());
    if (!environment.is_object()) {
      ThrowInputError("{}: \"environment\" must be an object", path.string());
    }
    scene.floor = environment.value("floor", true);
    scene.floor_radius =
        Number(environment, "floor_radius", 15, path, "environment", 1e-3, 1e4);
    std::map<std::string, int> sequence_index;
    const json instances = j.value("instances", json::array());
    if (!instances.is_array() || instances.empty()) {
      ThrowInputError("{}: no \"instances\"; add at least one", path.string());
    }
    for (size_t k = 0; k < instances.size(); ++k) {
      const json& spec = instances[k];
      const std::string where = "instance " + std::to_string(k);
      if (!spec.is_object() || !spec.contains("sequence") ||
          !spec["sequence"].is_string()) {
        ThrowInputError(
            "{}: {} has no \"sequence\" (a result folder, relative to the scene)",
            path.string(), where);
      }
      const fs::path dir =
          (path.parent_path() / spec["sequence"].get<std::string>()).lexically_normal();
      const auto [it, added] =
          sequence_index.emplace(dir.string(), static_cast<int>(scene.sequences.size()));
      if (added) scene.sequences.push_back(ReadSequence(dir));
      Instance instance;
      instance.name = spec.value("name", where);
      instance.sequence = it->second;
      Eigen::Vector3d position = Eigen::Vector3d::Zero();
      if (spec.contains("position")) {
        const json& p = spec["position"];
        const auto metres = [](const json& x) {
          return x.is_number() && std::abs(x.get<double>()) <= 1e6;
        };
        if (!p.is_array() || p.size() != 3 || !metres(p[0]) || !metres(p[1]) ||
            !metres(p[2])) {
          ThrowInputError(
              "{}: {} \"position\" must be [x, y, z] in metres (within 1000 km)",
              path.string(), where);
        }
        position = {p[0].get<double>(), p[1].get<double>(), p[2].get<double>()};
      }
      const double rotation =
          Number(spec, "rotation_deg", 0, path, where) * std::numbers::pi / 180;
      const double scale = Number(spec, "scale", 1, path, where, 1e-6, 1e6);
      instance.transform = Eigen::Translation3d(position) *
                           Eigen::AngleAxisd(rotation, Eigen::Vector3d::UnitZ()) *
                           Eigen::Scaling(scale);
      instance.offset = Number(spec, "time_offset", 0, path, where);
      instance.speed = Number(spec, "speed", 1, path, where, -1e3, 1e3);
      const Sequence& sequence = scene.sequences[instance.sequence];
      if (instance.speed != 0) {  // a still instance (speed 0) never ends
        const double plays =
            sequence.files.size() / sequence.fps / std::abs(instance.speed);
        if (plays > kMaxSceneSeconds) {
          ThrowInputError(
              "{}: {} plays for {:.0f} s at speed {}; an animated scene may last at most "
              "{:.0f} s",
              path.string(), where, plays, instance.speed, kMaxSceneSeconds);
        }
        scene.duration = std::max(scene.duration, plays);
      }
      scene.instances.push_back(std::move(instance));
    }
    return scene;
  });
}

// The frame of an instance at scene time t; sequences loop (as in the viewer).
int FrameAt(const Scene& scene, const Instance& instance, double t) {
  const Sequence& sequence = scene.sequences[instance.sequence];
  const long n = static_cast<long>(sequence.files.size());
  const long i = static_cast<long>(
      std::floor((t * instance.speed + instance.offset) * sequence.fps + 1e-6));
  return static_cast<int>(((i % n) + n) % n);
}

uint32_t ReadU32(const std::string& bytes, size_t at) {
  uint32_t value;
  std::memcpy(&value, bytes.data() + at, 4);
  return value;
}

void AppendU32(std::string* out, uint32_t value) {
  char bytes[4];
  std::memcpy(bytes, &value, 4);
  out->append(bytes, 4);
}

// One glTF document built from the meshes of several GLBs plus our nodes and
// animation; the parts' buffer views are appended to one binary chunk.
class GlbAssembler {
 public:
  GlbAssembler() {
    for (const char* key : {"bufferViews", "accessors", "images", "samplers", "textures",
                            "materials", "meshes", "nodes", "animations"}) {
      doc_[key] = json::array();
    }
  }

  // Copies the meshes of a GLB (`bytes`, read from `name`); returns the
  // index the first of them gets here.
  int AddMeshesOf(const std::string& bytes, const std::string& name) {
    return ReadingFields(name, [&] { return AddMeshesOfUnchecked(bytes, name); });
  }

  int AddNode(json node) {
    doc_["nodes"].push_back(std::move(node));
    return static_cast<int>(doc_["nodes"].size()) - 1;
  }
  json& node(int index) { return doc_["nodes"][index]; }

 private:
  int AddMeshesOfUnchecked(const std::string& bytes, const std::string& name) {
    if (bytes.size() < 20 || ReadU32(bytes, 0) != 0x46546C67u || ReadU32(bytes, 4) != 2) {
      ThrowInputError("{}: not a GLB (glTF 2.0 binary) file", name);
    }
    const uint32_t json_length = ReadU32(bytes, 12);
    if (ReadU32(bytes, 16) != 0x4E4F534Au || 20 + size_t{json_length} > bytes.size()) {
      ThrowInputError("{}: GLB without a JSON chunk", name);
    }
    json part = json::parse(bytes.substr(20, json_length), nullptr, false);
    if (part.is_discarded()) ThrowInputError("{}: GLB with a broken JSON chunk", name);
    std::string bin;
    const size_t bin_at = 20 + size_t{json_length};
    if (bin_at + 8 <= bytes.size() && ReadU32(bytes, bin_at + 4) == 0x004E4942u) {
      bin = bytes.substr(bin_at + 8, ReadU32(bytes, bin_at));
    }
    while (bin_.size() % 4) bin_.push_back('\0');
    const size_t base = bin_.size();
    bin_ += bin;
    const size_t views = doc_["bufferViews"].size(), accessors = doc_["accessors"].size(),
                 images = doc_["images"].size(), samplers = doc_["samplers"].size(),
                 textures = doc_["textures"].size(), materials = doc_["materials"].size();
    const int first_mesh = static_cast<int>(doc_["meshes"].size());
    auto shift = [](json& object, const char* key, size_t by) {
      if (object.contains(key)) object[key] = object[key].get<size_t>() + by;
    };
    for (json view : part.value("bufferViews", json::array())) {
      view["buffer"] = 0;
      view["byteOffset"] = view.value("byteOffset", size_t{0}) + base;
      doc_["bufferViews"].push_back(std::move(view));
    }
    for (json accessor : part.value("accessors", json::array())) {
      shift(accessor, "bufferView", views);
      doc_["accessors"].push_back(std::move(accessor));
    }
    for (json image : part.value("images", json::array())) {
      shift(image, "bufferView", views);
      doc_["images"].push_back(std::move(image));
    }
    for (json sampler : part.value("samplers", json::array())) {
      doc_["samplers"].push_back(std::move(sampler));
    }
    for (json texture : part.value("textures", json::array())) {
      shift(texture, "sampler", samplers);
      shift(texture, "source", images);
      doc_["textures"].push_back(std::move(texture));
    }
    for (json material : part.value("materials", json::array())) {
      if (material.contains("pbrMetallicRoughness")) {
        json& pbr = material["pbrMetallicRoughness"];
        for (const char* key : {"baseColorTexture", "metallicRoughnessTexture"}) {
          if (pbr.contains(key)) shift(pbr[key], "index", textures);
        }
      }
      for (const char* key : {"normalTexture", "occlusionTexture", "emissiveTexture"}) {
        if (material.contains(key)) shift(material[key], "index", textures);
      }
      doc_["materials"].push_back(std::move(material));
    }
    for (json mesh : part.value("meshes", json::array())) {
      for (json& primitive : mesh["primitives"]) {
        for (auto& [attribute, index] : primitive["attributes"].items()) {
          index = index.get<size_t>() + accessors;
        }
        shift(primitive, "indices", accessors);
        shift(primitive, "material", materials);
      }
      doc_["meshes"].push_back(std::move(mesh));
    }
    for (const char* key : {"extensionsUsed", "extensionsRequired"}) {
      for (const auto& extension : part.value(key, json::array())) {
        if (!doc_.contains(key)) doc_[key] = json::array();
        if (std::find(doc_[key].begin(), doc_[key].end(), extension) == doc_[key].end()) {
          doc_[key].push_back(extension);
        }
      }
    }
    if (static_cast<int>(doc_["meshes"].size()) == first_mesh) {
      ThrowInputError("{}: GLB without a mesh", name);
    }
    return first_mesh;
  }

 public:
  // An accessor over floats appended to the binary chunk (animation keys).
  int AddFloats(const std::vector<float>& values, const char* type, bool with_bounds) {
    while (bin_.size() % 4) bin_.push_back('\0');
    const size_t offset = bin_.size();
    bin_.append(reinterpret_cast<const char*>(values.data()),
                values.size() * sizeof(float));
    doc_["bufferViews"].push_back({{"buffer", 0},
                                   {"byteOffset", offset},
                                   {"byteLength", values.size() * sizeof(float)}});
    const int components = std::strcmp(type, "VEC3") == 0 ? 3 : 1;
    json accessor = {{"bufferView", doc_["bufferViews"].size() - 1},
                     {"componentType", 5126},
                     {"count", values.size() / components},
                     {"type", type}};
    if (with_bounds) {  // glTF requires min/max on animation inputs
      accessor["min"] = {*std::min_element(values.begin(), values.end())};
      accessor["max"] = {*std::max_element(values.begin(), values.end())};
    }
    doc_["accessors"].push_back(std::move(accessor));
    return static_cast<int>(doc_["accessors"].size()) - 1;
  }

  json& animations() { return doc_["animations"]; }

  std::string Finish(int root) {
    doc_["asset"] = {{"version", "2.0"}, {"generator", "studio4d compose"}};
    doc_["scene"] = 0;
    doc_["scenes"] = json::array({{{"nodes", {root}}}});
    while (bin_.size() % 4) bin_.push_back('\0');
    doc_["buffers"] = json::array({{{"byteLength", bin_.size()}}});
    for (const char* key :
         {"images", "samplers", "textures", "materials", "animations"}) {
      if (doc_[key].empty()) doc_.erase(key);  // empty arrays are not allowed
    }
    std::string text = doc_.dump();
    while (text.size() % 4) text.push_back(' ');
    std::string out;
    AppendU32(&out, 0x46546C67u);
    AppendU32(&out, 2);
    AppendU32(&out, static_cast<uint32_t>(12 + 8 + text.size() + 8 + bin_.size()));
    AppendU32(&out, static_cast<uint32_t>(text.size()));
    AppendU32(&out, 0x4E4F534Au);
    out += text;
    AppendU32(&out, static_cast<uint32_t>(bin_.size()));
    AppendU32(&out, 0x004E4942u);
    out += bin_;
    return out;
  }

 private:
  json doc_;
  std::string bin_;
};

json MatrixOf(const Eigen::Affine3d& transform) {
  json m = json::array();
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) m.push_back(transform.matrix()(r, c));  // column-major
  }
  return m;
}

// A square floor at z = 0 around the origin, light grey.
std::string FloorGlb(double radius) {
  mesh::Mesh floor;
  const float r = static_cast<float>(radius);
  floor.positions = {{-r, -r, 0}, {r, -r, 0}, {r, r, 0}, {-r, r, 0}};
  floor.triangles = {{0, 1, 2}, {0, 2, 3}};
  floor.normals.assign(4, Eigen::Vector3f::UnitZ());
  floor.colors.assign(4, Eigen::Vector3f(0.55f, 0.54f, 0.5f));
  mesh::GlbWriteOptions options;
  options.y_up = false;  // the scene's root node turns the whole scene
  options.name = "floor";
  return mesh::EncodeGlb(floor, options);
}

}  // namespace

void ComposeOptions::Check() const {
  if (scene_path.empty())
    ThrowInputError("the scene file is missing: compose SCENE.json");
  if (out_path.extension() != ".glb") {
    ThrowInputError("--out {}: compose writes a .glb", out_path.string());
  }
  if (frame < 0) ThrowInputError("--frame must be >= 0, got {}", frame);
}

ComposeReport Compose(const ComposeOptions& options) {
  options.Check();
  const Scene scene = ReadScene(options.scene_path);
  GlbAssembler glb;
  ComposeReport report;
  report.instances = static_cast<int>(scene.instances.size());
  // Each (sequence, frame) mesh is copied once, however many nodes show it.
  std::map<std::pair<int, int>, int> mesh_of;
  auto frame_mesh = [&](int sequence, int frame) {
    const auto key = std::make_pair(sequence, frame);
    if (const auto it = mesh_of.find(key); it != mesh_of.end()) return it->second;
    const fs::path& file = scene.sequences[sequence].files[frame];
    const int index = glb.AddMeshesOf(core::ReadTextFile(file), file.string());
    mesh_of.emplace(key, index);
    ++report.meshes;
    return index;
  };
  // The instances at scene time t, as one node whose children are placed.
  auto moment = [&](double t, const std::string& name) {
    json children = json::array();
    for (const Instance& instance : scene.instances) {
      const int mesh = frame_mesh(instance.sequence, FrameAt(scene, instance, t));
      children.push_back(glb.AddNode({{"name", instance.name},
                                      {"mesh", mesh},
                                      {"matrix", MatrixOf(instance.transform)}}));
    }
    return glb.AddNode({{"name", name}, {"children", children}});
  };

  json root_children = json::array();
  if (scene.floor) {
    root_children.push_back(
        glb.AddNode({{"name", "floor"},
                     {"mesh", glb.AddMeshesOf(FloorGlb(scene.floor_radius), "floor")}}));
  }
  if (!options.animated) {
    root_children.push_back(moment(options.frame / kSceneFps, "scene"));
    report.steps = 1;
  } else {
    const int steps =
        std::max(1, static_cast<int>(std::lround(scene.duration * kSceneFps)));
    json channels = json::array(), samplers = json::array();
    for (int s = 0; s < steps; ++s) {
      char name[32];
      std::snprintf(name, sizeof(name), "step_%06d", s);
      const int node = moment(s / kSceneFps, name);
      root_children.push_back(node);
      // Shown (scale 1) from its time to the next step's, hidden (scale 0)
      // otherwise; STEP interpolation holds each key until the next.
      std::vector<float> times, scales;
      auto key = [&](double t, float scale) {
        times.push_back(static_cast<float>(t));
        scales.insert(scales.end(), {scale, scale, scale});
      };
      if (s > 0) key(0, 0);
      key(s / kSceneFps, 1);
      key((s + 1) / kSceneFps, 0);
      if (s > 0) glb.node(node)["scale"] = {0, 0, 0};
      samplers.push_back({{"input", glb.AddFloats(times, "SCALAR", true)},
                          {"output", glb.AddFloats(scales, "VEC3", false)},
                          {"interpolation", "STEP"}});
      channels.push_back(
          {{"sampler", s}, {"target", {{"node", node}, {"path", "scale"}}}});
    }
    glb.animations().push_back(
        {{"name", "scene"}, {"channels", channels}, {"samplers", samplers}});
    report.steps = steps;
  }
  // Studio Z up -> glTF Y up for the whole scene, as the frame GLBs do it.
  const int root = glb.AddNode({{"name", "studio4d scene"},
                                {"rotation", {-std::sqrt(0.5), 0.0, 0.0, std::sqrt(0.5)}},
                                {"children", root_children}});
  const std::string bytes = glb.Finish(root);
  core::WriteFileAtomic(options.out_path, bytes);
  report.bytes = bytes.size();
  return report;
}

}  // namespace studio4d::view
