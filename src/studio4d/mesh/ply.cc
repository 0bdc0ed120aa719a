// PLY reader (ascii, binary little-endian) and binary writer.
#include "studio4d/mesh/ply.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/mesh/file_bytes.h"

namespace studio4d::mesh {

namespace fs = std::filesystem;

// The binary paths copy little-endian bytes straight into native values.
static_assert(std::endian::native == std::endian::little,
              "the PLY binary reader and writer assume a little-endian host");

void PlyWriteOptions::Check() const {
  S4D_CHECK(comment.find_first_of("\r\n") == std::string::npos,
            "PlyWriteOptions::comment must be one line");
}

namespace {

enum class Scalar { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

std::optional<Scalar> ParseScalar(std::string_view name) {
  if (name == "char" || name == "int8") return Scalar::kInt8;
  if (name == "uchar" || name == "uint8") return Scalar::kUInt8;
  if (name == "short" || name == "int16") return Scalar::kInt16;
  if (name == "ushort" || name == "uint16") return Scalar::kUInt16;
  if (name == "int" || name == "int32") return Scalar::kInt32;
  if (name == "uint" || name == "uint32") return Scalar::kUInt32;
  if (name == "float" || name == "float32") return Scalar::kFloat32;
  if (name == "double" || name == "float64") return Scalar::kFloat64;
  return std::nullopt;
}

size_t ScalarSize(Scalar s) {
  switch (s) {
    case Scalar::kInt8:
    case Scalar::kUInt8:
      return 1;
    case Scalar::kInt16:
    case Scalar::kUInt16:
      return 2;
    case Scalar::kInt32:
    case Scalar::kUInt32:
    case Scalar::kFloat32:
      return 4;
    case Scalar::kFloat64:
      return 8;
  }
  return 0;
}

bool IsFloat(Scalar s) { return s == Scalar::kFloat32 || s == Scalar::kFloat64; }

// What an integer colour channel of this type means by "full intensity".
double ColorScale(Scalar s) {
  switch (s) {
    case Scalar::kInt8:
      return 127.0;
    case Scalar::kUInt8:
      return 255.0;
    case Scalar::kInt16:
      return 32767.0;
    case Scalar::kUInt16:
      return 65535.0;
    case Scalar::kInt32:
      return 2147483647.0;
    case Scalar::kUInt32:
      return 4294967295.0;
    default:
      return 1.0;
  }
}

struct Property {
  std::string name;
  Scalar type = Scalar::kFloat32;
  bool is_list = false;
  Scalar count_type = Scalar::kUInt8;  // lists only
};

struct Element {
  std::string name;
  int64_t count = 0;
  std::vector<Property> properties;
};

enum class Format { kAscii, kBinaryLittleEndian };

struct Header {
  Format format = Format::kAscii;
  std::vector<Element> elements;
  size_t body_offset = 0;
  std::string texture_file;  // from "comment TextureFile <name>" (MeshLab)
};

Header ParseHeader(const fs::path& path, std::string_view data) {
  const std::string file = path.string();
  if (data.substr(0, 3) != "ply" ||
      (data.size() > 3 && data[3] != '\n' && data[3] != '\r')) {
    ThrowInputError("{}: not a PLY file (it must start with the line 'ply')", file);
  }
  Header header;
  bool have_format = false;
  size_t pos = 0;
  int line_number = 0;
  while (true) {
    const size_t eol = data.find('\n', pos);
    if (eol == std::string_view::npos) {
      ThrowInputError("{}: bad PLY header: no 'end_header' line (file truncated?)", file);
    }
    std::string_view line = data.substr(pos, eol - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = eol + 1;
    ++line_number;
    const std::vector<std::string_view> words = internal::SplitWords(line);
    if (line_number == 1 || words.empty()) continue;  // "ply", blank lines
    const std::string_view keyword = words[0];
    auto bad = [&](std::string_view why) {
      ThrowInputError("{}: bad PLY header at line {} '{}': {}", file, line_number, line,
                      why);
    };
    if (keyword == "end_header") {
      header.body_offset = pos;
      break;
    } else if (keyword == "comment" || keyword == "obj_info") {
      if (words.size() >= 3 && words[0] == "comment" && words[1] == "TextureFile") {
        // The name may hold spaces: everything after the keyword.
        const size_t at = line.find("TextureFile") + 11;
        const size_t start = line.find_first_not_of(" \t", at);
        header.texture_file = std::string(line.substr(start));
      }
      continue;
    } else if (keyword == "format") {
      if (words.size() != 3) bad("expected 'format <type> 1.0'");
      if (words[1] == "ascii") {
        header.format = Format::kAscii;
      } else if (words[1] == "binary_little_endian") {
        header.format = Format::kBinaryLittleEndian;
      } else if (words[1] == "binary_big_endian") {
        ThrowInputError(
            "{}: unsupported PLY format binary_big_endian; convert it to "
            "binary_little_endian or ascii (e.g. with MeshLab)",
            file);
      } else {
        bad("unknown format");
      }
      have_format = true;
    } else if (keyword == "element") {
      if (words.size() != 3) bad("expected 'element <name> <count>'");
      Element element;
      element.name = std::string(words[1]);
      const auto [end, ec] = std::from_chars(
          words[2].data(), words[2].data() + words[2].size(), element.count);
      if (ec != std::errc() || end != words[2].data() + words[2].size() ||
          element.count < 0) {
        bad("the element count is not a non-negative integer");
      }
      header.elements.push_back(std::move(element));
    } else if (keyword == "property") {
      if (header.elements.empty()) bad("property before any element");
      Property property;
      if (words.size() == 5 && words[1] == "list") {
        const auto count_type = ParseScalar(words[2]);
        const auto item_type = ParseScalar(words[3]);
        if (!count_type || !item_type) bad("unknown type");
        if (IsFloat(*count_type)) bad("a list count must have an integer type");
        property.is_list = true;
        property.count_type = *count_type;
        property.type = *item_type;
        property.name = std::string(words[4]);
      } else if (words.size() == 3) {
        const auto type = ParseScalar(words[1]);
        if (!type) bad("unknown type");
        property.type = *type;
        property.name = std::string(words[2]);
      } else {
        bad("expected 'property <type> <name>' or 'property list <type> <type> <name>'");
      }
      header.elements.back().properties.push_back(std::move(property));
    } else {
      bad("unknown keyword");
    }
  }
  if (!have_format) ThrowInputError("{}: bad PLY header: no 'format' line", file);
  return header;
}

// Reads scalars from a binary little-endian body; Read returns false at the end.
class BinarySource {
 public:
  BinarySource(std::string_view data, size_t offset) : data_(data), pos_(offset) {}

  bool Read(Scalar type, double* value) {
    const size_t size = ScalarSize(type);
    if (data_.size() - pos_ < size) return false;
    const char* p = data_.data() + pos_;
    pos_ += size;
    switch (type) {
      case Scalar::kInt8:
        *value = Load<int8_t>(p);
        break;
      case Scalar::kUInt8:
        *value = Load<uint8_t>(p);
        break;
      case Scalar::kInt16:
        *value = Load<int16_t>(p);
        break;
      case Scalar::kUInt16:
        *value = Load<uint16_t>(p);
        break;
      case Scalar::kInt32:
        *value = Load<int32_t>(p);
        break;
      case Scalar::kUInt32:
        *value = Load<uint32_t>(p);
        break;
      case Scalar::kFloat32:
        *value = Load<float>(p);
        break;
      case Scalar::kFloat64:
        *value = Load<double>(p);
        break;
    }
    return true;
  }
  std::string Problem() const { return "ends early (file truncated?)"; }

 private:
  template <typename T>
  static double Load(const char* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return static_cast<double>(v);
  }

  std::string_view data_;
  size_t pos_;
};

// Reads whitespace-separated numbers from an ascii body.
class AsciiSource {
 public:
  AsciiSource(std::string_view data, size_t offset) : data_(data), pos_(offset) {}

  bool Read(Scalar type, double* value) {
    while (pos_ < data_.size() && IsSpace(data_[pos_])) ++pos_;
    if (pos_ == data_.size()) {
      bad_token_.clear();
      return false;
    }
    const char* begin = data_.data() + pos_;
    const char* end = data_.data() + data_.size();
    const char* token_end = begin;
    while (token_end < end && !IsSpace(*token_end)) ++token_end;
    pos_ = static_cast<size_t>(token_end - data_.data());
    const char* parsed_end;
    if (IsFloat(type)) {
      auto r = std::from_chars(begin, token_end, *value);
      parsed_end = r.ec == std::errc() ? r.ptr : nullptr;
    } else {
      int64_t i = 0;
      auto r = std::from_chars(begin, token_end, i);
      parsed_end = r.ec == std::errc() ? r.ptr : nullptr;
      *value = static_cast<double>(i);
    }
    if (parsed_end != token_end) {
      bad_token_ = std::string(begin, std::min<size_t>(token_end - begin, 32));
      return false;
    }
    return true;
  }
  std::string Problem() const {
    return bad_token_.empty() ? "ends early (file truncated?)"
                              : "has '" + bad_token_ + "' where a number belongs";
  }

 private:
  static bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

  std::string_view data_;
  size_t pos_;
  std::string bad_token_;
};

// Column of a vertex property in the fixed-size per-vertex value array.
struct VertexLayout {
  int x = -1, y = -1, z = -1;
  int nx = -1, ny = -1, nz = -1;
  int red = -1, green = -1, blue = -1;
  double color_scale[3] = {1, 1, 1};
};

// Rejects element counts the body cannot hold before anything is allocated
// for them: a damaged count must read as a truncated file, not as an
// attempt to allocate gigabytes.
void CheckCountsFit(const fs::path& path, const Header& header, size_t body_size) {
  double needed = 0;
  for (const Element& element : header.elements) {
    double per_element = 0;
    for (const Property& p : element.properties) {
      // Binary: the scalar, or a list's count; ascii: a digit and a space.
      per_element += header.format == Format::kAscii ? 2.0
                     : p.is_list                     ? ScalarSize(p.count_type)
                                                     : ScalarSize(p.type);
    }
    needed += per_element * static_cast<double>(element.count);
  }
  // The last ascii value needs no separator.
  if (header.format == Format::kAscii && needed > 0) needed -= 1;
  if (needed > static_cast<double>(body_size)) {
    ThrowInputError(
        "{}: PLY truncated: the header's element counts need at least {} bytes, the body "
        "has {}",
        path.string(), needed, body_size);
  }
}

template <typename Source>
Mesh ReadBody(const fs::path& path, const Header& header, Source source) {
  const std::string file = path.string();
  Mesh mesh;
  bool have_vertices = false;
  std::vector<double> values;
  for (const Element& element : header.elements) {
    auto fail = [&](int64_t index) {
      ThrowInputError("{}: PLY body {} in element '{}' {} of {}", file, source.Problem(),
                      element.name, index, element.count);
    };
    auto read = [&](Scalar type, double* value, int64_t index) {
      if (!source.Read(type, value)) fail(index);
    };
    // Reads one list: the count, then the items into `items` (or drops them).
    auto read_list = [&](const Property& p, int64_t index, std::vector<double>* items) {
      double count = 0;
      read(p.count_type, &count, index);
      if (count < 0) {
        ThrowInputError("{}: PLY element '{}' {} has a list of negative length {}", file,
                        element.name, index, count);
      }
      if (items) items->resize(static_cast<size_t>(count));
      double item = 0;
      for (int64_t k = 0; k < static_cast<int64_t>(count); ++k) {
        read(p.type, &item, index);
        if (items) (*items)[k] = item;
      }
    };

    if (element.name == "vertex") {
      if (have_vertices)
        ThrowInputError("{}: PLY header has two 'vertex' elements", file);
      have_vertices = true;
      VertexLayout layout;
      const int num_properties = static_cast<int>(element.properties.size());
      for (int i = 0; i < num_properties; ++i) {
        const Property& p = element.properties[i];
        if (p.is_list) continue;
        int* slot = nullptr;
        if (p.name == "x") slot = &layout.x;
        if (p.name == "y") slot = &layout.y;
        if (p.name == "z") slot = &layout.z;
        if (p.name == "nx") slot = &layout.nx;
        if (p.name == "ny") slot = &layout.ny;
        if (p.name == "nz") slot = &layout.nz;
        if (p.name == "red" || p.name == "r") slot = &layout.red;
        if (p.name == "green" || p.name == "g") slot = &layout.green;
        if (p.name == "blue" || p.name == "b") slot = &layout.blue;
        if (slot) *slot = i;
        const int channel = p.name == "red" || p.name == "r"     ? 0
                            : p.name == "green" || p.name == "g" ? 1
                            : p.name == "blue" || p.name == "b"  ? 2
                                                                 : -1;
        if (channel >= 0) layout.color_scale[channel] = 1.0 / ColorScale(p.type);
      }
      if (layout.x < 0 || layout.y < 0 || layout.z < 0) {
        ThrowInputError("{}: bad PLY header: the vertex element lacks x, y or z", file);
      }
      const bool has_normals = layout.nx >= 0 && layout.ny >= 0 && layout.nz >= 0;
      const bool has_colors = layout.red >= 0 && layout.green >= 0 && layout.blue >= 0;
      if (element.count > std::numeric_limits<int>::max()) {
        ThrowInputError("{}: PLY has {} vertices, more than studio4d supports", file,
                        element.count);
      }
      mesh.positions.resize(element.count);
      if (has_normals) mesh.normals.resize(element.count);
      if (has_colors) mesh.colors.resize(element.count);
      values.resize(num_properties);
      for (int64_t v = 0; v < element.count; ++v) {
        for (int i = 0; i < num_properties; ++i) {
          const Property& p = element.properties[i];
          if (p.is_list) {
            read_list(p, v, nullptr);
          } else {
            read(p.type, &values[i], v);
          }
        }
        mesh.positions[v] =
            Eigen::Vector3d(values[layout.x], values[layout.y], values[layout.z])
                .cast<float>();
        if (has_normals) {
          mesh.normals[v] =
              Eigen::Vector3d(values[layout.nx], values[layout.ny], values[layout.nz])
                  .cast<float>();
        }
        if (has_colors) {
          mesh.colors[v] = Eigen::Vector3d(values[layout.red] * layout.color_scale[0],
                                           values[layout.green] * layout.color_scale[1],
                                           values[layout.blue] * layout.color_scale[2])
                               .cast<float>();
        }
      }
    } else if (element.name == "face") {
      if (!have_vertices) {
        ThrowInputError(
            "{}: bad PLY header: the face element comes before the vertex element", file);
      }
      int indices_property = -1, texcoord_property = -1;
      for (size_t i = 0; i < element.properties.size(); ++i) {
        const Property& p = element.properties[i];
        if (p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index")) {
          indices_property = static_cast<int>(i);
        }
        if (p.is_list && p.name == "texcoord" && IsFloat(p.type)) {
          texcoord_property = static_cast<int>(i);
        }
      }
      if (indices_property < 0) {
        ThrowInputError("{}: bad PLY header: the face element has no vertex_indices list",
                        file);
      }
      if (IsFloat(element.properties[indices_property].type)) {
        ThrowInputError("{}: bad PLY header: vertex_indices must have an integer type",
                        file);
      }
      const double num_vertices = static_cast<double>(mesh.positions.size());
      mesh.triangles.reserve(mesh.triangles.size() + element.count);
      std::vector<double> polygon, texcoords;
      for (int64_t f = 0; f < element.count; ++f) {
        for (size_t i = 0; i < element.properties.size(); ++i) {
          const Property& p = element.properties[i];
          if (static_cast<int>(i) == indices_property) {
            read_list(p, f, &polygon);
          } else if (static_cast<int>(i) == texcoord_property) {
            read_list(p, f, &texcoords);
          } else if (p.is_list) {
            read_list(p, f, nullptr);
          } else {
            double ignored = 0;
            read(p.type, &ignored, f);
          }
        }
        for (double index : polygon) {
          if (index < 0 || index >= num_vertices) {
            ThrowInputError("{}: PLY face {} has vertex index {} out of range [0, {})",
                            file, f, index, mesh.positions.size());
          }
        }
        // A fan from the first corner: exact for the convex polygons PLY
        // writers produce; lines and points (fewer than 3 corners) carry no
        // surface and are dropped.
        if (texcoord_property >= 0 && polygon.size() >= 3 &&
            texcoords.size() != 2 * polygon.size()) {
          ThrowInputError("{}: PLY face {} has {} texcoord values for {} corners", file,
                          f, texcoords.size(), polygon.size());
        }
        for (size_t k = 2; k < polygon.size(); ++k) {
          mesh.triangles.emplace_back(static_cast<int>(polygon[0]),
                                      static_cast<int>(polygon[k - 1]),
                                      static_cast<int>(polygon[k]));
          if (texcoord_property < 0) continue;
          // MeshLab's v grows upwards (OpenGL); ours downwards.
          for (size_t c : {size_t{0}, k - 1, k}) {
            mesh.corner_uvs.emplace_back(static_cast<float>(texcoords[2 * c]),
                                         static_cast<float>(1.0 - texcoords[2 * c + 1]));
          }
        }
      }
    } else {
      for (int64_t e = 0; e < element.count; ++e) {
        for (const Property& p : element.properties) {
          if (p.is_list) {
            read_list(p, e, nullptr);
          } else {
            double ignored = 0;
            read(p.type, &ignored, e);
          }
        }
      }
    }
  }
  if (!have_vertices) ThrowInputError("{}: bad PLY header: no vertex element", file);
  return mesh;
}

template <typename T>
void Append(std::string* out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out->append(bytes, sizeof(T));
}

uint8_t ToByte(float c) {
  return static_cast<uint8_t>(std::lround(std::clamp(c, 0.0f, 1.0f) * 255.0f));
}

}  // namespace

void WritePly(const fs::path& path, const Mesh& mesh, const PlyWriteOptions& options) {
  options.Check();
  mesh.Check();
  const bool normals = options.write_normals && mesh.has_normals();
  const bool colors = options.write_colors && mesh.has_colors();
  const bool uvs = options.write_texture && !mesh.corner_uvs.empty();
  const bool textured = uvs && !mesh.texture.empty();
  const std::string texture_name = path.stem().string() + ".png";

  std::string header =
      "ply\nformat binary_little_endian 1.0\ncomment written by studio4d\n";
  if (!options.comment.empty()) header += "comment " + options.comment + "\n";
  if (textured) header += "comment TextureFile " + texture_name + "\n";
  header += "element vertex " + std::to_string(mesh.num_vertices()) + "\n";
  header += "property float x\nproperty float y\nproperty float z\n";
  if (normals) header += "property float nx\nproperty float ny\nproperty float nz\n";
  if (colors) header += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  header += "element face " + std::to_string(mesh.num_triangles()) + "\n";
  header += "property list uchar int vertex_indices\n";
  if (uvs) header += "property list uchar float texcoord\n";
  header += "end_header\n";

  const size_t vertex_size = 12 + (normals ? 12 : 0) + (colors ? 3 : 0);
  std::string data;
  data.reserve(header.size() + vertex_size * mesh.positions.size() +
               (13 + (uvs ? 25 : 0)) * mesh.triangles.size());
  data += header;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    for (int k = 0; k < 3; ++k) Append<float>(&data, mesh.positions[v][k]);
    if (normals) {
      for (int k = 0; k < 3; ++k) Append<float>(&data, mesh.normals[v][k]);
    }
    if (colors) {
      for (int k = 0; k < 3; ++k) Append<uint8_t>(&data, ToByte(mesh.colors[v][k]));
    }
  }
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    Append<uint8_t>(&data, 3);
    for (int k = 0; k < 3; ++k) Append<int32_t>(&data, mesh.triangles[t][k]);
    if (uvs) {
      Append<uint8_t>(&data, 6);
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2f& uv = mesh.corner_uvs[3 * t + k];
        Append<float>(&data, uv.x());
        Append<float>(&data, 1.0f - uv.y());
      }
    }
  }
  // The texture first: once the PLY exists, what it names exists too.
  if (textured) core::WriteImage(path.parent_path() / texture_name, mesh.texture);
  core::WriteFileAtomic(path, data);
}

Mesh ReadPly(const fs::path& path) {
  const std::string data = internal::ReadFileBytes(path);
  const Header header = ParseHeader(path, data);
  CheckCountsFit(path, header, data.size() - header.body_offset);
  Mesh mesh = header.format == Format::kAscii
                  ? ReadBody(path, header, AsciiSource(data, header.body_offset))
                  : ReadBody(path, header, BinarySource(data, header.body_offset));
  if (!header.texture_file.empty() && !mesh.corner_uvs.empty()) {
    try {
      mesh.texture = core::ReadColorImage(path.parent_path() / header.texture_file);
    } catch (const InputError& e) {
      ThrowInputError("{}: TextureFile: {}", path.string(), e.what());
    }
  }
  mesh.Check();
  return mesh;
}

}  // namespace studio4d::mesh
