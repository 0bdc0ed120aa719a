// `studio4d make-capture`: a capture folder from a data set's images (one per
// camera) and optional masks, see capture/make_capture.h.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "studio4d/capture/make_capture.h"
#include "studio4d/cli/commands.h"
#include "studio4d/core/error.h"

namespace studio4d::cli {

int RunMakeCapture(int argc, char** argv) {
  CLI::App app(
      "Make a capture folder from a folder with one image per camera (turntable and "
      "multi-view data sets) and, optionally, masks under any names: writes "
      "OUT/capture.json, OUT/frames/<camera>/000000.<ext> (links to the images) and "
      "OUT/masks/<camera>/000000.png. Cameras and their order come from --calib.",
      "make-capture");
  capture::MakeCaptureOptions options;
  std::string images, calib, masks, out;
  app.add_option("--images", images, "folder of the images, one per camera")->required();
  app.add_option("--calib", calib, "calib.json naming the cameras (import-calib)")
      ->required();
  app.add_option("--masks", masks, "folder of masks, one per camera (optional)");
  app.add_option("--image-pattern", options.image_pattern,
                 "image file names, e.g. 'view_{index1:02d}.jpg' ({camera}, {index} "
                 "0-based, {index1} 1-based); default: named like the cameras");
  app.add_option("--mask-pattern", options.mask_pattern,
                 "mask file names, e.g. 'mask_{index:03d}.png' or '{camera}_mask.png'; "
                 "default: named like the cameras");
  app.add_flag("--copy", options.copy, "copy the images instead of linking them");
  app.add_option("--fps", options.fps, "frame rate written to capture.json")
      ->capture_default_str();
  app.add_option("--out", out, "capture folder to write")->required();
  if (const int code = ParseCommandLine(app, argc, argv); code >= 0) return code;
  options.images_dir = images;
  options.calib_path = calib;
  options.masks_dir = masks;
  options.out_dir = out;
  const capture::MakeCaptureReport report = capture::MakeCapture(options);
  spdlog::info("wrote {} ({} cameras{})", out, report.cameras.size(),
               report.masks ? ", with masks" : "");
  return 0;
}

}  // namespace studio4d::cli
