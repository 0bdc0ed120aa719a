// GLB writer (own code, nlohmann JSON) and glTF reader (tinygltf).
//
// tinygltf: Debian's libtinygltf ships the implementation compiled into
// libtinygltf.so, linked against libstb for PNG/JPEG decoding, so this file
// includes the declarations only (no TINYGLTF_IMPLEMENTATION).
#include "studio4d/mesh/gltf.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <string_view>
#include <vector>

#include <tiny_gltf.h>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "studio4d/core/error.h"
#include "studio4d/core/file_io.h"
#include "studio4d/mesh/file_bytes.h"

namespace studio4d::mesh {

namespace fs = std::filesystem;
using nlohmann::json;

static_assert(std::endian::native == std::endian::little,
              "GLB is little-endian; the writer copies native values");

void GlbWriteOptions::Check() const {
  S4D_CHECK(png_compression >= 0 && png_compression <= 9,
            "GlbWriteOptions::png_compression must be in [0, 9], got {}",
            png_compression);
  S4D_CHECK(jpeg_quality >= 1 && jpeg_quality <= 100,
            "GlbWriteOptions::jpeg_quality must be in [1, 100], got {}", jpeg_quality);
}

namespace {

// glTF enums.
constexpr int kByte = 5120;
constexpr int kUnsignedByte = 5121;
constexpr int kShort = 5122;
constexpr int kUnsignedShort = 5123;
constexpr int kUnsignedInt = 5125;
constexpr int kFloat = 5126;
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;
constexpr int kModeTriangles = 4;
constexpr uint32_t kGlbMagic = 0x46546C67;   // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr uint32_t kChunkBin = 0x004E4942;   // "BIN\0"

float SrgbToLinear(float c) {
  c = std::clamp(c, 0.0f, 1.0f);
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

float LinearToSrgb(float c) {
  c = std::clamp(c, 0.0f, 1.0f);
  return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
}

// The vertices glTF gets: one per distinct (mesh vertex, corner UV) pair, so
// that every vertex has a single UV.
struct SplitVertices {
  std::vector<int> source;           // mesh vertex of each output vertex
  std::vector<Eigen::Vector2f> uvs;  // empty without UVs
  std::vector<uint32_t> indices;     // 3 per triangle
};

SplitVertices SplitByUv(const Mesh& mesh, bool with_uvs) {
  SplitVertices out;
  out.indices.resize(3 * mesh.triangles.size());
  if (!with_uvs) {
    out.source.resize(mesh.positions.size());
    for (int v = 0; v < mesh.num_vertices(); ++v) out.source[v] = v;
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
      for (int k = 0; k < 3; ++k) out.indices[3 * t + k] = mesh.triangles[t][k];
    }
    return out;
  }
  // Copies of a vertex chain through `next` (most vertices have one or two,
  // so a linear walk beats hashing). first[v] = -1: not yet used. Vertices no
  // triangle uses are dropped: without a corner they have no UV.
  std::vector<int> first(mesh.positions.size(), -1);
  std::vector<int> next;
  out.source.reserve(mesh.positions.size() + mesh.positions.size() / 8);
  out.uvs.reserve(out.source.capacity());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.triangles[t][k];
      const Eigen::Vector2f& uv = mesh.corner_uvs[3 * t + k];
      int copy = first[v], last = -1;
      while (copy >= 0 && out.uvs[copy] != uv) {
        last = copy;
        copy = next[copy];
      }
      if (copy < 0) {
        copy = static_cast<int>(out.source.size());
        (last < 0 ? first[v] : next[last]) = copy;
        out.source.push_back(v);
        out.uvs.push_back(uv);
        next.push_back(-1);
      }
      out.indices[3 * t + k] = static_cast<uint32_t>(copy);
    }
  }
  return out;
}

