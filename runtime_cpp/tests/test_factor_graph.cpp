// Foundation acceptance 2: a small visual-inertial factor graph with CombinedImuFactor,
// reprojection factors (Huber + reliability-scaled sigma, method.md M2/M3) and an
// IncrementalFixedLagSmoother, solved from perturbed initial values; the estimate must
// return to the known trajectory.
#include <gtest/gtest.h>
#include <gtsam/geometry/Cal3_S2.h>
#include <gtsam/inference/Symbol.h>
#include <gtsam/nonlinear/NonlinearFactorGraph.h>
#include <gtsam/nonlinear/Values.h>
#include <gtsam/slam/PriorFactor.h>
#include <gtsam/slam/ProjectionFactor.h>

#include <cmath>

#include "hvio/backend/gtsam_compat.h"
#include "hvio/backend/imu_preintegration.h"

using gtsam::symbol_shorthand::B;
using gtsam::symbol_shorthand::L;
using gtsam::symbol_shorthand::V;
using gtsam::symbol_shorthand::X;

namespace {

// Known motion: constant world acceleration, constant yaw rate (w = world, b = body).
constexpr double kYawRate = 0.3;                // rad/s
const gtsam::Vector3 kAccel_w(0.1, 0.2, 0.05);  // m/s^2
const gtsam::Vector3 kVel0_w(0.5, 0.0, 0.0);    // m/s
const gtsam::Vector3 kGravity_w(0, 0, -9.81);

gtsam::Pose3 truePose(double t) {
  return gtsam::Pose3(gtsam::Rot3::Rz(kYawRate * t), kVel0_w * t + 0.5 * kAccel_w * t * t);
}
gtsam::Vector3 trueVel(double t) { return kVel0_w + kAccel_w * t; }

}  // namespace

TEST(FactorGraph, ImuVisualFixedLagRecoversKnownTrajectory) {
  hvio::backend::ImuNoiseOptions noise;
  auto params = hvio::backend::makePreintegrationParams(noise);
  const gtsam::imuBias::ConstantBias zero_bias;

  // Camera looks along body +x: optical z = body x, optical x = -body y, optical y = -body z.
  const gtsam::Pose3 T_b_c(gtsam::Rot3(gtsam::Matrix3((gtsam::Matrix3() << 0, 0, 1, -1, 0, 0, 0, -1, 0).finished())),
                           gtsam::Point3(0.1, 0.0, 0.0));
  gtsam::Cal3_S2::shared_ptr K(new gtsam::Cal3_S2(400.0, 400.0, 0.0, 320.0, 240.0));
  std::vector<gtsam::Point3> landmarks_w;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j) landmarks_w.emplace_back(8.0 + 0.5 * (i % 2), -2.0 + i, -1.5 + j);

  const double reliability_w = 0.8;  // one weight for all: sigma_px / sqrt(w)
  auto pixel_noise =
      gtsam::noiseModel::Robust::Create(gtsam::noiseModel::mEstimator::Huber::Create(1.345),
                                        gtsam::noiseModel::Isotropic::Sigma(2, 1.0 / std::sqrt(reliability_w)));

  const double lag_s = 1.0;
  gtsam::ISAM2Params isam_params;
  isam_params.relinearizeThreshold = 1e-6;  // relinearise everything: we test convergence
  isam_params.relinearizeSkip = 1;
  gtsam::IncrementalFixedLagSmoother smoother(lag_s, isam_params);

  const double kf_dt = 0.5, imu_dt = 1.0 / 200.0;
  const int n_kf = 6;
  for (int k = 0; k < n_kf; ++k) {
    const double t = k * kf_dt;
    gtsam::NonlinearFactorGraph graph;
    gtsam::Values initial;
    gtsam::FixedLagSmoother::KeyTimestampMap stamps;
    // Perturbed initial guess: 5 cm and ~1 deg off.
    initial.insert(X(k), truePose(t).compose(
                             gtsam::Pose3(gtsam::Rot3::RzRyRx(0.01, -0.015, 0.02), gtsam::Point3(0.05, -0.04, 0.03))));
    initial.insert(V(k), gtsam::Vector3(trueVel(t) + gtsam::Vector3(0.05, 0.02, -0.03)));
    initial.insert(B(k), zero_bias);
    stamps[X(k)] = stamps[V(k)] = stamps[B(k)] = t;
    if (k == 0) {
      graph.addPrior(X(0), truePose(0), gtsam::noiseModel::Isotropic::Sigma(6, 1e-4));
      graph.addPrior(V(0), trueVel(0), gtsam::noiseModel::Isotropic::Sigma(3, 1e-4));
      graph.addPrior(B(0), zero_bias, gtsam::noiseModel::Isotropic::Sigma(6, 1e-3));
    } else {
      gtsam::PreintegratedCombinedMeasurements pim(params, zero_bias);
      for (double s = t - kf_dt; s < t - 1e-9; s += imu_dt) {
        // Sampled at the step start, as GTSAM rotates each reading by the rotation at the
        // start of its step: the world acceleration is constant, so integration is exact.
        const gtsam::Rot3 R_w_b = truePose(s).rotation();
        pim.integrateMeasurement(R_w_b.unrotate(kAccel_w - kGravity_w), gtsam::Vector3(0, 0, kYawRate), imu_dt);
      }
      graph.emplace_shared<gtsam::CombinedImuFactor>(X(k - 1), V(k - 1), X(k), V(k), B(k - 1), B(k), pim);
    }
    // Landmarks enter with the second keyframe, when two views constrain their depth; the
    // first keyframe's observations are added then.
    for (int j = (k == 1 ? 0 : k); k >= 1 && j <= k; ++j) {
      const double tj = j * kf_dt;
      const gtsam::PinholeCamera<gtsam::Cal3_S2> cam(truePose(tj).compose(T_b_c), *K);
      for (size_t l = 0; l < landmarks_w.size(); ++l) {
        graph.emplace_shared<gtsam::GenericProjectionFactor<gtsam::Pose3, gtsam::Point3, gtsam::Cal3_S2>>(
            cam.project(landmarks_w[l]), pixel_noise, X(j), L(l), K, T_b_c);
        if (k == 1 && j == 0) initial.insert(L(l), gtsam::Point3(landmarks_w[l] + gtsam::Point3(0.2, -0.1, 0.15)));
        stamps[L(l)] = t;  // landmarks stay in the window while they are observed
      }
    }
    smoother.update(graph, initial, stamps);
    for (int it = 0; it < 3; ++it) smoother.update();  // more iSAM2 relinearisation steps
  }

  const double t_last = (n_kf - 1) * kf_dt;
  const auto pose = smoother.calculateEstimate<gtsam::Pose3>(X(n_kf - 1));
  const auto vel = smoother.calculateEstimate<gtsam::Vector3>(V(n_kf - 1));
  EXPECT_LT((pose.translation() - truePose(t_last).translation()).norm(), 1e-5);
  EXPECT_LT(gtsam::Rot3::Logmap(pose.rotation().between(truePose(t_last).rotation())).norm(), 1e-6);
  EXPECT_LT((vel - trueVel(t_last)).norm(), 1e-5);
  // Keyframes older than the lag have been marginalised out of the smoother.
  EXPECT_FALSE(smoother.getFactors().keys().exists(X(0)));
  EXPECT_TRUE(smoother.calculateEstimate().exists(X(n_kf - 1)));
  const auto lm = smoother.calculateEstimate<gtsam::Point3>(L(0));
  EXPECT_LT((lm - landmarks_w[0]).norm(), 1e-4);
}
