// Exports of a calibrated rig to other tools' formats, so that a rig
// calibrated here (Zhang 2000 intrinsics, bundle-adjusted poses) can be taken
// to OpenCV programs, COLMAP or OpenMVS.
//  - OpenCV FileStorage YAML, one file per camera: image_width, image_height,
//    camera_matrix, distortion_coefficients (k1 k2 p1 p2 k3), R and t
//    (cam_from_world); core::ReadOpenCvYaml reads it back.
//  - COLMAP text model: cameras.txt, images.txt and an empty points3D.txt.
//    COLMAP puts the centre of the top-left pixel at (0.5, 0.5) where OpenCV
//    and studio4d put it at (0, 0), so cx and cy gain 0.5. Distortion goes
//    out as the OPENCV model (k1 k2 p1 p2) when k3 is zero and as
//    FULL_OPENCV (k1 k2 p1 p2 k3 k4 k5 k6 with k4..k6 = 0, the same
//    polynomial) otherwise. images.txt holds cam_from_world as a quaternion
//    (QW QX QY QZ) and translation, COLMAP's convention too.
#pragma once

#include <filesystem>
#include <string>

#include "studio4d/core/rig.h"

namespace studio4d::calib {

// Writes <dir>/<camera>.yml for every camera (atomically each).
void WriteOpenCvYaml(const core::Rig& rig, const std::filesystem::path& dir);

struct ColmapExportOptions {
  // Image name of each camera in images.txt; "{camera}" is replaced by the
  // camera name. Default "{camera}.png": one image per camera, e.g. a frame
  // of the take copied as cam00.png, cam01.png, ...
  std::string image_name = "{camera}.png";
  void Check() const;
};
// Writes <dir>/cameras.txt, images.txt, points3D.txt (atomically each).
void WriteColmapText(const core::Rig& rig, const std::filesystem::path& dir,
                     const ColmapExportOptions& options = {});

}  // namespace studio4d::calib
