// Tests of format dispatch by extension: each format reached, and unknown
// extensions refused with the file named.
#include "studio4d/mesh/mesh_io.h"

#include <gtest/gtest.h>

#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"
#include "studio4d/mesh/mesh_test_util.h"

namespace studio4d::mesh {
namespace {

using core::ExpectInputError;
using core::TempDir;

TEST(MeshIoTest, DispatchesOnExtensionCaseInsensitively) {
  TempDir dir;
  const Mesh sphere = testing::MakeUvSphere(8, 16, /*colors=*/true);
  for (const char* name : {"a.ply", "b.OBJ", "c.glb"}) {
    const auto path = dir.path() / name;
    WriteMeshFile(path, sphere);
    // The bytes say which writer ran.
    const std::string head = core::ReadTextFile(path).substr(0, 4);
    const std::string expected = name[0] == 'a'   ? "ply\n"
                                 : name[0] == 'b' ? "# st"
                                                  : "glTF";
    EXPECT_EQ(head, expected) << name;
    const Mesh read = ReadMeshFile(path);
    EXPECT_EQ(read.positions, sphere.positions) << name;
    EXPECT_EQ(read.triangles, sphere.triangles) << name;
  }
}

TEST(MeshIoTest, UnknownExtensionsAreInputErrors) {
  TempDir dir;
  const auto stl = dir.path() / "part.stl";
  core::WriteFileAtomic(stl, "solid part\n");
  ExpectInputError([&] { ReadMeshFile(stl); },
                   stl.string() + ": unknown mesh format '.stl'");
  ExpectInputError([&] { WriteMeshFile(dir.path() / "x.gltf", testing::MakeCube()); },
                   "x.gltf: cannot write mesh format '.gltf'");
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "x.gltf"));
}

}  // namespace
}  // namespace studio4d::mesh
