// Tests of `studio4d compose`: instances land where the scene puts them with
// the frame their time offset picks; the animated export has one node per
// time step, each shown in turn, and stores each frame mesh once.
#include "studio4d/view/compose.h"

#include <cstring>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "studio4d/core/file_io.h"
#include "studio4d/core/test_util.h"
#include "studio4d/mesh/gltf.h"
#include "studio4d/mesh/test_meshes.h"

namespace studio4d::view {
namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;

// A result folder with `frames` frames: frame i is a unit cube lifted by i m,
// so the height of a composed instance tells its frame.
void WriteResult(const fs::path& dir, int frames) {
  json sequence = {{"format", "studio4d-sequence"}, {"version", 1}, {"fps", 25.0}};
  for (int i = 0; i < frames; ++i) {
    mesh::Mesh cube = mesh::testing::MakeCube();
    for (auto& p : cube.positions) p.z() += static_cast<float>(i);
    const std::string file = "meshes/00000" + std::to_string(i) + ".glb";
    fs::create_directories(dir / "meshes");
    mesh::WriteGlb(dir / file, cube);
    sequence["frames"].push_back({{"index", i}, {"time", i / 25.0}, {"file", file}});
  }
  std::ofstream(dir / "sequence.json") << sequence.dump();
}

json GlbJson(const fs::path& file) {
  const std::string bytes = core::ReadTextFile(file);
  uint32_t length;
  std::memcpy(&length, bytes.data() + 12, 4);
  return json::parse(bytes.substr(20, length));
}

class ComposeTest : public ::testing::Test {
 protected:
  ComposeTest() {
    WriteResult(tmp_.path() / "take", 3);
    json scene = {{"format", "studio4d-scene"},
                  {"version", 1},
                  {"environment", {{"floor", false}}}};
    for (int k = 0; k < 3; ++k) {
      scene["instances"].push_back({{"sequence", "take"},
                                    {"position", {3.0 * k, 0, 0}},
                                    {"time_offset", k / 25.0}});
    }
    std::ofstream(tmp_.path() / "scene.json") << scene.dump();
    options_.scene_path = tmp_.path() / "scene.json";
    options_.out_path = tmp_.path() / "out.glb";
  }
  core::TempDir tmp_;
  ComposeOptions options_;
};

TEST_F(ComposeTest, OneMomentPlacesEachInstanceWithItsFrame) {
  options_.frame = 1;  // t = 0.04 s: instances show frames 1, 2, 0
  const ComposeReport report = Compose(options_);
  EXPECT_EQ(report.steps, 1);
  EXPECT_EQ(report.instances, 3);
  EXPECT_EQ(report.meshes, 3);
  // Read back in studio coordinates: three cubes at x = 0, 3, 6, lifted by
  // their frame index.
  const mesh::Mesh composed = mesh::ReadGltf(options_.out_path);
  ASSERT_EQ(composed.num_vertices() % 3, 0);
  const int per_cube = composed.num_vertices() / 3;
  const int expected_frame[3] = {1, 2, 0};
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3f lo = composed.positions[k * per_cube], hi = lo;
    for (int v = k * per_cube; v < (k + 1) * per_cube; ++v) {
      lo = lo.cwiseMin(composed.positions[v]);
      hi = hi.cwiseMax(composed.positions[v]);
    }
    const mesh::Mesh cube = mesh::testing::MakeCube();
    Eigen::Vector3f cube_lo = cube.positions[0];
    for (const auto& p : cube.positions) cube_lo = cube_lo.cwiseMin(p);
    EXPECT_NEAR(lo.x(), cube_lo.x() + 3.0f * k, 1e-5) << "instance " << k;
    EXPECT_NEAR(lo.z(), cube_lo.z() + expected_frame[k], 1e-5) << "instance " << k;
  }
}

