// The other calibration formats of core/rig_formats on arbitrary bytes:
// Middlebury *_par.txt, and a COLMAP text model whose cameras.txt and
// images.txt are the input's two halves around the first "\n==\n".
#include "fuzz/fuzz_util.h"
#include "studio4d/core/rig_formats.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace studio4d;
  const auto par = fuzz::WriteInput("x_par.txt", data, size);
  fuzz::Expect([&] { core::ReadMiddleburyPar(par, 640, 480); });
  const std::string text(reinterpret_cast<const char*>(data), size);
  const size_t cut = text.find("\n==\n");
  const std::string cameras = text.substr(0, cut);
  const std::string images = cut == std::string::npos ? "" : text.substr(cut + 4);
  const auto dir = fuzz::WorkDir() / "colmap";
  std::filesystem::create_directories(dir);
  fuzz::WriteInput("colmap/cameras.txt", reinterpret_cast<const uint8_t*>(cameras.data()),
                   cameras.size());
  fuzz::WriteInput("colmap/images.txt", reinterpret_cast<const uint8_t*>(images.data()),
                   images.size());
  fuzz::Expect([&] { core::ReadColmapText(dir); });
  // And the sniffer, which reads every kind.
  return fuzz::Expect([&] { core::SniffCalibFormat({par}); });
}
