// ExtrinsicProjectionFactor (backend/extrinsic_projection_factor.h): the reprojection factor with
// the camera-IMU extrinsic T_b_c0 as a variable, for both cameras (the second through the fixed
// baseline); Jacobians against numerical differentiation, and at the calibrated mount it equals
// GTSAM's projection factor.
#include <gtest/gtest.h>
#include <gtsam/base/TestableAssertions.h>
#include <gtsam/geometry/Cal3_S2.h>
#include "factor_jacobians.h"

#include "hvio/backend/extrinsic_projection_factor.h"
#include "hvio/backend/start_priors.h"
#include "sim_scenario.h"

using hvio::backend::E;
using hvio::backend::L;
using hvio::backend::X;

TEST(ExtrinsicProjectionFactor, JacobiansMatchNumericalAndGtsamAtTheCalibration) {
  hvio::testing::Scenario sc;
  const auto rig = sc.rig();
  gtsam::Cal3_S2::shared_ptr K(new gtsam::Cal3_S2(400, 400, 0, 320, 240));
  const auto noise = gtsam::noiseModel::Isotropic::Sigma(2, 1.0);
  gtsam::Values v;
  v.insert(X(0), sc.pose(0));
  v.insert(L(0), gtsam::Point3(2.0, 0.1, -2.0));
  v.insert(E(0), rig.cameras[0].T_b_c.compose(
                     gtsam::Pose3(gtsam::Rot3::RzRyRx(0.02, -0.01, 0.03), gtsam::Point3(0.01, 0.02, -0.01))));
  for (int cam = 0; cam < 2; ++cam) {
    hvio::backend::ExtrinsicProjectionFactor f(gtsam::Point2(300, 250), noise, X(0), E(0), L(0), K,
                                               rig.cameras[0].T_b_c.between(rig.cameras[cam].T_b_c));
    EXPECT_TRUE(hvio::testing::factorJacobiansMatchNumerical("ExtrinsicProjectionFactor", f, v, 1e-6, 1e-5))
        << "camera " << cam;
  }
  gtsam::Values at_calibration = v;
  at_calibration.update(E(0), rig.cameras[0].T_b_c);
  const hvio::backend::ProjectionFactor proj(gtsam::Point2(300, 250), noise, X(0), L(0), K, rig.cameras[0].T_b_c);
  const hvio::backend::ExtrinsicProjectionFactor f0(gtsam::Point2(300, 250), noise, X(0), E(0), L(0), K);
  EXPECT_TRUE(gtsam::assert_equal(proj.unwhitenedError(at_calibration), f0.unwhitenedError(at_calibration), 1e-9));
}
