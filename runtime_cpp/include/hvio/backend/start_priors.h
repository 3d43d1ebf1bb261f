// What the estimator's graphs share: the variable keys, the reprojection factor with a fixed
// extrinsic, the priors a start puts on its first state (the smoother's anchor and the mono
// start-up alignment's batch fit), and how a solver's failure is reported.
#pragma once

#include <gtsam/geometry/Cal3_S2.h>
#include <gtsam/geometry/Rot3.h>
#include <gtsam/inference/Symbol.h>
#include <gtsam/linear/NoiseModel.h>
#include <gtsam/slam/ProjectionFactor.h>

#include <algorithm>
#include <exception>
#include <string>

#include "hvio/backend/estimator_options.h"

namespace hvio::backend {

// X(k) = T_w_b, V(k) = v_w_b, B(k) = IMU biases of keyframe k; L(j) landmark j; E(0) = T_b_c0.
using gtsam::symbol_shorthand::B;
using gtsam::symbol_shorthand::E;
using gtsam::symbol_shorthand::L;
using gtsam::symbol_shorthand::V;
using gtsam::symbol_shorthand::X;
using ProjectionFactor = gtsam::GenericProjectionFactor<gtsam::Pose3, gtsam::Point3, gtsam::Cal3_S2>;

/// The gauge of a start (the smoother's and the alignment's): position and yaw pinned to this
/// (m, rad). The tilt from the accelerometer is off by the vehicle's acceleration over its window
/// (about 1 deg per 0.17 m/s^2): kStartTiltSigmaRad gives it 3 deg of slack.
constexpr double kGaugeSigma = 1e-4;
constexpr double kStartTiltSigmaRad = 0.05;

/// A prior on a pose T_w_b with variances given in the world: rotation about world x, y (tilt)
/// and z (yaw) in rad^2, position along world x, y, z in m^2. Pose3's tangent is in the body
/// frame, so the world covariance C_w becomes R^T C_w R (an isotropic one is taken as it is:
/// the same matrix, without the rounding of the product).
inline gtsam::SharedNoiseModel worldFramePosePrior(const gtsam::Rot3& R_w_b, const gtsam::Vector3& rot_var_w,
                                                   const gtsam::Vector3& pos_var_w) {
  const gtsam::Matrix3 R = R_w_b.matrix();
  gtsam::Matrix6 cov = gtsam::Matrix6::Zero();
  cov.topLeftCorner<3, 3>() = R.transpose() * rot_var_w.asDiagonal() * R;
  const bool isotropic = pos_var_w.x() == pos_var_w.y() && pos_var_w.y() == pos_var_w.z();
  cov.bottomRightCorner<3, 3>() = isotropic ? gtsam::Matrix3(gtsam::Matrix3::Identity() * pos_var_w.x())
                                            : gtsam::Matrix3(R.transpose() * pos_var_w.asDiagonal() * R);
  return gtsam::noiseModel::Gaussian::Covariance(cov);
}

/// A solver's exception as one line for an event, cut to a readable length (GTSAM's run to pages).
inline std::string solverMessage(const std::exception& e) {
  constexpr size_t kMaxChars = 160;
  std::string why = std::string("solver: ") + e.what();
  std::replace(why.begin(), why.end(), '\n', ' ');
  return why.substr(0, kMaxChars);
}

/// The start's prior on the IMU biases (init_accel_bias_sigma, init_gyro_bias_sigma).
inline gtsam::SharedNoiseModel startBiasPrior(const EstimatorOptions& opt) {
  gtsam::Vector6 sigmas;
  sigmas << gtsam::Vector3::Constant(opt.init_accel_bias_sigma), gtsam::Vector3::Constant(opt.init_gyro_bias_sigma);
  return gtsam::noiseModel::Diagonal::Sigmas(sigmas);
}

}  // namespace hvio::backend
