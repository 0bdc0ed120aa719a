// Tests of the GLB writer and glTF reader. Every GLB written is also loaded
// with tinygltf directly and checked against the glTF 2.0 rules the writer
// promises (alignment, POSITION bounds), independently of ReadGltf.
#include "studio4d/mesh/gltf.h"

#include <cmath>
#include <cstring>
#include <random>
#include <set>
#include <tuple>

#include <gtest/gtest.h>
#include <tiny_gltf.h>
#include <nlohmann/json.hpp>

#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"
#include "studio4d/mesh/mesh_test_util.h"

namespace studio4d::mesh {
namespace {

using core::ExpectInputError;
using core::TempDir;
using nlohmann::json;
using testing::ExpectMeshesNear;
using testing::ExpectSameImage;
using testing::ExpectUvsNear;
using testing::MakeCube;
using testing::MakeUvSphere;

uint32_t U32(const std::string& bytes, size_t offset) {
  uint32_t v;
  std::memcpy(&v, bytes.data() + offset, 4);
  return v;
}

struct GlbParts {
  json gltf;
  std::string bin;
};

// Splits a GLB by hand, checking the container rules on the way.
GlbParts SplitGlb(const std::string& glb) {
  GlbParts parts;
  EXPECT_EQ(glb.substr(0, 4), "glTF");
  EXPECT_EQ(U32(glb, 4), 2u);
  EXPECT_EQ(U32(glb, 8), glb.size());
  const uint32_t json_length = U32(glb, 12);
  EXPECT_EQ(U32(glb, 16), 0x4E4F534Au);
  EXPECT_EQ(json_length % 4, 0u);
  parts.gltf = json::parse(glb.substr(20, json_length));
  const size_t bin_header = 20 + json_length;
  if (bin_header < glb.size()) {
    const uint32_t bin_length = U32(glb, bin_header);
    EXPECT_EQ(U32(glb, bin_header + 4), 0x004E4942u);
    EXPECT_EQ(bin_length % 4, 0u);
    EXPECT_EQ(bin_header + 8 + bin_length, glb.size());
    parts.bin = glb.substr(bin_header + 8, bin_length);
  }
  return parts;
}

std::string JoinGlb(const GlbParts& parts) {
  std::string json_chunk = parts.gltf.dump();
  json_chunk.resize((json_chunk.size() + 3) / 4 * 4, ' ');
  std::string glb;
  auto put = [&](uint32_t v) { glb.append(reinterpret_cast<const char*>(&v), 4); };
  put(0x46546C67);
  put(2);
  put(static_cast<uint32_t>(12 + 8 + json_chunk.size() + 8 + parts.bin.size()));
  put(static_cast<uint32_t>(json_chunk.size()));
  put(0x4E4F534A);
  glb += json_chunk;
  put(static_cast<uint32_t>(parts.bin.size()));
  put(0x004E4942);
  glb += parts.bin;
  return glb;
}

tinygltf::Model LoadWithTinygltf(const std::filesystem::path& path) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string error, warning;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&model, &error, &warning, path.string()))
      << error;
  EXPECT_EQ(warning, "");
  return model;
}

// Accessor data as floats straight from tinygltf's buffers (float accessors
// only, honouring byteStride).
std::vector<float> TinyFloats(const tinygltf::Model& model, int accessor_index) {
  const tinygltf::Accessor& a = model.accessors.at(accessor_index);
  EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  const tinygltf::BufferView& view = model.bufferViews.at(a.bufferView);
  const int n = tinygltf::GetNumComponentsInType(a.type);
  const size_t stride = a.ByteStride(view);
  std::vector<float> out;
  for (size_t e = 0; e < a.count; ++e) {
    const unsigned char* p = model.buffers[view.buffer].data.data() + view.byteOffset +
                             a.byteOffset + e * stride;
    for (int k = 0; k < n; ++k) {
      float v;
      std::memcpy(&v, p + 4 * k, 4);
      out.push_back(v);
    }
  }
  return out;
}

std::vector<uint32_t> TinyIndices(const tinygltf::Model& model, int accessor_index) {
  const tinygltf::Accessor& a = model.accessors.at(accessor_index);
  const tinygltf::BufferView& view = model.bufferViews.at(a.bufferView);
  const unsigned char* p =
      model.buffers[view.buffer].data.data() + view.byteOffset + a.byteOffset;
  std::vector<uint32_t> out(a.count);
  for (size_t i = 0; i < a.count; ++i) {
    if (a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
      uint16_t v;
      std::memcpy(&v, p + 2 * i, 2);
      out[i] = v;
    } else {
      EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
      std::memcpy(&out[i], p + 4 * i, 4);
    }
  }
  return out;
}

