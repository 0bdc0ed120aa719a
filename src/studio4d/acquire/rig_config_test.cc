// RIG.json parsing: defaults and overrides, and one clear error per bad field.
#include "studio4d/acquire/rig_config.h"

#include <gtest/gtest.h>

#include "studio4d/core/test_util.h"

namespace studio4d::acquire {
namespace {

using core::ExpectInputError;

TEST(RigConfig, TopLevelDefaultsAndCameraOverrides) {
  const RigConfig rig = ParseRigConfig(R"({
    "fps": 30, "pixel_format": "BayerRG8", "exposure_us": 8000, "width": 640,
    "cameras": [
      {"name": "cam00", "id": "127.0.0.2"},
      {"name": "cam01", "id": "Aravis-Fake-B", "pixel_format": "RGB8", "gain": 2,
       "white_balance": [1.5, 1.0, 2.0]}]})",
                                       "RIG.json");
  EXPECT_EQ(rig.fps, 30);
  EXPECT_EQ(rig.trigger, "off");
  ASSERT_EQ(rig.cameras.size(), 2u);
  EXPECT_EQ(rig.cameras[0].pixel_format, PixelFormat::kBayerRG8);
  EXPECT_EQ(rig.cameras[0].exposure_us.value(), 8000);
  EXPECT_FALSE(rig.cameras[0].gain.has_value());
  EXPECT_EQ(rig.cameras[0].width.value(), 640);
  EXPECT_FALSE(rig.cameras[0].height.has_value());
  EXPECT_EQ(rig.cameras[1].pixel_format, PixelFormat::kRGB8);
  EXPECT_EQ(rig.cameras[1].gain.value(), 2);
  EXPECT_EQ(rig.cameras[1].exposure_us.value(), 8000);
  EXPECT_EQ(rig.cameras[1].white_balance[2], 2.0);
  EXPECT_EQ(rig.Find("cam01"), 1);
}

TEST(RigConfig, BadFieldsAreNamed) {
  const auto bad = [](const std::string& text, const std::string& fragment) {
    ExpectInputError([&] { ParseRigConfig(text, "RIG.json"); }, fragment);
  };
  bad(R"({"cameras": [{"name": "cam00", "id": "a", "pixel_format": "Bayer8"}]})",
      "RIG.json: cameras[0] (cam00).pixel_format: 'Bayer8' is not a pixel format");
  bad(R"({"cameras": [{"name": "cam00", "id": "a", "exposure": 5}]})",
      "cameras[0]: unknown field 'exposure'");
  bad(R"({"fps": 25, "camera": []})", "unknown field 'camera'");
  bad(R"({"cameras": [{"name": "cam00"}]})", "cameras[0] (cam00).id: empty");
  bad(R"({"cameras": [{"name": "a", "id": "x"}, {"name": "a", "id": "y"}]})",
      "cameras[1].name: 'a' appears twice");
  bad(R"({"cameras": [{"name": "a", "id": "x"}, {"name": "b", "id": "x"}]})",
      "cameras[1] (b).id: 'x' names the same camera");
  bad(R"({"fps": -3, "cameras": [{"name": "a", "id": "x"}]})", "RIG.json: fps: -3");
  bad(R"({"fps": "fast", "cameras": [{"name": "a", "id": "x"}]})", "RIG.json: fps");
  bad(R"({"cameras": [{"name": "a", "id": "x", "exposure_us": 50000}]})",
      "cameras[0] (a).exposure_us: 50000 us does not fit in a frame period of 40000 us");
  bad(R"({"cameras": [{"name": "a", "id": "x", "white_balance": [1, 2]}]})",
      "cameras[0] (a).white_balance: [1,2] is not three gains");
  bad(R"({"cameras": [{"name": "a", "id": "x", "width": 0}]})", "cameras[0] (a).width");
  bad(R"({"cameras": []})", "cameras: no cameras listed");
  bad(R"({"cameras": [{"name": "a/b", "id": "x"}]})", "cameras[0].name: 'a/b'");
  bad(R"({"cameras": [)", "RIG.json: not valid JSON");
  bad(R"({"exposure_us": -1, "cameras": [{"name": "a", "id": "x"}]})",
      "cameras[0] (a).exposure_us: -1 must be positive");
}

TEST(RigConfig, SelectsASubsetInTheGivenOrder) {
  const RigConfig rig = ParseRigConfig(
      R"({"cameras": [{"name": "cam00", "id": "a"}, {"name": "cam01", "id": "b"},
                      {"name": "cam02", "id": "c"}]})",
      "RIG.json");
  const RigConfig two = SelectCameras(rig, SplitCameraList("cam02,cam00"));
  ASSERT_EQ(two.cameras.size(), 2u);
  EXPECT_EQ(two.cameras[0].name, "cam02");
  EXPECT_EQ(two.cameras[1].id, "a");
  EXPECT_EQ(SelectCameras(rig, {}).cameras.size(), 3u);
  ExpectInputError(
      [&] { SelectCameras(rig, {"cam07"}); },
      "--cameras: 'cam07' is not a camera of RIG.json (it has cam00, cam01, cam02)");
  ExpectInputError([] { SplitCameraList("cam00,,cam01"); }, "empty name");
}

}  // namespace
}  // namespace studio4d::acquire
