// OBJ + MTL writer and reader.
#include "studio4d/mesh/obj.h"

#include <algorithm>
#include <charconv>
#include <cstring>
#include <iterator>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/mesh/file_bytes.h"

namespace studio4d::mesh {

namespace fs = std::filesystem;

namespace {

constexpr std::string_view kMaterialName = "studio4d_texture";

uint64_t UvKey(const Eigen::Vector2f& uv) {
  uint32_t a, b;
  std::memcpy(&a, &uv.x(), 4);
  std::memcpy(&b, &uv.y(), 4);
  return (static_cast<uint64_t>(a) << 32) | b;
}

}  // namespace

void WriteObj(const fs::path& path, const Mesh& mesh, const ObjWriteOptions& options) {
  options.Check();
  mesh.Check();
  const bool normals = options.write_normals && mesh.has_normals();
  const bool colors = options.write_colors && mesh.has_colors();
  const bool uvs = options.write_texture && !mesh.corner_uvs.empty();
  const bool textured = uvs && !mesh.texture.empty();
  const std::string stem = path.stem().string();

  // One vt per distinct UV, numbered in order of first use.
  std::vector<int> corner_vt;
  std::vector<Eigen::Vector2f> vts;
  if (uvs) {
    std::unordered_map<uint64_t, int> index_of;
    corner_vt.resize(mesh.corner_uvs.size());
    for (size_t c = 0; c < mesh.corner_uvs.size(); ++c) {
      const auto [it, inserted] =
          index_of.emplace(UvKey(mesh.corner_uvs[c]), static_cast<int>(vts.size()));
      if (inserted) vts.push_back(mesh.corner_uvs[c]);
      corner_vt[c] = it->second;
    }
  }

  std::string out;
  out.reserve(40 * mesh.positions.size() * (normals ? 2 : 1) +
              30 * mesh.triangles.size());
  auto it = std::back_inserter(out);
  fmt::format_to(it, "# studio4d obj v={} vt={} vn={} f={}\n", mesh.positions.size(),
                 vts.size(), normals ? mesh.normals.size() : 0, mesh.triangles.size());
  if (textured) fmt::format_to(it, "mtllib {}.mtl\nusemtl {}\n", stem, kMaterialName);
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    const Eigen::Vector3f& p = mesh.positions[v];
    if (colors) {
      const Eigen::Vector3f& c = mesh.colors[v];
      fmt::format_to(it, "v {} {} {} {} {} {}\n", p.x(), p.y(), p.z(), c.x(), c.y(),
                     c.z());
    } else {
      fmt::format_to(it, "v {} {} {}\n", p.x(), p.y(), p.z());
    }
  }
  if (normals) {
    for (const Eigen::Vector3f& n : mesh.normals) {
      fmt::format_to(it, "vn {} {} {}\n", n.x(), n.y(), n.z());
    }
  }
  for (const Eigen::Vector2f& uv : vts)
    fmt::format_to(it, "vt {} {}\n", uv.x(), 1.0f - uv.y());
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.triangles[t][k] + 1;
      if (uvs && normals) {
        fmt::format_to(it, " {}/{}/{}", v, corner_vt[3 * t + k] + 1, v);
      } else if (uvs) {
        fmt::format_to(it, " {}/{}", v, corner_vt[3 * t + k] + 1);
      } else if (normals) {
        fmt::format_to(it, " {}//{}", v, v);
      } else {
        fmt::format_to(it, " {}", v);
      }
    }
    out += '\n';
  }

  // The OBJ last: once it exists, what it names exists too.
  if (textured) {
    const fs::path folder = path.parent_path();
    core::WriteImage(folder / (stem + ".png"), mesh.texture);
    core::WriteFileAtomic(
        folder / (stem + ".mtl"),
        fmt::format("# studio4d\nnewmtl {}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\n"
                    "d 1\nillum 1\nmap_Kd {}.png\n",
                    kMaterialName, stem));
  }
  core::WriteFileAtomic(path, out);
}

namespace {

// Calls f(line_number, line) for every line, without the end-of-line bytes.
template <typename F>
void ForEachLine(std::string_view text, F&& f) {
  size_t pos = 0;
  int number = 0;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    std::string_view line = text.substr(pos, eol - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    f(++number, line);
    pos = eol + 1;
  }
}

struct Corner {
  int v = -1, vt = -1, vn = -1;  // 0-based; -1: absent
};

class ObjParser {
 public:
  explicit ObjParser(const fs::path& path) : path_(path), file_(path.string()) {}

  Mesh Parse() {
    const std::string text = internal::ReadFileBytes(path_);
    if (text.find('\0') != std::string::npos) {
      ThrowInputError("{}: not an OBJ file (it holds binary data)", file_);
    }
    ForEachLine(text,
                [&](int number, std::string_view line) { ParseLine(number, line); });
    CheckCounts();
    return Build();
  }

 private:
  template <typename... Args>
  [[noreturn]] void Fail(fmt::format_string<Args...> format, Args&&... args) const {
    ThrowInputError("{}:{}: {}", file_, line_number_,
                    fmt::format(format, std::forward<Args>(args)...));
  }

