// Tests of the OBJ + MTL writer and reader: round trips of our own files,
// foreign files (polygons, negative indices, per-corner normals), and the
// errors a broken file must give.
#include "studio4d/mesh/obj.h"

#include <random>

#include <gtest/gtest.h>

#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"
#include "studio4d/mesh/mesh_test_util.h"

namespace studio4d::mesh {
namespace {

namespace fs = std::filesystem;
using core::ExpectInputError;
using core::TempDir;
using testing::ExpectMeshesNear;
using testing::ExpectSameImage;
using testing::ExpectUvsNear;
using testing::MakeCube;
using testing::MakeUvSphere;

TEST(ObjTest, RoundTripsCubeExactly) {
  TempDir dir;
  const Mesh cube = MakeCube();
  WriteObj(dir.path() / "cube.obj", cube);
  EXPECT_FALSE(fs::exists(dir.path() / "cube.mtl"));
  ExpectMeshesNear(cube, ReadObj(dir.path() / "cube.obj"), 0, 0, 0);
}

TEST(ObjTest, RoundTripsColouredSphereExactly) {
  TempDir dir;
  const Mesh sphere = MakeUvSphere(12, 24, /*colors=*/true);
  WriteObj(dir.path() / "sphere.obj", sphere);
  ExpectMeshesNear(sphere, ReadObj(dir.path() / "sphere.obj"), 0, 0, 0);
}

TEST(ObjTest, RoundTripsTexturedSphereWithMtlAndPng) {
  TempDir dir;
  const Mesh sphere = MakeUvSphere(8, 16, /*colors=*/false, /*texture=*/true);
  WriteObj(dir.path() / "frame.obj", sphere);
  ASSERT_TRUE(fs::exists(dir.path() / "frame.png"));
  const std::string mtl = core::ReadTextFile(dir.path() / "frame.mtl");
  EXPECT_NE(mtl.find("map_Kd frame.png\n"), std::string::npos);
  const Mesh read = ReadObj(dir.path() / "frame.obj");
  ExpectMeshesNear(sphere, read, 0, 0, 0);
  // 1 - (1 - v) is exact up to one float rounding.
  ExpectUvsNear(sphere.corner_uvs, read.corner_uvs, 6e-8f);
  ExpectSameImage(sphere.texture, read.texture);
  // Shared corner UVs share a vt line: fewer vt than corners.
  const std::string obj = core::ReadTextFile(dir.path() / "frame.obj");
  size_t vt_lines = 0;
  for (size_t p = obj.find("\nvt "); p != std::string::npos;
       p = obj.find("\nvt ", p + 1)) {
    ++vt_lines;
  }
  EXPECT_GT(vt_lines, 0u);
  EXPECT_LT(vt_lines, sphere.corner_uvs.size() / 2);
}

TEST(ObjTest, ReadsForeignPolygonsNegativeIndicesAndPerCornerNormals) {
  TempDir dir;
  const auto path = dir.path() / "foreign.obj";
  core::WriteFileAtomic(path,
                        "# a hand-made file\r\n"
                        "o square\r\n"
                        "v 0 0 0\r\nv 1 0 0\r\nv 1 1 0 1.0\r\nv 0 1 0\r\n"
                        "vn 0 0 1\r\nvn 0 0 -1\r\n"
                        "g top\r\ns off\r\n"
                        "f 1//1 2//1 3//1 4//1\r\n"
                        "f -4//-1 -1//-1 -2//-1 # the back, by negative indices\r\n");
  const Mesh m = ReadObj(path);
  // Vertices used with two normals are split into (vertex, normal) pairs.
  // Vertex 2 (1, 0, 0) is not on the back.
  ASSERT_EQ(m.num_vertices(), 7);
  ASSERT_EQ(m.num_triangles(), 3);
  EXPECT_FALSE(m.has_colors());
  EXPECT_TRUE(m.corner_uvs.empty());
  for (int t = 0; t < 3; ++t) {
    const Eigen::Vector3f face_normal =
        (m.positions[m.triangles[t][1]] - m.positions[m.triangles[t][0]])
            .cross(m.positions[m.triangles[t][2]] - m.positions[m.triangles[t][0]])
            .normalized();
    for (int k = 0; k < 3; ++k) EXPECT_EQ(m.normals[m.triangles[t][k]], face_normal);
  }
  EXPECT_EQ(m.positions[m.triangles[2][0]], Eigen::Vector3f(0, 0, 0));
  EXPECT_EQ(m.positions[m.triangles[2][1]], Eigen::Vector3f(0, 1, 0));
}

TEST(ObjTest, TruncatedFileNamesFile) {
  TempDir dir;
  WriteObj(dir.path() / "full.obj", MakeUvSphere(8, 16, true, true));
  const std::string full = core::ReadTextFile(dir.path() / "full.obj");
  const auto half = dir.path() / "half.obj";
  core::WriteFileAtomic(half, full.substr(0, full.size() / 2));
  ExpectInputError([&] { ReadObj(half); }, half.string());
  // Cut at a line end, so every line parses: the counts give it away.
  const std::string at_line = full.substr(0, full.rfind('\n', full.size() / 2) + 1);
  core::WriteFileAtomic(half, at_line);
  ExpectInputError([&] { ReadObj(half); }, half.string() + ": OBJ truncated");
}

TEST(ObjTest, GarbageFileNamesFile) {
  TempDir dir;
  const auto path = dir.path() / "garbage.obj";
  std::mt19937 rng(7);
  std::string bytes(4096, '\0');
  for (char& c : bytes) c = static_cast<char>(rng());
  core::WriteFileAtomic(path, bytes);
  ExpectInputError([&] { ReadObj(path); }, path.string());
  core::WriteFileAtomic(path, "solid cube\nfacet normal 0 0 1\n");
  ExpectInputError([&] { ReadObj(path); },
                   path.string() + ":1: unknown statement 'solid'");
  core::WriteFileAtomic(path, "v 0 0 zero\n");
  ExpectInputError([&] { ReadObj(path); }, "'zero' is not a number");
}

TEST(ObjTest, IndexOutOfRangeNamesLine) {
  TempDir dir;
  const auto path = dir.path() / "bad.obj";
  core::WriteFileAtomic(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n");
  ExpectInputError(
      [&] { ReadObj(path); },
      path.string() + ":5: vertex index 9 out of range (there are 3 so far)");
  core::WriteFileAtomic(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3/1\n");
  ExpectInputError([&] { ReadObj(path); }, "texture coordinate index 1 out of range");
}

TEST(ObjTest, MissingMaterialLibraryNamesBothFiles) {
  TempDir dir;
  const auto path = dir.path() / "m.obj";
  core::WriteFileAtomic(path, "mtllib gone.mtl\nv 0 0 0\n");
  ExpectInputError([&] { ReadObj(path); }, "gone.mtl: file not found");
  ExpectInputError([&] { ReadObj(path); }, path.string() + ":1: mtllib");
}

TEST(ObjTest, OptionsLeaveOutAttributes) {
  TempDir dir;
  const Mesh sphere = MakeUvSphere(8, 16, true, true);
  ObjWriteOptions options;
  options.write_normals = false;
  options.write_colors = false;
  options.write_texture = false;
  WriteObj(dir.path() / "bare.obj", sphere, options);
  EXPECT_FALSE(fs::exists(dir.path() / "bare.png"));
  const Mesh read = ReadObj(dir.path() / "bare.obj");
  EXPECT_FALSE(read.has_normals());
  EXPECT_FALSE(read.has_colors());
  EXPECT_TRUE(read.corner_uvs.empty());
  EXPECT_EQ(read.positions, sphere.positions);
  EXPECT_EQ(read.triangles, sphere.triangles);
}

TEST(ObjTest, DamagedFilesGiveInputErrorsOnly) {
  TempDir dir;
  const auto valid = dir.path() / "valid.obj";
  WriteObj(valid, MakeUvSphere(4, 8, /*colors=*/true, /*texture=*/true));
  const auto damaged = dir.path() / "damaged.obj";
  testing::ExpectDamageIsInputError(
      core::ReadTextFile(valid), damaged, [&] { return ReadObj(damaged); }, 200, 1);
}

}  // namespace
}  // namespace studio4d::mesh
