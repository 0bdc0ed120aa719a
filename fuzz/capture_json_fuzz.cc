// capture.json (capture::OpenCapture on a folder holding only it).
#include "fuzz/fuzz_util.h"
#include "studio4d/capture/capture.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace studio4d;
  std::filesystem::create_directories(fuzz::WorkDir() / "capture");
  fuzz::WriteInput("capture/capture.json", data, size);
  capture::OpenCaptureOptions options;
  options.check_all_sizes = false;
  return fuzz::Expect(
      [&] { capture::OpenCapture(fuzz::WorkDir() / "capture", options); });
}
