// `studio4d extract`: a raw recording to a capture folder, see
// acquire/extract.h.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/acquire/extract.h"
#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"

namespace studio4d::cli {

int RunExtract(int argc, char** argv) {
  CLI::App app(
      "Extract colour images from a raw recording into a capture folder: frames matched "
      "across cameras to the nearest common trigger tick by their timestamps, debayered, "
      "white-balanced per camera; writes CAPTURE/capture.json, CAPTURE/<kind>/<cam>/"
      "NNNNNN.png and CAPTURE/sync_<kind>.json (docs/acquisition.md).",
      "extract");
  acquire::ExtractOptions options;
  std::string raw, out, debayer = "ea", wb = "rig", clock = "camera";
  app.add_option("--raw", raw, "the recording (studio4d record --out)")->required();
  app.add_option("--out", out, "capture folder to write into")->required();
  app.add_option("--kind", options.kind, "frames, background or calibration")
      ->capture_default_str();
  app.add_option("--debayer", debayer, "bilinear, ea (edge-aware) or vng")
      ->capture_default_str();
  app.add_option("--white-balance", wb,
                 "rig (RIG.json's gains), gray-world (per camera over the take) or none")
      ->capture_default_str();
  app.add_option("--clock", clock, "timestamps to synchronise by: camera or host")
      ->capture_default_str();
  app.add_option("--sync-tolerance", options.sync.tolerance,
                 "largest distance of a frame from its tick, as a fraction of the period")
      ->capture_default_str();
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  options.raw_dir = raw;
  options.out_dir = out;
  options.debayer = acquire::ParseDebayer(debayer);
  options.white_balance = acquire::ParseWhiteBalance(wb);
  if (clock != "camera" && clock != "host") {
    ThrowInputError("--clock: '{}' is neither camera nor host", clock);
  }
  options.sync.clock = clock == "camera" ? acquire::SyncOptions::Clock::kCamera
                                         : acquire::SyncOptions::Clock::kHost;
  const acquire::ExtractReport report = acquire::Extract(options);
  for (const std::string& miss : report.misses) spdlog::warn("{}", miss);
  double worst = 0;
  for (const auto& c : report.sync.cameras) worst = std::max(worst, c.max_residual_s);
  spdlog::info(
      "{} instants, {} written, {} dropped (some camera missed them); cameras "
      "within {:.2f} ms of their ticks",
      report.instants, report.written, report.dropped, worst * 1e3);
  spdlog::info("wrote {}/{} ({} cameras) and {}/sync_{}.json", out, options.kind,
               report.cameras.size(), out, options.kind);
  return 0;
}

}  // namespace studio4d::cli
