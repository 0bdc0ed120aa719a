// calib.json (core::CalibFromJsonString) on arbitrary bytes.
#include "fuzz/fuzz_util.h"
#include "studio4d/core/rig.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace studio4d;
  const std::string text(reinterpret_cast<const char*>(data), size);
  return fuzz::Expect([&] { core::CalibFromJsonString(text, "fuzz.json"); });
}
