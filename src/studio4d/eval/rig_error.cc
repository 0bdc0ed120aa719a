// Calibration error against a true rig.
#include "studio4d/eval/rig_error.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "studio4d/core/error.h"

namespace studio4d::eval {

RigError CompareRigs(const core::Rig& estimate, const core::Rig& truth) {
  RigError out;
  for (const core::Camera& t : truth.cameras) {
    const int index = estimate.Find(t.name);
    if (index < 0)
      ThrowInputError("camera '{}' of the truth is not in the estimated rig", t.name);
    const core::Camera& e = estimate.cameras[index];
    CameraError c;
    c.name = t.name;
    c.focal_rel =
        std::max(std::abs(e.fx() - t.fx()) / t.fx(), std::abs(e.fy() - t.fy()) / t.fy());
    c.principal_px = std::hypot(e.cx() - t.cx(), e.cy() - t.cy());
    c.centre_m = (e.CentreInWorld() - t.CentreInWorld()).norm();
    c.rotation_deg = core::RotationAngleDeg(e.R, t.R);
    out.worst.focal_rel = std::max(out.worst.focal_rel, c.focal_rel);
    out.worst.principal_px = std::max(out.worst.principal_px, c.principal_px);
    out.worst.centre_m = std::max(out.worst.centre_m, c.centre_m);
    out.worst.rotation_deg = std::max(out.worst.rotation_deg, c.rotation_deg);
    out.cameras.push_back(c);
  }
  return out;
}

std::string RigError::Table() const {
  std::string s = fmt::format("{:<8} {:>9} {:>9} {:>10} {:>9}\n", "camera", "focal %",
                              "pp px", "centre mm", "rot deg");
  auto row = [&](const CameraError& c, const std::string& name) {
    s += fmt::format("{:<8} {:>9.3f} {:>9.2f} {:>10.2f} {:>9.4f}\n", name,
                     100 * c.focal_rel, c.principal_px, 1e3 * c.centre_m, c.rotation_deg);
  };
  for (const CameraError& c : cameras) row(c, c.name);
  row(worst, "worst");
  return s;
}

}  // namespace studio4d::eval
