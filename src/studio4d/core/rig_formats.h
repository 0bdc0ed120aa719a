// Calibration files written by other tools, read into a Rig: Middlebury
// multi-view *_par.txt (K R t per image), COLMAP's text model (cameras.txt +
// images.txt), OpenCV's stereoCalibrate output (one or two YAML/XML files),
// plus the formats of rig.h, behind one entry point that recognises the
// format when the user does not name it. Every reader validates what it read
// with ValidateImportedRig (rig.h): rotations orthogonal only to the printed
// digits are repaired with a warning, anything worse is an InputError naming
// the file and the camera.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "studio4d/core/rig.h"

namespace studio4d::core {

enum class CalibFormat {
  kAuto,
  kCalibJson,
  kPMatrices,
  kMiddlebury,
  kColmap,
  kOpenCvYaml,
  kOpenCvStereo
};

// "auto", "calib-json", "pmatrices", "middlebury", "colmap", "opencv-yaml",
// "opencv-stereo".
const char* CalibFormatName(CalibFormat format);
// InputError listing the names on anything else.
CalibFormat ParseCalibFormat(const std::string& name);

struct CalibImportOptions {
  CalibFormat format = CalibFormat::kAuto;
  // Image size for formats that carry none (P matrices, Middlebury without
  // its images beside the file, stereo YAML without image_width/height); 0
  // when unknown.
  int width = 0;
  int height = 0;
  // P matrices: mirror a left-handed world in x (see rig.h).
  bool mirror_left_handed = true;
  // OpenCV single-camera YAML: the camera's name (default: the file's stem).
  std::string camera_name;
  // OpenCV stereo: names of the first and the second camera.
  std::string stereo_names[2] = {"left", "right"};
};

struct CalibImport {
  Rig rig;
  CalibFormat format = CalibFormat::kAuto;  // the format read
  bool mirrored_x = false;                  // P matrices only (rig.h)
};

// The format of `inputs` from names and contents. InputError that lists the
// formats when nothing fits.
CalibFormat SniffCalibFormat(const std::vector<std::filesystem::path>& inputs);

// Reads `inputs` in options.format (sniffed when kAuto). Inputs: one file, or
// for COLMAP its folder (or cameras.txt and images.txt), for OpenCV stereo one
// or two files (e.g. stereo_calib's intrinsics.yml and extrinsics.yml).
CalibImport ImportCalibration(const std::vector<std::filesystem::path>& inputs,
                              const CalibImportOptions& options);

// Middlebury *_par.txt: line 1 the count N, then N lines
// "NAME.png k11 k12 k13 k21 k22 k23 k31 k32 k33 r11 ... r33 t1 t2 t3" with
// x = K (R X + t). Camera names are NAME without its extension. The image
// size comes from width/height when > 0, else from the image NAME beside the
// file; InputError when neither is there.
Rig ReadMiddleburyPar(const std::filesystem::path& path, int width = 0, int height = 0);

// COLMAP text model: `dir`/cameras.txt ("ID MODEL W H PARAMS...": PINHOLE,
// SIMPLE_PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, and FULL_OPENCV with k4..k6
// zero) and `dir`/images.txt ("ID QW QX QY QZ TX TY TZ CAMERA_ID NAME", then
// a line of 2D points). One camera per image, named NAME without extension
// ('/' turned into '_'). COLMAP puts pixel centres at half-integers, so cx
// and cy move by -0.5 (calib/export.h writes the inverse).
Rig ReadColmapText(const std::filesystem::path& dir);

// OpenCV stereo calibration: the first camera at the origin, the second at
// R, T (x2 = R x1 + T). Keys M1/K1/cameraMatrix1, D1/distCoeffs1, M2/K2/
// cameraMatrix2, D2/distCoeffs2, R, T, and the image size as image_width/
// image_height, imageSize [w, h], or width/height from the options. The keys
// may be spread over several files.
Rig ReadOpenCvStereo(const std::vector<std::filesystem::path>& paths,
                     const CalibImportOptions& options);

}  // namespace studio4d::core
