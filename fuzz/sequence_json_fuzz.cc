// A result folder's sequence.json (read by view::Compose) on arbitrary
// bytes, placed by a fixed scene; the folder's meshes/ holds two frames.
#include <fstream>

#include "fuzz/fuzz_util.h"
#include "fuzz/result_fixture.h"
#include "studio4d/view/compose.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace studio4d;
  static const std::filesystem::path dir = [] {
    const auto d = fuzz::WorkDir() / "sequence";
    fuzz::WriteResultFolder(d / "take", 2);
    std::ofstream(d / "scene.json")
        << R"({"format": "studio4d-scene", "version": 1, "environment": {"floor": false},
              "instances": [{"sequence": "take"},
                            {"sequence": "take", "time_offset": 0.04, "speed": 0.5}]})";
    return d;
  }();
  fuzz::WriteInput("sequence/take/sequence.json", data, size);
  view::ComposeOptions options;
  options.scene_path = dir / "scene.json";
  options.out_path = dir / "out.glb";
  options.frame = 1;
  return fuzz::Expect([&] { view::Compose(options); });
}
