// OpenCV FileStorage YAML, one camera (core::ReadOpenCvYaml) and a stereo
// pair (the opencv-stereo reader), on arbitrary bytes.
#include "fuzz/fuzz_util.h"
#include "studio4d/core/rig.h"
#include "studio4d/core/rig_formats.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace studio4d;
  const auto path = fuzz::WriteInput("camera.yml", data, size);
  fuzz::Expect([&] { core::ReadOpenCvYaml(path, "cam"); });
  core::CalibImportOptions options;
  options.width = 640;
  options.height = 480;
  return fuzz::Expect([&] { core::ReadOpenCvStereo({path}, options); });
}
