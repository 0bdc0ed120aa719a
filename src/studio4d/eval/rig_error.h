// Calibration error against a true rig: the figures issue bars are written in
// (focal length in %, principal point in px, camera centre in mm, rotation in
// degrees), per camera and worst over the rig.
#pragma once

#include <string>
#include <vector>

#include "studio4d/core/rig.h"

namespace studio4d::eval {

struct CameraError {
  std::string name;
  double focal_rel = 0;     // max(|fx - fx*| / fx*, |fy - fy*| / fy*)
  double principal_px = 0;  // |c - c*|
  double centre_m = 0;      // |C - C*| in the world frame
  double rotation_deg = 0;  // angle of R R*^T
};

struct RigError {
  std::vector<CameraError> cameras;
  CameraError worst;  // the maximum of each column (name empty)
  std::string Table() const;
};

// Cameras are matched by name; InputError if one of `truth` is missing from
// `estimate`.
RigError CompareRigs(const core::Rig& estimate, const core::Rig& truth);

}  // namespace studio4d::eval
