// The viewer's scene.json (view::Compose, one moment) on arbitrary bytes,
// next to a fixed two-frame result folder "take" that a scene may place.
#include "fuzz/fuzz_util.h"
#include "fuzz/result_fixture.h"
#include "studio4d/view/compose.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace studio4d;
  static const std::filesystem::path dir = [] {
    const auto d = fuzz::WorkDir() / "scene";
    fuzz::WriteResultFolder(d / "take", 2);
    return d;
  }();
  fuzz::WriteInput("scene/scene.json", data, size);
  view::ComposeOptions options;
  options.scene_path = dir / "scene.json";
  options.out_path = dir / "out.glb";
  options.frame = 3;  // t = 0.12 s: offsets and speeds pick the frame
  return fuzz::Expect([&] { view::Compose(options); });
}