// Builds the binary chunk and the bufferViews/accessors describing it.
class BufferBuilder {
 public:
  // Appends `bytes` as a new bufferView (4-byte aligned) and returns its index.
  int AddView(const void* bytes, size_t size, int target, int byte_stride = 0) {
    Pad();
    json view = {{"buffer", 0}, {"byteOffset", data_.size()}, {"byteLength", size}};
    if (target) view["target"] = target;
    if (byte_stride) view["byteStride"] = byte_stride;
    views_.push_back(view);
    data_.append(static_cast<const char*>(bytes), size);
    return static_cast<int>(views_.size()) - 1;
  }
  int AddAccessor(int view, int component_type, bool normalized, size_t count,
                  const char* type) {
    json accessor = {{"bufferView", view},
                     {"componentType", component_type},
                     {"count", count},
                     {"type", type}};
    if (normalized) accessor["normalized"] = true;
    accessors_.push_back(accessor);
    return static_cast<int>(accessors_.size()) - 1;
  }
  json& accessor(int i) { return accessors_[i]; }
  void Reserve(size_t bytes) { data_.reserve(bytes); }
  void Pad() { data_.resize((data_.size() + 3) & ~size_t{3}, '\0'); }

  std::string& data() { return data_; }
  json& views() { return views_; }
  json& accessors() { return accessors_; }

 private:
  std::string data_;
  json views_ = json::array();
  json accessors_ = json::array();
};

template <typename T>
void AppendValue(std::string* out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out->append(bytes, sizeof(T));
}

}  // namespace