float SrgbToLinear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

// Checks the rules of glTF 2.0 the writer promises and compares what
// tinygltf sees with `mesh`: per-corner positions, normals, linear colours
// and UVs, and the texture pixels as decoded by stb (not OpenCV).
void CheckWithTinygltf(const std::filesystem::path& path, const Mesh& mesh) {
  const GlbParts parts = SplitGlb(core::ReadTextFile(path));
  for (const json& view : parts.gltf["bufferViews"]) {
    EXPECT_EQ(view.value("byteOffset", 0) % 4, 0) << view;
    if (view.contains("byteStride")) {
      EXPECT_EQ(view["byteStride"].get<int>() % 4, 0);
    }
  }
  const tinygltf::Model model = LoadWithTinygltf(path);
  ASSERT_EQ(model.meshes.size(), 1u);
  ASSERT_EQ(model.meshes[0].primitives.size(), 1u);
  const tinygltf::Primitive& primitive = model.meshes[0].primitives[0];
  EXPECT_EQ(primitive.mode, TINYGLTF_MODE_TRIANGLES);
  const tinygltf::Accessor& position =
      model.accessors.at(primitive.attributes.at("POSITION"));
  ASSERT_EQ(position.minValues.size(), 3u);
  ASSERT_EQ(position.maxValues.size(), 3u);
  const auto [lo, hi] = mesh.Bounds();
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(position.minValues[k], lo[k]);
    EXPECT_EQ(position.maxValues[k], hi[k]);
  }
  const std::vector<float> positions =
      TinyFloats(model, primitive.attributes.at("POSITION"));
  const std::vector<uint32_t> indices = TinyIndices(model, primitive.indices);
  ASSERT_EQ(indices.size(), 3 * mesh.triangles.size());
  const auto material = model.materials.at(primitive.material).pbrMetallicRoughness;
  EXPECT_EQ(material.metallicFactor, 0.0);
  EXPECT_EQ(material.roughnessFactor, 1.0);
  std::vector<float> normals, colors, uvs;
  if (mesh.has_normals()) normals = TinyFloats(model, primitive.attributes.at("NORMAL"));
  if (mesh.has_colors()) colors = TinyFloats(model, primitive.attributes.at("COLOR_0"));
  if (mesh.has_texture()) uvs = TinyFloats(model, primitive.attributes.at("TEXCOORD_0"));
  for (size_t c = 0; c < indices.size(); ++c) {
    const uint32_t g = indices[c];
    const int v = mesh.triangles[c / 3][c % 3];
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(positions.at(3 * g + k), mesh.positions[v][k]) << "corner " << c;
      if (!normals.empty()) {
        ASSERT_EQ(normals.at(3 * g + k), mesh.normals[v][k]);
      }
      if (!colors.empty()) {
        ASSERT_NEAR(colors.at(3 * g + k), SrgbToLinear(mesh.colors[v][k]), 1e-6);
      }
    }
    if (!uvs.empty()) {
      ASSERT_EQ(uvs.at(2 * g), mesh.corner_uvs[c].x());
      ASSERT_EQ(uvs.at(2 * g + 1), mesh.corner_uvs[c].y());
    }
  }
  if (mesh.has_texture()) {
    ASSERT_GE(material.baseColorTexture.index, 0);
    const tinygltf::Image& image =
        model.images.at(model.textures.at(material.baseColorTexture.index).source);
    EXPECT_EQ(image.mimeType, "image/png");
    ASSERT_EQ(image.width, mesh.texture.cols);
    ASSERT_EQ(image.height, mesh.texture.rows);
    int mismatches = 0;
    for (int y = 0; y < image.height; ++y) {
      for (int x = 0; x < image.width; ++x) {
        const cv::Vec3b bgr = mesh.texture.at<cv::Vec3b>(y, x);
        const unsigned char* rgb = &image.image[(y * image.width + x) * image.component];
        mismatches += rgb[0] != bgr[2] || rgb[1] != bgr[1] || rgb[2] != bgr[0];
      }
    }
    EXPECT_EQ(mismatches, 0);
  }
}

TEST(GltfTest, RoundTripsCube) {
  TempDir dir;
  const Mesh cube = MakeCube();
  const auto path = dir.path() / "cube.glb";
  WriteGlb(path, cube);
  CheckWithTinygltf(path, cube);
  const Mesh read = ReadGltf(path);
  ExpectMeshesNear(cube, read, 0, 0, 0);
  EXPECT_FALSE(read.has_texture());
}

