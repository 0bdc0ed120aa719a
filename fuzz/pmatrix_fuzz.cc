// P-matrix lists (core::ReadPMatrixList) on arbitrary bytes.
#include "fuzz/fuzz_util.h"
#include "studio4d/core/rig.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace studio4d;
  const auto path = fuzz::WriteInput("ps.txt", data, size);
  core::PMatrixImportOptions options;
  options.width = 720;
  options.height = 576;
  return fuzz::Expect([&] { core::ReadPMatrixList(path, options); });
}