std::string EncodeGlb(const Mesh& mesh, const GlbWriteOptions& options) {
  options.Check();
  mesh.Check();
  const bool with_uvs = options.write_texture && !mesh.corner_uvs.empty();
  const bool with_texture = with_uvs && !mesh.texture.empty();
  const bool with_normals = options.write_normals && mesh.has_normals();
  const bool with_colors = options.write_colors && mesh.has_colors();

  json gltf;
  gltf["asset"] = {{"version", "2.0"}, {"generator", "studio4d"}};
  gltf["scene"] = 0;
  json node = {{"name", options.name}};
  // -90 degrees about x takes studio Z-up to glTF's Y-up (x, y, z -> x, z, -y).
  if (options.y_up) node["rotation"] = {-std::sqrt(0.5), 0.0, 0.0, std::sqrt(0.5)};
  BufferBuilder buffer;

  // glTF forbids empty accessors: a mesh without triangles becomes a scene
  // with a bare node, which readers load as "nothing to show".
  if (!mesh.triangles.empty()) {
    const SplitVertices split = SplitByUv(mesh, with_uvs);
    const size_t n = split.source.size();
    json attributes;
    // Room for every vertex view (at their unquantized size) and the indices
    // up front: grown by doubling, the chunk was copied over and over
    // (BM_EncodeGlb: 5-6 ms against 3 at 50k vertices). An atlas's image may
    // still grow it once.
    buffer.Reserve(
        n * (12 + (with_normals ? 12 : 0) + (with_colors ? 12 : 0) + (with_uvs ? 8 : 0)) +
        split.indices.size() * (n < 65535 ? 2 : 4) + 16);

    std::vector<float> floats;
    floats.reserve(3 * n);
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
    Eigen::Vector3f hi = -lo;
    for (int v : split.source) {
      const Eigen::Vector3f& p = mesh.positions[v];
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      floats.insert(floats.end(), {p.x(), p.y(), p.z()});
    }
    int accessor =
        buffer.AddAccessor(buffer.AddView(floats.data(), floats.size() * 4, kArrayBuffer),
                           kFloat, false, n, "VEC3");
    buffer.accessor(accessor)["min"] = {lo.x(), lo.y(), lo.z()};
    buffer.accessor(accessor)["max"] = {hi.x(), hi.y(), hi.z()};
    attributes["POSITION"] = accessor;

    if (with_normals) {
      if (options.quantize) {
        // Elements of vertex attributes must start on 4-byte boundaries, so
        // the three bytes get a stride of four.
        std::vector<int8_t> bytes(4 * n, 0);
        for (size_t i = 0; i < n; ++i) {
          const Eigen::Vector3f& nrm = mesh.normals[split.source[i]];
          for (int k = 0; k < 3; ++k) {
            bytes[4 * i + k] = static_cast<int8_t>(
                std::lround(std::clamp(nrm[k], -1.0f, 1.0f) * 127.0f));
          }
        }
        attributes["NORMAL"] = buffer.AddAccessor(
            buffer.AddView(bytes.data(), bytes.size(), kArrayBuffer, 4), kByte, true, n,
            "VEC3");
      } else {
        floats.clear();
        for (int v : split.source) {
          const Eigen::Vector3f& nrm = mesh.normals[v];
          floats.insert(floats.end(), {nrm.x(), nrm.y(), nrm.z()});
        }
        attributes["NORMAL"] = buffer.AddAccessor(
            buffer.AddView(floats.data(), floats.size() * 4, kArrayBuffer), kFloat, false,
            n, "VEC3");
      }
    }

    if (with_colors) {
      auto linear = [&](int v, int k) {
        const float c = std::clamp(mesh.colors[v][k], 0.0f, 1.0f);
        return options.colors_are_srgb ? SrgbToLinear(c) : c;
      };
      if (options.quantize) {
        std::vector<uint8_t> bytes(4 * n, 0);
        for (size_t i = 0; i < n; ++i) {
          for (int k = 0; k < 3; ++k) {
            bytes[4 * i + k] =
                static_cast<uint8_t>(std::lround(linear(split.source[i], k) * 255.0f));
          }
        }
        attributes["COLOR_0"] = buffer.AddAccessor(
            buffer.AddView(bytes.data(), bytes.size(), kArrayBuffer, 4), kUnsignedByte,
            true, n, "VEC3");
      } else {
        floats.clear();
        for (int v : split.source) {
          floats.insert(floats.end(), {linear(v, 0), linear(v, 1), linear(v, 2)});
        }
        attributes["COLOR_0"] = buffer.AddAccessor(
            buffer.AddView(floats.data(), floats.size() * 4, kArrayBuffer), kFloat, false,
            n, "VEC3");
      }
    }

    if (with_uvs) {
      if (options.quantize) {
        std::vector<uint16_t> shorts(2 * n);
        for (size_t i = 0; i < n; ++i) {
          for (int k = 0; k < 2; ++k) {
            const float c = split.uvs[i][k];
            if (!(c >= 0.0f && c <= 1.0f)) {
              ThrowInputError(
                  "GLB: UV {} of a vertex is outside [0, 1]; quantized UVs cannot hold "
                  "it "
                  "(write with quantize off)",
                  c);
            }
            shorts[2 * i + k] = static_cast<uint16_t>(std::lround(c * 65535.0f));
          }
        }
        attributes["TEXCOORD_0"] = buffer.AddAccessor(
            buffer.AddView(shorts.data(), shorts.size() * 2, kArrayBuffer),
            kUnsignedShort, true, n, "VEC2");
      } else {
        floats.clear();
        for (const Eigen::Vector2f& uv : split.uvs)
          floats.insert(floats.end(), {uv.x(), uv.y()});
        attributes["TEXCOORD_0"] = buffer.AddAccessor(
            buffer.AddView(floats.data(), floats.size() * 4, kArrayBuffer), kFloat, false,
            n, "VEC2");
      }
    }

    // The smallest index type that holds every vertex (half the bytes below
    // 65536 vertices; 65535 itself is reserved as primitive restart).
    int indices;
    if (n < 65535) {
      std::vector<uint16_t> shorts(split.indices.begin(), split.indices.end());
      indices = buffer.AddAccessor(
          buffer.AddView(shorts.data(), shorts.size() * 2, kElementArrayBuffer),
          kUnsignedShort, false, shorts.size(), "SCALAR");
    } else {
      indices = buffer.AddAccessor(
          buffer.AddView(split.indices.data(), split.indices.size() * 4,
                         kElementArrayBuffer),
          kUnsignedInt, false, split.indices.size(), "SCALAR");
    }

    json pbr = {{"baseColorFactor", {1.0, 1.0, 1.0, 1.0}},
                {"metallicFactor", 0.0},
                {"roughnessFactor", 1.0}};
    if (with_texture) {
      const bool jpeg = options.texture_codec == GlbWriteOptions::TextureCodec::kJpeg;
      std::vector<uchar> encoded;
      const bool ok =
          jpeg ? cv::imencode(".jpg", mesh.texture, encoded,
                              {cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality})
               : cv::imencode(".png", mesh.texture, encoded,
                              {cv::IMWRITE_PNG_COMPRESSION, options.png_compression});
      if (!ok) {
        throw Error(fmt::format("GLB: OpenCV could not encode the texture as {}",
                                jpeg ? "JPEG" : "PNG"));
      }
      const int view = buffer.AddView(encoded.data(), encoded.size(), 0);
      gltf["images"] = json::array(
          {json{{"bufferView", view}, {"mimeType", jpeg ? "image/jpeg" : "image/png"}}});
      // Clamp: a texture atlas has no meaningful wrap-around.
      gltf["samplers"] = json::array({json{
          {"magFilter", 9729}, {"minFilter", 9987}, {"wrapS", 33071}, {"wrapT", 33071}}});
      gltf["textures"] = json::array({json{{"sampler", 0}, {"source", 0}}});
      pbr["baseColorTexture"] = {{"index", 0}, {"texCoord", 0}};
    }
    json material = {{"name", options.name}, {"pbrMetallicRoughness", pbr}};
    if (options.double_sided) material["doubleSided"] = true;
    gltf["materials"] = json::array({material});
    const json primitive = {{"attributes", attributes},
                            {"indices", indices},
                            {"material", 0},
                            {"mode", kModeTriangles}};
    gltf["meshes"] = json::array(
        {json{{"name", options.name}, {"primitives", json::array({primitive})}}});
    node["mesh"] = 0;
    buffer.Pad();
    gltf["buffers"] = json::array({json{{"byteLength", buffer.data().size()}}});
    gltf["bufferViews"] = buffer.views();
    gltf["accessors"] = buffer.accessors();
    if (options.quantize && with_normals) {
      gltf["extensionsUsed"] = json::array({"KHR_mesh_quantization"});
      gltf["extensionsRequired"] = json::array({"KHR_mesh_quantization"});
    }
  }
  gltf["nodes"] = json::array({node});
  gltf["scenes"] = json::array({json{{"nodes", json::array({0})}}});

  std::string json_chunk = gltf.dump();
  json_chunk.resize((json_chunk.size() + 3) & ~size_t{3}, ' ');
  const std::string& bin = buffer.data();
  const size_t total = 12 + 8 + json_chunk.size() + (bin.empty() ? 0 : 8 + bin.size());
  if (total > std::numeric_limits<uint32_t>::max()) {
    ThrowInputError("GLB: the mesh needs {} bytes, more than GLB's 4 GiB limit", total);
  }
  std::string glb;
  glb.reserve(total);
  AppendValue<uint32_t>(&glb, kGlbMagic);
  AppendValue<uint32_t>(&glb, 2);
  AppendValue<uint32_t>(&glb, static_cast<uint32_t>(total));
  AppendValue<uint32_t>(&glb, static_cast<uint32_t>(json_chunk.size()));
  AppendValue<uint32_t>(&glb, kChunkJson);
  glb += json_chunk;
  if (!bin.empty()) {
    AppendValue<uint32_t>(&glb, static_cast<uint32_t>(bin.size()));
    AppendValue<uint32_t>(&glb, kChunkBin);
    glb += bin;
  }
  return glb;
}

