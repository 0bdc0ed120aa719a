// A capture folder from a data set that is not one: a folder with one image
// per camera (turntable and multi-view data sets such as Middlebury's or
// Oxford's), optionally masks under any names, and the calibration that names
// the cameras. The result is what every stage reads (capture.h):
//
//   capture.json              the cameras in calibration order
//   frames/<cam>/000000.<ext> a symbolic link to the image (or a copy)
//   masks/<cam>/000000.png    the masks, binarised to 0/255, when given
//
// so `reconstruct --masks CAPTURE/masks` (and `segment` with a method that
// needs no background plates) run on it unchanged.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace studio4d::capture {

struct MakeCaptureOptions {
  std::filesystem::path images_dir;  // one image per camera
  std::filesystem::path calib_path;  // calib.json: the cameras and their sizes
  std::filesystem::path masks_dir;   // optional
  std::filesystem::path out_dir;     // the capture folder to write
  // File names in images_dir and masks_dir, as fmt/Python format strings with
  // {camera} (the camera's name), {index} (its 0-based position in the
  // calibration) and {index1} (1-based), e.g. "mask_{index:03d}.png". Empty:
  // the file whose name without extension is the camera's name (any image
  // extension).
  std::string image_pattern;
  std::string mask_pattern;
  // Copy the images instead of linking them (for a capture that must
  // survive the data set's folder). Default false.
  bool copy = false;
  double fps = 25.0;
};

struct MakeCaptureReport {
  std::vector<std::string> cameras;
  bool masks = false;
};

// InputError naming the camera when an image or mask is missing, unreadable,
// or of another size than the calibration says; when out_dir exists and is
// not a capture this function made. Nothing is left behind on error (the
// folder is built beside out_dir and renamed into place).
MakeCaptureReport MakeCapture(const MakeCaptureOptions& options);

}  // namespace studio4d::capture
