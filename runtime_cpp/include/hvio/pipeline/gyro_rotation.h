// Rotation of the body between two camera frames from the gyro alone (zero-order hold of each
// rate sample, bias removed). It seeds the front-end's KLT and lets its RANSAC solve for the
// translation only (fast turns, blur); the estimator pre-integrates the IMU fully itself.
#pragma once

#include <optional>

#include <Eigen/Core>

#include "hvio/core/messages.h"

namespace hvio::pipeline {

class GyroRotation {
 public:
  /// Intervals between rate samples longer than this make the prediction invalid (a gap).
  explicit GyroRotation(double max_gap_s = 0.05) : max_gap_s_(max_gap_s) {}

  void setGyroBias(const Eigen::Vector3d& b_g_radps) { b_g_ = b_g_radps; }
  /// Samples in time order (the pipeline feeds every sample up to each frame's stamp).
  void addImu(const ImuSample& s);
  /// R_b0_b1: the body at this call's t_ns (b1) seen from the body at the previous call's (b0),
  /// or nullopt for the first call and after a gap. Starts the next interval at t_ns.
  std::optional<Eigen::Matrix3d> take(TimeNs t_ns);

 private:
  void integrateTo(TimeNs t_ns);

  double max_gap_s_;
  Eigen::Vector3d b_g_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_b0_b_ = Eigen::Matrix3d::Identity();
  std::optional<ImuSample> last_;
  TimeNs t_integrated_ns_ = 0;
  bool started_ = false, gap_ = false;
};

/// The same rotation for vectors of a camera rigidly mounted at R_b_c: R_c1_c0 takes a
/// direction in the earlier camera frame into the later one (what the front-end wants).
Eigen::Matrix3d cameraRotation(const Eigen::Matrix3d& R_b0_b1, const Eigen::Matrix3d& R_b_c);

}  // namespace hvio::pipeline