void WriteGlb(const fs::path& path, const Mesh& mesh, const GlbWriteOptions& options) {
  std::string glb;
  try {
    glb = EncodeGlb(mesh, options);
  } catch (const InputError& e) {
    ThrowInputError("{}: {}", path.string(), e.what());
  }
  core::WriteFileAtomic(path, glb);
}

// ---------------------------------------------------------------------------
// Reader.

namespace {

std::string OneLine(std::string text) {
  std::replace(text.begin(), text.end(), '\n', ' ');
  std::replace(text.begin(), text.end(), '\r', ' ');
  while (!text.empty() && text.back() == ' ') text.pop_back();
  return text;
}

class GltfMeshReader {
 public:
  GltfMeshReader(const fs::path& path, const tinygltf::Model& model,
                 const GltfReadOptions& options)
      : file_(path.string()), model_(model), options_(options) {}

  Mesh Read() {
    // +90 degrees about x: glTF's Y-up world into studio Z-up.
    Eigen::Affine3d root = Eigen::Affine3d::Identity();
    if (options_.to_z_up) root.linear() << 1, 0, 0, 0, 0, -1, 0, 1, 0;
    if (!model_.scenes.empty()) {
      const int scene = model_.defaultScene >= 0 ? model_.defaultScene : 0;
      if (scene >= static_cast<int>(model_.scenes.size()))
        Fail("default scene out of range");
      for (int node : model_.scenes[scene].nodes) VisitNode(node, root, 0);
    } else {
      for (size_t m = 0; m < model_.meshes.size(); ++m) {
        AddMesh(static_cast<int>(m), root);
      }
    }
    if (!all_normals_) mesh_.normals.clear();
    if (!all_colors_) mesh_.colors.clear();
    if (!all_uvs_) {
      mesh_.corner_uvs.clear();
      mesh_.texture.release();
    }
    if (mesh_.corner_uvs.empty()) mesh_.texture.release();
    return std::move(mesh_);
  }