TEST_F(ComposeTest, AnimatedHasOneNodePerStepShownInTurn) {
  options_.animated = true;
  const ComposeReport report = Compose(options_);
  EXPECT_EQ(report.steps, 3);   // 3 frames at 25 fps, speed 1: 0.12 s
  EXPECT_EQ(report.meshes, 3);  // every frame mesh stored once
  const json gltf = GlbJson(options_.out_path);
  ASSERT_EQ(gltf["animations"].size(), 1u);
  const json& animation = gltf["animations"][0];
  EXPECT_EQ(animation["channels"].size(), 3u);
  EXPECT_EQ(gltf["meshes"].size(), 3u);
  for (const auto& sampler : animation["samplers"])
    EXPECT_EQ(sampler["interpolation"], "STEP");
  // Step 1's node is hidden at rest and appears at t = 0.04 s.
  const int node = animation["channels"][1]["target"]["node"];
  EXPECT_EQ(gltf["nodes"][node]["scale"], json({0, 0, 0}));
  const json& input = gltf["accessors"][animation["samplers"][1]["input"].get<int>()];
  EXPECT_NEAR(input["max"][0].get<double>(), 0.08, 1e-6);
}

TEST_F(ComposeTest, BadScenesAreOneLineErrors) {
  std::ofstream(tmp_.path() / "bad.json") << R"({"format": "studio4d-scene", "version": 1,
      "instances": [{"sequence": "nowhere"}]})";
  options_.scene_path = tmp_.path() / "bad.json";
  core::ExpectInputError([&] { Compose(options_); }, "nowhere");
  std::ofstream(tmp_.path() / "other.json") << R"({"format": "something"})";
  options_.scene_path = tmp_.path() / "other.json";
  core::ExpectInputError([&] { Compose(options_); }, "not a studio4d-scene");
  options_.out_path = tmp_.path() / "out.obj";
  core::ExpectInputError([&] { Compose(options_); }, ".glb");
  EXPECT_FALSE(fs::exists(tmp_.path() / "out.glb"));
}

// Fields of the wrong type or out of range were nlohmann exceptions, casts of
// infinities to frame indices, or an animation of millions of steps; each is
// now an error naming the file (found by fuzz/scene_json_fuzz).
TEST_F(ComposeTest, WrongTypesAndRangesNameTheFile) {
  auto scene = [&](const std::string& instance, const std::string& extra = "") {
    std::ofstream(tmp_.path() / "s.json")
        << R"({"format": "studio4d-scene", "version": 1, "environment": {"floor": false})"
        << extra << R"(, "instances": [)" << instance << "]}";
    options_.scene_path = tmp_.path() / "s.json";
  };
  scene(R"({"sequence": "take"})", R"(, "format": 7)");  // a duplicate key, not a string
  core::ExpectInputError([&] { Compose(options_); }, "s.json");
  scene(R"({"sequence": "take"})", R"(, "environment": {"floor": "yes"})");
  core::ExpectInputError([&] { Compose(options_); }, "wrong type");
  scene(R"({"sequence": "take", "time_offset": 1e300})");
  core::ExpectInputError([&] { Compose(options_); }, "\"time_offset\" is 1e+300");
  scene(R"({"sequence": "take", "position": [0, 1e12, 0]})");
  core::ExpectInputError([&] { Compose(options_); }, "\"position\"");
  scene("7");
  core::ExpectInputError([&] { Compose(options_); }, "has no \"sequence\"");
  options_.animated = true;
  scene(R"({"sequence": "take", "speed": 1e-5})");
  core::ExpectInputError([&] { Compose(options_); }, "at most 3600 s");
  // A still instance (speed 0) is a pose, not an endless animation.
  scene(R"({"sequence": "take", "speed": 0, "time_offset": 0.04})");
  const ComposeReport report = Compose(options_);
  EXPECT_EQ(report.steps, 1);
  EXPECT_EQ(report.meshes, 1);

  std::ofstream(tmp_.path() / "take" / "sequence.json")
      << R"({"format": "studio4d-sequence", "fps": 25, "frames": [{"index": "one",
            "file": "meshes/000000.glb"}]})";
  options_.animated = false;
  scene(R"({"sequence": "take"})");
  core::ExpectInputError([&] { Compose(options_); }, "sequence.json");
}

}  // namespace
}  // namespace studio4d::view
