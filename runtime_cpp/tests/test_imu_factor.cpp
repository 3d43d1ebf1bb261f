// GTSAM's CombinedImuFactor as the estimator builds it (backend/imu_preintegration.h's
// parameters, the scenario's IMU): Jacobians against numerical differentiation.
#include <gtest/gtest.h>
#include <gtsam/inference/Symbol.h>
#include "factor_jacobians.h"

#include "sim_scenario.h"

using gtsam::symbol_shorthand::B;
using gtsam::symbol_shorthand::V;
using gtsam::symbol_shorthand::X;

TEST(CombinedImuFactor, JacobiansMatchNumerical) {
  hvio::testing::Scenario sc;
  auto params = hvio::backend::makePreintegrationParams(hvio::backend::ImuNoiseOptions{});
  gtsam::PreintegratedCombinedMeasurements pim(params, gtsam::imuBias::ConstantBias());
  for (int i = 0; i < 100; ++i) {  // 0.5 s at 200 Hz
    gtsam::Vector3 f, w;
    sc.imu(0.005 * i, &f, &w);
    pim.integrateMeasurement(f, w, 0.005);
  }
  gtsam::CombinedImuFactor imu(X(0), V(0), X(1), V(1), B(0), B(1), pim);
  gtsam::Values v;
  v.insert(X(0), sc.pose(0));
  v.insert(V(0), gtsam::Vector3(sc.velocity(0)));
  v.insert(X(1), sc.pose(0.5).compose(gtsam::Pose3(gtsam::Rot3::Rz(0.01), gtsam::Point3(0.01, 0, 0))));
  v.insert(V(1), gtsam::Vector3(sc.velocity(0.5)));
  v.insert(B(0), gtsam::imuBias::ConstantBias(gtsam::Vector3(0.01, 0, 0), gtsam::Vector3(0, 0.001, 0)));
  v.insert(B(1), gtsam::imuBias::ConstantBias());
  EXPECT_TRUE(hvio::testing::factorJacobiansMatchNumerical("CombinedImuFactor", imu, v, 1e-5, 1e-5));
  // At the true states and zero bias the scenario's readings integrate exactly: the rotation and
  // velocity residuals vanish (the position's holds the zero-order hold's error, under a mm).
  gtsam::Values truth = v;
  truth.update(X(1), sc.pose(0.5));
  truth.update(B(0), gtsam::imuBias::ConstantBias());
  const gtsam::Vector r = imu.unwhitenedError(truth);
  EXPECT_LT(r.segment<3>(0).norm(), 1e-6);
  EXPECT_LT(r.segment<3>(6).norm(), 1e-6);
  EXPECT_LT(r.segment<3>(3).norm(), 1e-3);
  // The perturbed X(1) of the Jacobian test is 1 cm and 0.01 rad off: the residual sees it.
  EXPECT_GT(imu.unwhitenedError(v).segment<3>(0).norm(), 5e-3);
}