 private:
  [[noreturn]] void Fail(const std::string& why) const {
    ThrowInputError("{}: glTF {}", file_, why);
  }

  void VisitNode(int index, const Eigen::Affine3d& parent, int depth) {
    if (index < 0 || index >= static_cast<int>(model_.nodes.size())) {
      Fail(fmt::format("node index {} out of range", index));
    }
    // A valid glTF is a forest; deeper nesting than this means a cycle.
    if (depth > 256) Fail("node hierarchy too deep (a cycle?)");
    const tinygltf::Node& node = model_.nodes[index];
    Eigen::Affine3d local = Eigen::Affine3d::Identity();
    if (node.matrix.size() == 16) {
      Eigen::Matrix4d m;
      for (int i = 0; i < 16; ++i) m(i % 4, i / 4) = node.matrix[i];  // column-major
      local.matrix() = m;
    } else {
      if (node.translation.size() == 3) {
        local.translate(Eigen::Vector3d(node.translation[0], node.translation[1],
                                        node.translation[2]));
      }
      if (node.rotation.size() == 4) {
        // glTF stores x, y, z, w; Eigen's constructor takes w first.
        local.rotate(Eigen::Quaterniond(node.rotation[3], node.rotation[0],
                                        node.rotation[1], node.rotation[2])
                         .normalized());
      }
      if (node.scale.size() == 3) {
        local.scale(Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]));
      }
    }
    const Eigen::Affine3d world = parent * local;
    if (node.mesh >= 0) AddMesh(node.mesh, world);
    for (int child : node.children) VisitNode(child, world, depth + 1);
  }

  // Accessor `index` as `count` x `components` floats (normalized integers
  // scaled to [0, 1] or [-1, 1]).
  std::vector<float> ReadFloats(int index, int components, const char* what) const {
    const tinygltf::Accessor& a = Accessor(index, what);
    const int n = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
    // COLOR_0 may be RGBA; the alpha is dropped.
    if (n != components && !(components == 3 && n == 4)) {
      Fail(
          fmt::format("{} accessor has {} components, expected {}", what, n, components));
    }
    const Located at = Locate(a, what);
    std::vector<float> out(a.count * components);
    ForEachComponent(a, at, what, [&](size_t element, int k, double value) {
      if (k < components) out[element * components + k] = static_cast<float>(value);
    });
    return out;
  }

  std::vector<uint32_t> ReadIndices(int index) const {
    const tinygltf::Accessor& a = Accessor(index, "indices");
    if (a.type != TINYGLTF_TYPE_SCALAR ||
        (a.componentType != kUnsignedByte && a.componentType != kUnsignedShort &&
         a.componentType != kUnsignedInt)) {
      Fail("indices accessor must be unsigned integer scalars");
    }
    const Located at = Locate(a, "indices");
    std::vector<uint32_t> out(a.count);
    ForEachComponent(
        a, at, "indices",
        [&](size_t element, int, double value) {
          out[element] = static_cast<uint32_t>(value);
        },
        /*raw_integers=*/true);
    return out;
  }

  const tinygltf::Accessor& Accessor(int index, const char* what) const {
    if (index < 0 || index >= static_cast<int>(model_.accessors.size())) {
      Fail(fmt::format("{} accessor index {} out of range", what, index));
    }
    const tinygltf::Accessor& a = model_.accessors[index];
    if (a.sparse.isSparse)
      Fail(fmt::format("{} accessor is sparse, which is unsupported", what));
    return a;
  }

  // Where accessor `a`'s elements lie, after checking that they lie inside
  // its bufferView and buffer (so that no count is taken on trust).
  struct Located {
    const unsigned char* base = nullptr;
    size_t stride = 0;
    int components = 0;
    int size = 0;
  };
  Located Locate(const tinygltf::Accessor& a, const char* what) const {
    Located at;
    at.components = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
    at.size = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
    if (at.components <= 0 || at.size <= 0) {
      Fail(fmt::format("{} accessor has a bad type", what));
    }
    if (a.count == 0) return at;
    // Without a bufferView an accessor is all zeros, which only makes sense
    // as the base of a sparse accessor.
    if (a.bufferView < 0) Fail(fmt::format("{} accessor has no bufferView", what));
    if (a.bufferView >= static_cast<int>(model_.bufferViews.size())) {
      Fail(fmt::format("{} accessor's bufferView out of range", what));
    }
    const tinygltf::BufferView& view = model_.bufferViews[a.bufferView];
    if (view.buffer < 0 || view.buffer >= static_cast<int>(model_.buffers.size())) {
      Fail(fmt::format("{} bufferView's buffer out of range", what));
    }
    const std::vector<unsigned char>& data = model_.buffers[view.buffer].data;
    const size_t element_size = static_cast<size_t>(at.components) * at.size;
    at.stride = view.byteStride ? view.byteStride : element_size;
    // In that order, no product below can overflow.
    const bool fits =
        view.byteOffset <= data.size() &&
        view.byteLength <= data.size() - view.byteOffset &&
        a.byteOffset <= view.byteLength && a.count <= view.byteLength &&
        at.stride <= view.byteLength &&
        at.stride * (a.count - 1) + element_size <= view.byteLength - a.byteOffset;
    if (!fits) {
      Fail(fmt::format("{} accessor reaches past the end of its buffer (file truncated?)",
                       what));
    }
    at.base = data.data() + view.byteOffset + a.byteOffset;
    return at;
  }

  // Calls f(element, component, value) for every component of accessor `a`,
  // located by Locate.
  template <typename F>
  void ForEachComponent(const tinygltf::Accessor& a, const Located& at, const char* what,
                        F&& f, bool raw_integers = false) const {
    const unsigned char* base = at.base;
    const size_t stride = at.stride;
    const int components = at.components;
    const int size = at.size;
    const bool normalized = a.normalized && !raw_integers;
    for (size_t e = 0; e < a.count; ++e) {
      const unsigned char* p = base + e * stride;
      for (int k = 0; k < components; ++k, p += size) {
        double v = 0;
        switch (a.componentType) {
          case kFloat: {
            float x;
            std::memcpy(&x, p, 4);
            v = x;
            break;
          }
          case kByte: {
            const auto x = static_cast<int8_t>(*p);
            v = normalized ? std::max(x / 127.0, -1.0) : x;
            break;
          }
          case kUnsignedByte:
            v = normalized ? *p / 255.0 : *p;
            break;
          case kShort: {
            int16_t x;
            std::memcpy(&x, p, 2);
            v = normalized ? std::max(x / 32767.0, -1.0) : x;
            break;
          }
          case kUnsignedShort: {
            uint16_t x;
            std::memcpy(&x, p, 2);
            v = normalized ? x / 65535.0 : x;
            break;
          }
          case kUnsignedInt: {
            uint32_t x;
            std::memcpy(&x, p, 4);
            v = x;
            break;
          }
          default:
            Fail(fmt::format("{} accessor has unsupported component type {}", what,
                             a.componentType));
        }
        f(e, k, v);
      }
    }
  }

  void AddMesh(int index, const Eigen::Affine3d& world) {
    if (index < 0 || index >= static_cast<int>(model_.meshes.size())) {
      Fail(fmt::format("mesh index {} out of range", index));
    }
    for (const tinygltf::Primitive& primitive : model_.meshes[index].primitives) {
      AddPrimitive(primitive, world);
    }
  }

  void AddPrimitive(const tinygltf::Primitive& primitive, Eigen::Affine3d world) {
    // Our own files rotate to Y-up and back; the product is the identity up
    // to round-off in the quaternion, which snapping restores exactly so that
    // positions and normals read back bit for bit.
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 4; ++j) {
        double& x = world.matrix()(i, j);
        const double r = std::round(x);
        if (std::abs(r) <= 1 && std::abs(x - r) < 1e-12) x = r;
      }
    }
    if (primitive.mode != -1 && primitive.mode != kModeTriangles) {
      Fail(fmt::format("primitive mode {} is unsupported (only triangles, mode 4)",
                       primitive.mode));
    }
    auto attribute = [&](const std::string& name) {
      const auto it = primitive.attributes.find(name);
      return it == primitive.attributes.end() ? -1 : it->second;
    };
    const int position_accessor = attribute("POSITION");
    if (position_accessor < 0) Fail("primitive without POSITION");
    const std::vector<float> positions = ReadFloats(position_accessor, 3, "POSITION");
    const size_t n = positions.size() / 3;
    const int offset = mesh_.num_vertices();
    if (n + offset > static_cast<size_t>(std::numeric_limits<int>::max())) {
      Fail("too many vertices");
    }

    const Eigen::Matrix3d linear = world.linear();
    const Eigen::Matrix3d normal_matrix = linear.inverse().transpose();
    // Untransformed normals are kept bit for bit (renormalising would not).
    const bool identity = linear.isIdentity(0);
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d p(positions[3 * i], positions[3 * i + 1],
                              positions[3 * i + 2]);
      mesh_.positions.push_back((world * p).cast<float>());
    }

    const int normal_accessor = attribute("NORMAL");
    all_normals_ = all_normals_ && normal_accessor >= 0;
    if (all_normals_) {
      const std::vector<float> normals = ReadFloats(normal_accessor, 3, "NORMAL");
      if (normals.size() != 3 * n) Fail("NORMAL and POSITION counts differ");
      for (size_t i = 0; i < n; ++i) {
        if (identity) {
          mesh_.normals.emplace_back(normals[3 * i], normals[3 * i + 1],
                                     normals[3 * i + 2]);
          continue;
        }
        const Eigen::Vector3d nrm =
            normal_matrix *
            Eigen::Vector3d(normals[3 * i], normals[3 * i + 1], normals[3 * i + 2]);
        mesh_.normals.push_back(nrm.normalized().cast<float>());
      }
    }

    const int color_accessor = attribute("COLOR_0");
    all_colors_ = all_colors_ && color_accessor >= 0;
    if (all_colors_) {
      const std::vector<float> colors = ReadFloats(color_accessor, 3, "COLOR_0");
      if (colors.size() != 3 * n) Fail("COLOR_0 and POSITION counts differ");
      for (size_t i = 0; i < n; ++i) {
        Eigen::Vector3f c(colors[3 * i], colors[3 * i + 1], colors[3 * i + 2]);
        if (options_.colors_to_srgb) {
          for (int k = 0; k < 3; ++k) c[k] = LinearToSrgb(c[k]);
        }
        mesh_.colors.push_back(c);
      }
    }

    std::vector<uint32_t> indices;
    if (primitive.indices >= 0) {
      indices = ReadIndices(primitive.indices);
    } else {
      indices.resize(n);
      for (size_t i = 0; i < n; ++i) indices[i] = static_cast<uint32_t>(i);
    }
    if (indices.size() % 3 != 0) {
      Fail(fmt::format("a triangle primitive has {} indices, not a multiple of 3",
                       indices.size()));
    }
    for (size_t i = 0; i < indices.size(); ++i) {
      if (indices[i] >= n) {
        Fail(
            fmt::format("index {} is vertex {}, out of range [0, {})", i, indices[i], n));
      }
    }
    // A mirroring transform turns counter-clockwise into clockwise.
    const bool flip = linear.determinant() < 0;
    const size_t first_triangle = mesh_.triangles.size();
    for (size_t t = 0; t + 2 < indices.size(); t += 3) {
      Eigen::Vector3i tri(static_cast<int>(indices[t]) + offset,
                          static_cast<int>(indices[t + 1]) + offset,
                          static_cast<int>(indices[t + 2]) + offset);
      if (flip) std::swap(tri[1], tri[2]);
      mesh_.triangles.push_back(tri);
    }

    // UVs: the set the base colour texture names (TEXCOORD_0 without one).
    int tex_coord = 0;
    const tinygltf::Image* image = nullptr;
    if (primitive.material >= 0 &&
        primitive.material < static_cast<int>(model_.materials.size())) {
      const tinygltf::TextureInfo& info =
          model_.materials[primitive.material].pbrMetallicRoughness.baseColorTexture;
      if (info.index >= 0) {
        if (info.index >= static_cast<int>(model_.textures.size())) {
          Fail("baseColorTexture index out of range");
        }
        const int source = model_.textures[info.index].source;
        if (source < 0 || source >= static_cast<int>(model_.images.size())) {
          Fail("texture source out of range");
        }
        image = &model_.images[source];
        tex_coord = info.texCoord;
      }
    }
    const int uv_accessor = attribute("TEXCOORD_" + std::to_string(tex_coord));
    all_uvs_ = all_uvs_ && uv_accessor >= 0;
    if (all_uvs_) {
      const std::vector<float> uvs = ReadFloats(uv_accessor, 2, "TEXCOORD");
      if (uvs.size() != 2 * n) Fail("TEXCOORD and POSITION counts differ");
      for (size_t t = first_triangle; t < mesh_.triangles.size(); ++t) {
        for (int k = 0; k < 3; ++k) {
          const int v = mesh_.triangles[t][k] - offset;
          mesh_.corner_uvs.emplace_back(uvs[2 * v], uvs[2 * v + 1]);
        }
      }
    }
    if (image) SetTexture(*image);
  }

  void SetTexture(const tinygltf::Image& image) {
    if (image.image.empty() || image.width <= 0 || image.height <= 0) {
      Fail("texture image could not be decoded");
    }
    if (image.bits != 8 || (image.component != 3 && image.component != 4)) {
      Fail(fmt::format(
          "texture has {} channels of {} bits; only 8-bit RGB(A) is supported",
          image.component, image.bits));
    }
    if (static_cast<size_t>(image.width) * image.height * image.component !=
        image.image.size()) {
      Fail("texture pixel data has the wrong size");
    }
    const cv::Mat rgb(image.height, image.width, CV_8UC(image.component),
                      const_cast<unsigned char*>(image.image.data()));
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, image.component == 4 ? cv::COLOR_RGBA2BGR : cv::COLOR_RGB2BGR);
    if (!mesh_.texture.empty() && (mesh_.texture.size() != bgr.size() ||
                                   cv::norm(mesh_.texture, bgr, cv::NORM_INF) != 0)) {
      Fail("primitives use different textures; a studio4d mesh holds one");
    }
    mesh_.texture = bgr;
  }

  std::string file_;
  const tinygltf::Model& model_;
  GltfReadOptions options_;
  Mesh mesh_;
  bool all_normals_ = true;
  bool all_colors_ = true;
  bool all_uvs_ = true;
};

}  // namespace