TEST(GltfTest, RoundTripsColouredSphereThroughLinearColours) {
  TempDir dir;
  const Mesh sphere = MakeUvSphere(12, 24, /*colors=*/true);
  const auto path = dir.path() / "sphere.glb";
  WriteGlb(path, sphere);
  CheckWithTinygltf(path, sphere);
  ExpectMeshesNear(sphere, ReadGltf(path), 0, 0, 2e-6f);
}

TEST(GltfTest, TexturedSphereSplitsVerticesAtUvSeams) {
  TempDir dir;
  const Mesh sphere = MakeUvSphere(8, 16, /*colors=*/true, /*texture=*/true);
  const auto path = dir.path() / "textured.glb";
  WriteGlb(path, sphere);
  CheckWithTinygltf(path, sphere);

  std::set<std::tuple<int, float, float>> distinct;
  for (size_t c = 0; c < sphere.corner_uvs.size(); ++c) {
    distinct.emplace(sphere.triangles[c / 3][c % 3], sphere.corner_uvs[c].x(),
                     sphere.corner_uvs[c].y());
  }
  const Mesh read = ReadGltf(path);
  EXPECT_EQ(read.num_vertices(), static_cast<int>(distinct.size()));
  EXPECT_GT(read.num_vertices(), sphere.num_vertices());
  ASSERT_EQ(read.num_triangles(), sphere.num_triangles());
  for (int t = 0; t < sphere.num_triangles(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int a = sphere.triangles[t][k], b = read.triangles[t][k];
      ASSERT_EQ(read.positions[b], sphere.positions[a]);
      ASSERT_EQ(read.normals[b], sphere.normals[a]);
      ASSERT_LE((read.colors[b] - sphere.colors[a]).norm(), 3e-6f);
    }
  }
  ExpectUvsNear(sphere.corner_uvs, read.corner_uvs, 0);
  ExpectSameImage(sphere.texture, read.texture);
}

TEST(GltfTest, ReadsGltfJsonWithEmbeddedBuffers) {
  TempDir dir;
  const Mesh sphere = MakeUvSphere(8, 16, /*colors=*/true, /*texture=*/true);
  const auto glb = dir.path() / "s.glb";
  WriteGlb(glb, sphere);
  // tinygltf re-saves it as .gltf: JSON with base64 data URIs.
  const tinygltf::Model model = LoadWithTinygltf(glb);
  const auto gltf = dir.path() / "s.gltf";
  tinygltf::TinyGLTF saver;
  ASSERT_TRUE(saver.WriteGltfSceneToFile(&model, gltf.string(), /*embedImages=*/true,
                                         /*embedBuffers=*/true, /*prettyPrint=*/true,
                                         /*writeBinary=*/false));
  ASSERT_EQ(core::ReadTextFile(gltf).substr(0, 1), "{");
  const Mesh from_glb = ReadGltf(glb);
  const Mesh from_gltf = ReadGltf(gltf);
  ExpectMeshesNear(from_glb, from_gltf, 0, 0, 0);
  ExpectUvsNear(from_glb.corner_uvs, from_gltf.corner_uvs, 0);
  ExpectSameImage(from_glb.texture, from_gltf.texture);

  core::WriteFileAtomic(gltf, "{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [");
  ExpectInputError([&] { ReadGltf(gltf); }, gltf.string() + ": invalid glTF");
}

TEST(GltfTest, QuantizedAttributesStayWithinTheirStep) {
  TempDir dir;
  const Mesh sphere = MakeUvSphere(16, 32, /*colors=*/true, /*texture=*/true);
  GlbWriteOptions options;
  options.quantize = true;
  const auto path = dir.path() / "q.glb";
  WriteGlb(path, sphere, options);
  WriteGlb(dir.path() / "f.glb", sphere);
  EXPECT_LT(std::filesystem::file_size(path),
            std::filesystem::file_size(dir.path() / "f.glb"));
  const GlbParts parts = SplitGlb(core::ReadTextFile(path));
  EXPECT_EQ(parts.gltf["extensionsRequired"], json({"KHR_mesh_quantization"}));
  for (const json& view : parts.gltf["bufferViews"]) {
    EXPECT_EQ(view.value("byteOffset", 0) % 4, 0);
  }
  LoadWithTinygltf(path);

  const Mesh read = ReadGltf(path);
  ASSERT_EQ(read.num_triangles(), sphere.num_triangles());
  for (int t = 0; t < sphere.num_triangles(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int a = sphere.triangles[t][k], b = read.triangles[t][k];
      ASSERT_EQ(read.positions[b], sphere.positions[a]);
      // Half a step of int8 (1/127), then renormalised.
      ASSERT_LE((read.normals[b] - sphere.normals[a]).cwiseAbs().maxCoeff(), 0.01f);
      // Half a step of 8-bit linear, magnified up to 12.92x by the sRGB curve.
      ASSERT_LE((read.colors[b] - sphere.colors[a]).cwiseAbs().maxCoeff(),
                0.5f / 255 * 12.92f);
    }
  }
  ExpectUvsNear(sphere.corner_uvs, read.corner_uvs, 0.5f / 65535 + 1e-7f);
  ExpectSameImage(sphere.texture, read.texture);

  Mesh outside = sphere;
  outside.corner_uvs[5].x() = 1.5f;
  ExpectInputError([&] { WriteGlb(dir.path() / "bad.glb", outside, options); },
                   "outside [0, 1]");
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "bad.glb"));
}