  float Number(std::string_view word) const {
    float value = 0;
    const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
    if (ec != std::errc() || end != word.data() + word.size()) {
      Fail("'{}' is not a number", word.substr(0, 32));
    }
    return value;
  }

  // An OBJ index (1-based, or negative counting back from the end) to 0-based.
  int Index(std::string_view word, size_t count, const char* what) const {
    int value = 0;
    const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
    if (ec != std::errc() || end != word.data() + word.size()) {
      Fail("'{}' is not a {} index", word.substr(0, 32), what);
    }
    const int64_t resolved = value < 0 ? static_cast<int64_t>(count) + value : value - 1;
    if (value == 0 || resolved < 0 || resolved >= static_cast<int64_t>(count)) {
      Fail("{} index {} out of range (there are {} so far)", what, value, count);
    }
    return static_cast<int>(resolved);
  }

  void ParseLine(int number, std::string_view line) {
    line_number_ = number;
    const size_t hash = line.find('#');
    if (number == 1 && line.starts_with("# studio4d obj ")) ParseCounts(line);
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    const std::vector<std::string_view> w = internal::SplitWords(line);
    if (w.empty()) return;
    const std::string_view key = w[0];
    if (key == "v") {
      if (w.size() != 4 && w.size() != 5 && w.size() != 7) {
        Fail("'v' needs x y z, x y z w or x y z r g b, got {} numbers (file truncated?)",
             w.size() - 1);
      }
      positions_.emplace_back(Number(w[1]), Number(w[2]), Number(w[3]));
      if (w.size() == 7) {
        colors_.emplace_back(Number(w[4]), Number(w[5]), Number(w[6]));
      } else {
        all_colored_ = false;
      }
    } else if (key == "vt") {
      if (w.size() < 2 || w.size() > 4) Fail("'vt' needs 1 to 3 numbers");
      // OBJ's v grows upwards; ours downwards from the image's top.
      uvs_.emplace_back(Number(w[1]), w.size() > 2 ? 1.0f - Number(w[2]) : 1.0f);
    } else if (key == "vn") {
      if (w.size() != 4) Fail("'vn' needs 3 numbers (file truncated?)");
      normals_.emplace_back(Number(w[1]), Number(w[2]), Number(w[3]));
    } else if (key == "f") {
      if (w.size() < 4) Fail("'f' needs at least 3 corners (file truncated?)");
      std::vector<Corner> polygon(w.size() - 1);
      for (size_t i = 1; i < w.size(); ++i) polygon[i - 1] = ParseCorner(w[i]);
      for (size_t k = 2; k < polygon.size(); ++k) {
        corners_.insert(corners_.end(), {polygon[0], polygon[k - 1], polygon[k]});
        triangle_material_.push_back(material_);
      }
      ++faces_;
    } else if (key == "mtllib") {
      for (size_t i = 1; i < w.size(); ++i) ParseMaterialLibrary(std::string(w[i]));
    } else if (key == "usemtl") {
      material_ = w.size() > 1 ? std::string(w[1]) : std::string();
    } else if (!IgnoredStatement(key)) {
      Fail("unknown statement '{}' (not an OBJ file?)", key.substr(0, 32));
    }
  }

  static bool IgnoredStatement(std::string_view key) {
    static const std::set<std::string_view> kIgnored = {
        "o",         "g",      "s",      "l",     "p",        "mg",       "vp",
        "cstype",    "deg",    "bmat",   "step",  "curv",     "curv2",    "surf",
        "parm",      "trim",   "hole",   "scrv",  "sp",       "end",      "con",
        "lod",       "usemap", "maplib", "bevel", "c_interp", "d_interp", "shadow_obj",
        "trace_obj", "ctech",  "stech",  "call",  "csh"};
    return kIgnored.contains(key);
  }

  Corner ParseCorner(std::string_view word) const {
    Corner corner;
    const size_t slash1 = word.find('/');
    corner.v = Index(word.substr(0, slash1), positions_.size(), "vertex");
    if (slash1 == std::string_view::npos) return corner;
    const std::string_view rest = word.substr(slash1 + 1);
    const size_t slash2 = rest.find('/');
    const std::string_view vt = rest.substr(0, slash2);
    if (!vt.empty()) corner.vt = Index(vt, uvs_.size(), "texture coordinate");
    if (slash2 != std::string_view::npos) {
      corner.vn = Index(rest.substr(slash2 + 1), normals_.size(), "normal");
    }
    return corner;
  }

  void ParseCounts(std::string_view line) {
    for (std::string_view word : internal::SplitWords(line.substr(15))) {
      const size_t eq = word.find('=');
      if (eq == std::string_view::npos) continue;
      size_t value = 0;
      const std::string_view digits = word.substr(eq + 1);
      if (std::from_chars(digits.data(), digits.data() + digits.size(), value).ec !=
          std::errc()) {
        continue;
      }
      expected_[std::string(word.substr(0, eq))] = value;
    }
  }

