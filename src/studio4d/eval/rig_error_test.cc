// Tests of the calibration error figures.
#include "studio4d/eval/rig_error.h"

#include <gtest/gtest.h>

#include "studio4d/core/test_util.h"

namespace studio4d::eval {
namespace {

core::Rig OneCamera() {
  core::Rig rig;
  core::Camera c;
  c.name = "cam00";
  c.width = 400;
  c.height = 300;
  c.K << 250, 0, 200, 0, 250, 150, 0, 0, 1;
  const Eigen::Vector3d centre(2.5, 0, 2.3);
  c.R = core::LookAtRotation(centre, {0, 0, 1});
  c.t = -c.R * centre;
  rig.cameras.push_back(c);
  return rig;
}

TEST(RigError, MeasuresEachFigure) {
  const core::Rig truth = OneCamera();
  core::Rig estimate = truth;
  core::Camera& e = estimate.cameras[0];
  e.K(0, 0) *= 1.002;
  e.K(1, 2) += 0.6;
  const Eigen::Vector3d centre =
      truth.cameras[0].CentreInWorld() + Eigen::Vector3d(0, 0.003, 0.004);
  e.R = core::RotationFromAngleAxis(Eigen::Vector3d(0, 0, 0.05 * M_PI / 180)) *
        truth.cameras[0].R;
  e.t = -e.R * centre;
  const RigError err = CompareRigs(estimate, truth);
  ASSERT_EQ(err.cameras.size(), 1u);
  EXPECT_NEAR(err.worst.focal_rel, 0.002, 1e-9);
  EXPECT_NEAR(err.worst.principal_px, 0.6, 1e-9);
  EXPECT_NEAR(err.worst.centre_m, 0.005, 1e-9);
  EXPECT_NEAR(err.worst.rotation_deg, 0.05, 1e-6);
  EXPECT_NE(err.Table().find("worst"), std::string::npos);
  core::ExpectInputError([&] { CompareRigs(core::Rig{}, truth); }, "cam00");
}

}  // namespace
}  // namespace studio4d::eval