TEST(GltfTest, LargeMeshUsesThirtyTwoBitIndices) {
  TempDir dir;
  const Mesh sphere = MakeUvSphere(200, 400);
  ASSERT_GT(sphere.num_vertices(), 65535);
  const auto path = dir.path() / "large.glb";
  WriteGlb(path, sphere);
  const tinygltf::Model model = LoadWithTinygltf(path);
  EXPECT_EQ(model.accessors.at(model.meshes[0].primitives[0].indices).componentType,
            TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
  ExpectMeshesNear(sphere, ReadGltf(path), 0, 0, 0);
}

TEST(GltfTest, EmptyMeshIsAValidEmptyScene) {
  TempDir dir;
  const auto path = dir.path() / "empty.glb";
  GlbWriteOptions options;
  options.name = "frame_000000";
  WriteGlb(path, Mesh(), options);
  const tinygltf::Model model = LoadWithTinygltf(path);
  EXPECT_TRUE(model.meshes.empty());
  ASSERT_EQ(model.nodes.size(), 1u);
  EXPECT_EQ(model.nodes[0].name, "frame_000000");
  const Mesh read = ReadGltf(path);
  EXPECT_EQ(read.num_vertices(), 0);
  EXPECT_EQ(read.num_triangles(), 0);
}

TEST(GltfTest, ReaderAppliesNodeTransformsAndMirroring) {
  TempDir dir;
  const Mesh cube = MakeCube();
  GlbParts parts = SplitGlb(EncodeGlb(cube));
  // Mirror x and move by (1, 2, 3): positions map, and the winding flips so
  // that triangles still face outwards.
  parts.gltf["nodes"][0].erase("rotation");
  parts.gltf["nodes"][0]["matrix"] = {-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 2, 3, 1};
  const auto path = dir.path() / "moved.glb";
  core::WriteFileAtomic(path, JoinGlb(parts));
  GltfReadOptions options;
  options.to_z_up = false;
  const Mesh read = ReadGltf(path, options);
  ASSERT_EQ(read.num_vertices(), cube.num_vertices());
  for (int v = 0; v < cube.num_vertices(); ++v) {
    const Eigen::Vector3f& p = cube.positions[v];
    EXPECT_EQ(read.positions[v], Eigen::Vector3f(1 - p.x(), p.y() + 2, p.z() + 3));
    EXPECT_NEAR(read.normals[v].x(), -cube.normals[v].x(), 1e-6);
  }
  for (int t = 0; t < cube.num_triangles(); ++t) {
    EXPECT_EQ(read.triangles[t],
              Eigen::Vector3i(cube.triangles[t][0], cube.triangles[t][2],
                              cube.triangles[t][1]));
  }
}

TEST(GltfTest, NodeRotatesStudioZUpToGltfYUp) {
  TempDir dir;
  const Mesh cube = MakeCube();
  const auto path = dir.path() / "cube.glb";
  WriteGlb(path, cube);
  const tinygltf::Model model = LoadWithTinygltf(path);
  ASSERT_EQ(model.nodes.size(), 1u);
  const std::vector<double>& q = model.nodes[0].rotation;  // x, y, z, w
  ASSERT_EQ(q.size(), 4u);
  // The studio's up (0, 0, 1) becomes glTF's up (0, 1, 0).
  const Eigen::Quaterniond rotation(q[3], q[0], q[1], q[2]);
  EXPECT_TRUE(
      (rotation * Eigen::Vector3d::UnitZ()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  // Read without undoing it: what a glTF viewer sees, standing on y.
  GltfReadOptions as_gltf;
  as_gltf.to_z_up = false;
  const Mesh seen = ReadGltf(path, as_gltf);
  for (int v = 0; v < cube.num_vertices(); ++v) {
    const Eigen::Vector3f& p = cube.positions[v];
    EXPECT_TRUE(
        seen.positions[v].isApprox(Eigen::Vector3f(p.x(), p.z(), -p.y()), 1e-6f) ||
        seen.positions[v].norm() < 1e-6f);
  }
  // Off: no rotation at all.
  GlbWriteOptions z_up;
  z_up.y_up = false;
  WriteGlb(path, cube, z_up);
  EXPECT_TRUE(LoadWithTinygltf(path).nodes[0].rotation.empty());
  ExpectMeshesNear(cube, ReadGltf(path, as_gltf), 0, 0, 0);
}

TEST(GltfTest, TruncatedAndGarbageFilesNameTheFile) {
  TempDir dir;
  const std::string full = EncodeGlb(MakeUvSphere(8, 16, true, true));
  const auto half = dir.path() / "half.glb";
  core::WriteFileAtomic(half, full.substr(0, full.size() / 2));
  ExpectInputError([&] { ReadGltf(half); }, half.string() + ": GLB truncated");

  const auto garbage = dir.path() / "garbage.glb";
  std::mt19937 rng(5);
  std::string bytes(4096, '\0');
  for (char& c : bytes) c = static_cast<char>(rng());
  core::WriteFileAtomic(garbage, bytes);
  ExpectInputError([&] { ReadGltf(garbage); }, garbage.string());
  // Garbage behind a valid-looking GLB header.
  bytes.replace(0, 4, "glTF");
  const uint32_t header[4] = {2, 4096, 4076, 0x4E4F534A};
  std::memcpy(bytes.data() + 4, header, sizeof(header));
  core::WriteFileAtomic(garbage, bytes);
  ExpectInputError([&] { ReadGltf(garbage); }, garbage.string() + ": invalid glTF");
  ExpectInputError([&] { ReadGltf(dir.path() / "missing.glb"); }, "missing.glb");
}

TEST(GltfTest, IndexOutOfRangeIsInputError) {
  TempDir dir;
  GlbParts parts = SplitGlb(EncodeGlb(MakeCube()));
  const json& accessor =
      parts.gltf["accessors"]
                [parts.gltf["meshes"][0]["primitives"][0]["indices"].get<int>()];
  const json& view = parts.gltf["bufferViews"][accessor["bufferView"].get<int>()];
  ASSERT_EQ(accessor["componentType"], 5123);
  const uint16_t bad = 8;
  std::memcpy(parts.bin.data() + view["byteOffset"].get<size_t>() + 2 * 4, &bad, 2);
  const auto path = dir.path() / "bad_index.glb";
  core::WriteFileAtomic(path, JoinGlb(parts));
  ExpectInputError([&] { ReadGltf(path); }, "index 4 is vertex 8, out of range [0, 8)");
}

TEST(GltfTest, AccessorCountsAreNotTakenOnTrust) {
  TempDir dir;
  GlbParts parts = SplitGlb(EncodeGlb(MakeCube()));
  // A POSITION count far beyond the buffer must not be allocated for.
  parts.gltf["accessors"][0]["count"] = 4000000000u;
  const auto path = dir.path() / "huge_count.glb";
  core::WriteFileAtomic(path, JoinGlb(parts));
  ExpectInputError([&] { ReadGltf(path); }, path.string());
}

TEST(GltfTest, OptionsCheckNamesTheField) {
  GlbWriteOptions options;
  options.png_compression = 12;
  try {
    options.Check();
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("png_compression"), std::string::npos);
  }
}

TEST(GltfTest, OptionsLeaveOutAttributes) {
  TempDir dir;
  const Mesh sphere = MakeUvSphere(8, 16, true, true);
  GlbWriteOptions options;
  options.write_normals = false;
  options.write_colors = false;
  options.write_texture = false;
  const auto path = dir.path() / "bare.glb";
  WriteGlb(path, sphere, options);
  const Mesh read = ReadGltf(path);
  EXPECT_FALSE(read.has_normals());
  EXPECT_FALSE(read.has_colors());
  EXPECT_FALSE(read.has_texture());
  EXPECT_EQ(read.positions, sphere.positions);
  EXPECT_EQ(read.triangles, sphere.triangles);
}

TEST(GltfTest, DamagedFilesGiveInputErrorsOnly) {
  TempDir dir;
  const auto valid = dir.path() / "valid.glb";
  WriteGlb(valid, MakeUvSphere(4, 8, /*colors=*/true, /*texture=*/true));
  const auto damaged = dir.path() / "damaged.glb";
  testing::ExpectDamageIsInputError(
      core::ReadTextFile(valid), damaged, [&] { return ReadGltf(damaged); }, 200, 1);
}

}  // namespace
}  // namespace studio4d::mesh