  // Files we wrote say how much they hold; anything less is a truncation.
  void CheckCounts() const {
    const std::map<std::string, size_t> found = {{"v", positions_.size()},
                                                 {"vt", uvs_.size()},
                                                 {"vn", normals_.size()},
                                                 {"f", faces_}};
    for (const auto& [key, count] : expected_) {
      const auto it = found.find(key);
      if (it != found.end() && it->second != count) {
        ThrowInputError("{}: OBJ truncated: its header promises {} '{}' lines, it has {}",
                        file_, count, key, it->second);
      }
    }
  }

  void ParseMaterialLibrary(const std::string& name) {
    const fs::path mtl = path_.parent_path() / name;
    std::string text;
    try {
      text = core::ReadTextFile(mtl);
    } catch (const InputError& e) {
      Fail("mtllib: {}", e.what());
    }
    std::string current;
    ForEachLine(text, [&](int, std::string_view line) {
      const std::vector<std::string_view> w = internal::SplitWords(line);
      if (w.size() >= 2 && w[0] == "newmtl") current = std::string(w[1]);
      // Options (-s, -o, ...) may precede the file name, which comes last.
      if (w.size() >= 2 && w[0] == "map_Kd") {
        textures_[current] = mtl.parent_path() / std::string(w.back());
      }
    });
  }

  Mesh Build() {
    Mesh mesh;
    const size_t num_corners = corners_.size();
    const bool with_uvs =
        num_corners > 0 && std::all_of(corners_.begin(), corners_.end(),
                                       [](const Corner& c) { return c.vt >= 0; });
    const bool with_normals =
        num_corners > 0 && std::all_of(corners_.begin(), corners_.end(),
                                       [](const Corner& c) { return c.vn >= 0; });
    const bool with_colors = all_colored_ && !colors_.empty();

    // One vertex per OBJ vertex when each uses a single normal (our own
    // files); otherwise one per distinct (vertex, normal) pair.
    std::vector<int> normal_of(positions_.size(), -1);
    bool consistent = true;
    if (with_normals) {
      for (const Corner& c : corners_) {
        if (normal_of[c.v] < 0) normal_of[c.v] = c.vn;
        consistent = consistent && normal_of[c.v] == c.vn;
      }
    }
    std::vector<int> vertex_of_corner(num_corners);
    if (!with_normals || consistent) {
      mesh.positions = positions_;
      if (with_colors) mesh.colors = colors_;
      if (with_normals) {
        mesh.normals.resize(positions_.size(), Eigen::Vector3f::Zero());
        for (size_t v = 0; v < positions_.size(); ++v) {
          if (normal_of[v] >= 0) mesh.normals[v] = normals_[normal_of[v]];
        }
      }
      for (size_t c = 0; c < num_corners; ++c) vertex_of_corner[c] = corners_[c].v;
    } else {
      std::map<std::pair<int, int>, int> index_of;
      for (size_t c = 0; c < num_corners; ++c) {
        const auto key = std::make_pair(corners_[c].v, corners_[c].vn);
        const auto [it, inserted] = index_of.emplace(key, mesh.num_vertices());
        if (inserted) {
          mesh.positions.push_back(positions_[key.first]);
          mesh.normals.push_back(normals_[key.second]);
          if (with_colors) mesh.colors.push_back(colors_[key.first]);
        }
        vertex_of_corner[c] = it->second;
      }
    }
    mesh.triangles.resize(num_corners / 3);
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
      mesh.triangles[t] =
          Eigen::Vector3i(vertex_of_corner[3 * t], vertex_of_corner[3 * t + 1],
                          vertex_of_corner[3 * t + 2]);
    }

    if (with_uvs) {
      std::optional<fs::path> texture;
      for (const std::string& material : triangle_material_) {
        const auto it = textures_.find(material);
        if (it == textures_.end()) continue;
        if (texture && *texture != it->second) {
          ThrowInputError(
              "{}: OBJ faces use two textures ({} and {}); a studio4d mesh holds one",
              file_, texture->string(), it->second.string());
        }
        texture = it->second;
      }
      if (texture) mesh.texture = core::ReadColorImage(*texture);
      mesh.corner_uvs.resize(num_corners);
      for (size_t c = 0; c < num_corners; ++c) mesh.corner_uvs[c] = uvs_[corners_[c].vt];
    }
    return mesh;
  }

  fs::path path_;
  std::string file_;
  int line_number_ = 0;
  std::vector<Eigen::Vector3f> positions_, colors_, normals_;
  std::vector<Eigen::Vector2f> uvs_;
  std::vector<Corner> corners_;
  std::vector<std::string> triangle_material_;
  size_t faces_ = 0;
  bool all_colored_ = true;
  std::string material_;
  std::map<std::string, fs::path> textures_;
  std::map<std::string, size_t> expected_;
};

}  // namespace

Mesh ReadObj(const fs::path& path) {
  Mesh mesh = ObjParser(path).Parse();
  mesh.Check();
  return mesh;
}

}  // namespace studio4d::mesh