Mesh ReadGltf(const fs::path& path, const GltfReadOptions& options) {
  options.Check();
  const std::string file = path.string();
  const std::string data = internal::ReadFileBytes(path);
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string error, warning;
  const std::string base_dir = path.parent_path().string();
  bool ok;
  if (data.size() >= 4 && std::memcmp(data.data(), "glTF", 4) == 0) {
    // tinygltf trusts the chunk lengths in the header; check them first so a
    // truncated file reads as one.
    if (data.size() < 20)
      ThrowInputError("{}: GLB truncated: {} bytes", file, data.size());
    uint32_t total, json_length;
    std::memcpy(&total, data.data() + 8, 4);
    std::memcpy(&json_length, data.data() + 12, 4);
    if (total > data.size() || 20 + static_cast<size_t>(json_length) > data.size()) {
      ThrowInputError("{}: GLB truncated: header says {} bytes, file has {}", file, total,
                      data.size());
    }
    ok = loader.LoadBinaryFromMemory(&model, &error, &warning,
                                     reinterpret_cast<const unsigned char*>(data.data()),
                                     static_cast<unsigned int>(data.size()), base_dir);
  } else {
    const size_t start = data.find_first_not_of(" \t\r\n");
    if (start == std::string::npos || data[start] != '{') {
      ThrowInputError("{}: neither a GLB (no 'glTF' magic) nor a glTF JSON file", file);
    }
    ok = loader.LoadASCIIFromString(&model, &error, &warning, data.data(),
                                    static_cast<unsigned int>(data.size()), base_dir);
  }
  if (!ok) ThrowInputError("{}: invalid glTF: {}", file, OneLine(error));
  Mesh mesh = GltfMeshReader(path, model, options).Read();
  mesh.Check();
  return mesh;
}

}  // namespace studio4d::mesh
