// `studio4d cameras`: the GigE Vision cameras on the network, see
// acquire/aravis_camera.h.
#include <cstdio>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <CLI/CLI.hpp>

#include "studio4d/acquire/aravis_camera.h"
#include "studio4d/cli/commands.h"

namespace studio4d::cli {

int RunCameras(int argc, char** argv) {
  CLI::App app(
      "List the GigE Vision (and USB3 Vision) cameras found on every network interface: "
      "device id, vendor, model, serial, address, sensor size and pixel formats. Any of "
      "id, address or serial goes into RIG.json's \"id\".",
      "cameras");
  bool quick = false;
  app.add_flag("--no-open", quick, "list only; do not open each camera for its formats");
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  const auto devices = acquire::ListCameras(!quick);
  if (devices.empty()) {
    std::printf(
        "no cameras found (check the network interface and firewall: GigE Vision "
        "discovery is UDP port 3956)\n");
    return 1;
  }
  for (const auto& d : devices) {
    std::printf("%s\n", d.id.c_str());
    std::printf("  vendor %s, model %s, serial %s, address %s (%s)\n", d.vendor.c_str(),
                d.model.c_str(), d.serial.c_str(), d.address.c_str(), d.protocol.c_str());
    if (!d.open_error.empty()) {
      std::printf("  cannot open: %s\n", d.open_error.c_str());
    } else if (!quick) {
      std::printf("  sensor %dx%d, pixel formats %s\n", d.sensor_width, d.sensor_height,
                  fmt::format("{}", fmt::join(d.pixel_formats, ", ")).c_str());
    }
  }
  return 0;
}

}  // namespace studio4d::cli
