// Image decoding (core::DecodeImage: PNG through libpng, the rest through
// OpenCV) and the readers built on it, on arbitrary bytes.
#include <opencv2/core.hpp>

#include "fuzz/fuzz_util.h"
#include "studio4d/core/file_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace studio4d;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  fuzz::Expect([&] {
    const cv::Mat m = core::DecodeImage(bytes, "fuzz.img");
    if (m.empty()) throw std::logic_error("DecodeImage returned an empty image");
  });
  const auto path = fuzz::WriteInput("img", data, size);
  fuzz::Expect([&] { core::ReadColorImage(path); });
  fuzz::Expect([&] { core::ReadGrayImage(path); });
  return fuzz::Expect([&] { core::ReadImageAsGray(path); });
}
