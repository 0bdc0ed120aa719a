// Tests of the path rules of the viewer's server: what resolves, what is
// refused (".." and symlinks out of the folder), and the content types.
#include "studio4d/view/static_files.h"

#include <fstream>

#include <gtest/gtest.h>

#include "studio4d/core/test_util.h"

namespace studio4d::view {
namespace {
namespace fs = std::filesystem;

void Touch(const fs::path& file, const std::string& text = "x") {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

class ResolveTest : public ::testing::Test {
 protected:
  ResolveTest() {
    root_ = fs::canonical(tmp_.path()) / "result";
    Touch(root_ / "sequence.json");
    Touch(root_ / "meshes" / "000000.glb");
    Touch(root_ / "site" / "index.html");
    Touch(fs::canonical(tmp_.path()) / "secret.txt");
    Touch(fs::canonical(tmp_.path()) / "result2" / "other.txt");
  }
  core::TempDir tmp_;
  fs::path root_;
};

TEST_F(ResolveTest, FilesInsideResolve) {
  const Resolved r = ResolveUnder(root_, "meshes/000000.glb", false);
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.file, root_ / "meshes" / "000000.glb");
  EXPECT_EQ(ResolveUnder(root_, "/sequence.json", false).status, 200);
  EXPECT_EQ(ResolveUnder(root_, "./meshes//000000.glb", false).status, 200);
}

TEST_F(ResolveTest, MissingIsNotFound) {
  EXPECT_EQ(ResolveUnder(root_, "meshes/000001.glb", false).status, 404);
  EXPECT_EQ(ResolveUnder(root_, "sequence.json/x", false).status, 404);
}

TEST_F(ResolveTest, DirectoriesOnlyWithIndex) {
  EXPECT_EQ(ResolveUnder(root_, "meshes", false).status, 404);
  EXPECT_EQ(ResolveUnder(root_, "site/", true).status, 200);
  EXPECT_EQ(ResolveUnder(root_, "meshes/", true).status, 404);
}

TEST_F(ResolveTest, DotDotIsRefused) {
  EXPECT_EQ(ResolveUnder(root_, "../secret.txt", false).status, 403);
  EXPECT_EQ(ResolveUnder(root_, "meshes/../../secret.txt", false).status, 403);
  // Even a ".." that would stay inside: refusing is simpler than normalising.
  EXPECT_EQ(ResolveUnder(root_, "meshes/../sequence.json", false).status, 403);
  EXPECT_EQ(ResolveUnder(root_, "../result2/other.txt", false).status, 403);
}

TEST_F(ResolveTest, ControlCharactersAndBackslashesAreRefused) {
  EXPECT_EQ(ResolveUnder(root_, std::string_view("sequence.json\0x", 15), false).status,
            403);
  EXPECT_EQ(ResolveUnder(root_, "..\\secret.txt", false).status, 403);
}

TEST_F(ResolveTest, SymlinksOutOfTheFolderAreRefused) {
  const fs::path outside = fs::canonical(tmp_.path());
  fs::create_directory_symlink(outside, root_ / "up");
  fs::create_symlink(outside / "secret.txt", root_ / "secret.txt");
  EXPECT_EQ(ResolveUnder(root_, "up/secret.txt", false).status, 403);
  EXPECT_EQ(ResolveUnder(root_, "secret.txt", false).status, 403);
  // A symlink that stays inside is fine (resumed runs may link frames).
  fs::create_symlink(root_ / "meshes" / "000000.glb", root_ / "meshes" / "000001.glb");
  EXPECT_EQ(ResolveUnder(root_, "meshes/000001.glb", false).status, 200);
}

TEST(ContentType, ByExtension) {
  EXPECT_EQ(ContentTypeFor("a/000000.glb"), "model/gltf-binary");
  EXPECT_EQ(ContentTypeFor("sequence.json"), "application/json");
  EXPECT_EQ(ContentTypeFor("index.html"), "text/html; charset=utf-8");
  EXPECT_EQ(ContentTypeFor("main.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(ContentTypeFor("style.css"), "text/css; charset=utf-8");
  EXPECT_EQ(ContentTypeFor("mask.PNG"), "image/png");
  EXPECT_EQ(ContentTypeFor("photo.jpg"), "image/jpeg");
  EXPECT_EQ(ContentTypeFor("photo.jpeg"), "image/jpeg");
  EXPECT_EQ(ContentTypeFor("README"), "application/octet-stream");
}

}  // namespace
}  // namespace studio4d::view
