// GTSAM's GenericProjectionFactor with body_P_sensor, the estimator's reprojection factor with
// the extrinsic fixed (start_priors.h ProjectionFactor): Jacobians against numerical
// differentiation.
#include <gtest/gtest.h>
#include <gtsam/geometry/Cal3_S2.h>
#include <gtsam/inference/Symbol.h>
#include "factor_jacobians.h"

#include "hvio/backend/start_priors.h"
#include "sim_scenario.h"

using hvio::backend::L;
using hvio::backend::X;

TEST(ProjectionFactor, JacobiansMatchNumerical) {
  hvio::testing::Scenario sc;
  const auto rig = sc.rig();
  gtsam::Cal3_S2::shared_ptr K(new gtsam::Cal3_S2(400, 400, 0, 320, 240));
  hvio::backend::ProjectionFactor proj(gtsam::Point2(300, 250), gtsam::noiseModel::Isotropic::Sigma(2, 1.0), X(0), L(0),
                                       K, rig.cameras[0].T_b_c);
  gtsam::Values v;
  v.insert(X(0), sc.pose(0));
  v.insert(L(0), gtsam::Point3(2.0, 0.1, -2.0));
  EXPECT_TRUE(hvio::testing::factorJacobiansMatchNumerical("ProjectionFactor", proj, v, 1e-6, 1e-5));
  // The residual is the pixel error of the camera's projection.
  const gtsam::PinholeCamera<gtsam::Cal3_S2> cam(sc.pose(0).compose(rig.cameras[0].T_b_c), *K);
  EXPECT_LT((proj.unwhitenedError(v) - (cam.project(gtsam::Point3(2.0, 0.1, -2.0)) - gtsam::Point2(300, 250))).norm(),
            1e-9);
}
