// Tests of the PLY reader and writer: round trips, foreign ascii files, and
// the errors a broken file must give.
#include "studio4d/mesh/ply.h"

#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"
#include "studio4d/mesh/mesh_test_util.h"

namespace studio4d::mesh {
namespace {

using core::ExpectInputError;
using core::TempDir;
using testing::ExpectMeshesNear;
using testing::MakeCube;
using testing::MakeUvSphere;

TEST(PlyTest, RoundTripsCubeExactly) {
  TempDir dir;
  const Mesh cube = MakeCube();
  WritePly(dir.path() / "cube.ply", cube);
  const Mesh read = ReadPly(dir.path() / "cube.ply");
  ExpectMeshesNear(cube, read, 0, 0, 0);
}

TEST(PlyTest, RoundTripsColouredSphereToEightBits) {
  TempDir dir;
  const Mesh sphere = MakeUvSphere(12, 24, /*colors=*/true);
  WritePly(dir.path() / "sphere.ply", sphere, {.comment = "frame 7"});
  const Mesh read = ReadPly(dir.path() / "sphere.ply");
  ExpectMeshesNear(sphere, read, 0, 0, 0.5f / 255 + 1e-6f);
  const std::string text = core::ReadTextFile(dir.path() / "sphere.ply");
  EXPECT_NE(text.find("comment frame 7\n"), std::string::npos);
  EXPECT_EQ(text.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
}

TEST(PlyTest, RoundTripsTexturedSphereMeshLabStyle) {
  TempDir dir;
  const Mesh textured = MakeUvSphere(8, 16, false, /*texture=*/true);
  ASSERT_TRUE(textured.has_texture());
  WritePly(dir.path() / "t.ply", textured);
  const std::string text = core::ReadTextFile(dir.path() / "t.ply");
  EXPECT_NE(text.find("comment TextureFile t.png\n"), std::string::npos);
  EXPECT_NE(text.find("property list uchar float texcoord\n"), std::string::npos);
  const Mesh read = ReadPly(dir.path() / "t.ply");
  ExpectMeshesNear(textured, read, 0, 0, 0);
  // 1 - (1 - v) is exact up to one float rounding.
  testing::ExpectUvsNear(textured.corner_uvs, read.corner_uvs, 6e-8f);
  testing::ExpectSameImage(textured.texture, read.texture);

  // Without the image the UVs stay, and the missing file is named.
  std::filesystem::remove(dir.path() / "t.png");
  ExpectInputError([&] { ReadPly(dir.path() / "t.ply"); }, "t.ply: TextureFile: ");
  PlyWriteOptions no_texture;
  no_texture.write_texture = false;
  WritePly(dir.path() / "plain.ply", textured, no_texture);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "plain.png"));
  EXPECT_TRUE(ReadPly(dir.path() / "plain.ply").corner_uvs.empty());
}

TEST(PlyTest, ReadsTexcoordsOfPolygonsAndChecksTheirCount) {
  TempDir dir;
  const auto path = dir.path() / "quad.ply";
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
      "property list uchar float texcoord\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n";
  core::WriteFileAtomic(path, head + "4 0 1 2 3 8 0 0 1 0 1 1 0 1\n");
  const Mesh m = ReadPly(path);
  ASSERT_EQ(m.num_triangles(), 2);
  // Fan corners (0, 2, 3) of the second triangle, v flipped.
  ASSERT_EQ(m.corner_uvs.size(), 6u);
  EXPECT_EQ(m.corner_uvs[3], Eigen::Vector2f(0, 1));
  EXPECT_EQ(m.corner_uvs[4], Eigen::Vector2f(1, 0));
  EXPECT_EQ(m.corner_uvs[5], Eigen::Vector2f(0, 0));
  core::WriteFileAtomic(path, head + "4 0 1 2 3 6 0 0 1 0 1 1\n");
  ExpectInputError([&] { ReadPly(path); }, "face 0 has 6 texcoord values for 4 corners");
}

TEST(PlyTest, OptionsLeaveOutNormalsAndColours) {
  TempDir dir;
  const Mesh sphere = MakeUvSphere(8, 16, /*colors=*/true);
  PlyWriteOptions options;
  options.write_normals = false;
  options.write_colors = false;
  WritePly(dir.path() / "s.ply", sphere, options);
  const Mesh read = ReadPly(dir.path() / "s.ply");
  EXPECT_FALSE(read.has_normals());
  EXPECT_FALSE(read.has_colors());
  EXPECT_EQ(read.positions, sphere.positions);
  // 12 bytes per vertex and 13 per face after the header.
  const std::string text = core::ReadTextFile(dir.path() / "s.ply");
  const size_t body = text.find("end_header\n") + 11;
  EXPECT_EQ(text.size() - body,
            12u * sphere.positions.size() + 13u * sphere.triangles.size());
}

TEST(PlyTest, ReadsForeignAsciiWithPolygonsDoublesAndExtraElements) {
  TempDir dir;
  const auto path = dir.path() / "foreign.ply";
  core::WriteFileAtomic(
      path,
      "ply\r\n"
      "format ascii 1.0\r\n"
      "comment made by hand\r\n"
      "element vertex 5\r\n"
      "property double x\r\nproperty double y\r\nproperty double z\r\n"
      "property uchar red\r\nproperty uchar green\r\nproperty uchar blue\r\n"
      "property float quality\r\n"
      "element face 2\r\n"
      "property uchar flags\r\n"
      "property list uint8 uint32 vertex_index\r\n"
      "element edge 1\r\n"
      "property int vertex1\r\nproperty int vertex2\r\n"
      "end_header\r\n"
      "0 0 0 255 0 0 1.5\r\n"
      "1 0 0 0 255 0 1\r\n"
      "1 1 0 0 0 255 1\r\n"
      "0 1 0 51 102 153 1\r\n"
      "0.5 0.5 1e-1 0 0 0 1\r\n"
      "0 4 0 1 2 3\r\n"
      "0 3 0 1 4\r\n"
      "0 1\r\n");
  const Mesh m = ReadPly(path);
  ASSERT_EQ(m.num_vertices(), 5);
  EXPECT_EQ(m.positions[4], Eigen::Vector3f(0.5f, 0.5f, 0.1f));
  EXPECT_FALSE(m.has_normals());
  ASSERT_TRUE(m.has_colors());
  EXPECT_TRUE(m.colors[3].isApprox(Eigen::Vector3f(0.2f, 0.4f, 0.6f)));
  // The quad becomes a fan of two triangles, then the triangle.
  const std::vector<Eigen::Vector3i> expected = {{0, 1, 2}, {0, 2, 3}, {0, 1, 4}};
  EXPECT_EQ(m.triangles, expected);
}

TEST(PlyTest, TruncatedBinaryFileNamesFileAndProblem) {
  TempDir dir;
  WritePly(dir.path() / "full.ply", MakeUvSphere(8, 16, /*colors=*/true));
  const std::string full = core::ReadTextFile(dir.path() / "full.ply");
  const auto half = dir.path() / "half.ply";
  core::WriteFileAtomic(half, full.substr(0, full.size() / 2));
  ExpectInputError([&] { ReadPly(half); }, half.string());
  ExpectInputError([&] { ReadPly(half); }, "truncated");
  // Cut inside the header too.
  core::WriteFileAtomic(half, full.substr(0, 40));
  ExpectInputError([&] { ReadPly(half); }, "end_header");
}

TEST(PlyTest, TruncatedAsciiFileNamesFile) {
  TempDir dir;
  const auto path = dir.path() / "short.ply";
  core::WriteFileAtomic(path,
                        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                        "property float y\nproperty float z\nelement face 1\n"
                        "property list uchar int vertex_indices\nend_header\n"
                        "0 0 0\n1 0 0\n0 1\n");
  ExpectInputError([&] { ReadPly(path); }, path.string() + ": PLY truncated");
}

TEST(PlyTest, GarbageFileNamesFile) {
  TempDir dir;
  const auto path = dir.path() / "garbage.ply";
  std::mt19937 rng(3);
  std::string bytes(4096, '\0');
  for (char& c : bytes) c = static_cast<char>(rng());
  core::WriteFileAtomic(path, bytes);
  ExpectInputError([&] { ReadPly(path); }, path.string());
  // A PLY-looking start with nonsense after it.
  core::WriteFileAtomic(path,
                        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                        "property float y\nproperty float z\nend_header\n0 zero 0\n");
  ExpectInputError([&] { ReadPly(path); }, "'zero' where a number belongs");
}

TEST(PlyTest, IndexOutOfRangeIsInputError) {
  TempDir dir;
  const auto path = dir.path() / "bad_index.ply";
  core::WriteFileAtomic(path,
                        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                        "property float y\nproperty float z\nelement face 1\n"
                        "property list uchar int vertex_indices\nend_header\n"
                        "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  ExpectInputError([&] { ReadPly(path); },
                   "face 0 has vertex index 3 out of range [0, 3)");
}

TEST(PlyTest, UnsupportedFormatsAndHeadersAreInputErrors) {
  TempDir dir;
  const auto path = dir.path() / "be.ply";
  core::WriteFileAtomic(path, "ply\nformat binary_big_endian 1.0\nend_header\n");
  ExpectInputError([&] { ReadPly(path); }, "unsupported PLY format binary_big_endian");
  core::WriteFileAtomic(path,
                        "ply\nformat ascii 1.0\nelement vertex 1\nproperty half x\n"
                        "end_header\n");
  ExpectInputError([&] { ReadPly(path); }, "unknown type");
  core::WriteFileAtomic(path,
                        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                        "end_header\n1\n");
  ExpectInputError([&] { ReadPly(path); }, "lacks x, y or z");
  ExpectInputError([&] { ReadPly(dir.path() / "missing.ply"); }, "missing.ply");
}

TEST(PlyTest, FailedWriteLeavesNoFile) {
  TempDir dir;
  Mesh broken = MakeCube();
  broken.triangles.emplace_back(0, 1, 99);
  EXPECT_THROW(WritePly(dir.path() / "broken.ply", broken), Error);
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(PlyTest, DamagedFilesGiveInputErrorsOnly) {
  TempDir dir;
  const auto valid = dir.path() / "valid.ply";
  WritePly(valid, MakeUvSphere(4, 8, /*colors=*/true, /*texture=*/true));
  const auto damaged = dir.path() / "damaged.ply";
  testing::ExpectDamageIsInputError(
      core::ReadTextFile(valid), damaged, [&] { return ReadPly(damaged); }, 200, 1);
}

}  // namespace
}  // namespace studio4d::mesh
