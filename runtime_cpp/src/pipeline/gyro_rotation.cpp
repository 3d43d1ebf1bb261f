#include "hvio/pipeline/gyro_rotation.h"

#include <algorithm>

#include <gtsam/geometry/Rot3.h>

namespace hvio::pipeline {

void GyroRotation::integrateTo(TimeNs t_ns) {
  if (!last_ || t_ns <= t_integrated_ns_) return;
  const double dt = nsToSeconds(t_ns - t_integrated_ns_);
  if (nsToSeconds(t_ns - last_->t_ns) > max_gap_s_) gap_ = true;
  R_b0_b_ = R_b0_b_ * gtsam::Rot3::Expmap((last_->gyro_b_radps - b_g_) * dt).matrix();
  t_integrated_ns_ = t_ns;
}

void GyroRotation::addImu(const ImuSample& s) {
  if (last_ && started_) integrateTo(s.t_ns);
  if (!last_ || !started_) t_integrated_ns_ = s.t_ns;
  last_ = s;
}

std::optional<Eigen::Matrix3d> GyroRotation::take(TimeNs t_ns) {
  std::optional<Eigen::Matrix3d> out;
  if (started_) {
    integrateTo(t_ns);
    if (!gap_ && last_) out = R_b0_b_;
  }
  started_ = last_.has_value();
  gap_ = false;
  R_b0_b_.setIdentity();
  if (last_) t_integrated_ns_ = std::max(t_ns, last_->t_ns);
  return out;
}

Eigen::Matrix3d cameraRotation(const Eigen::Matrix3d& R_b0_b1, const Eigen::Matrix3d& R_b_c) {
  // v_c0 -> body: R_b_c v; into b1: R_b0_b1^T; into c1: R_b_c^T.
  return R_b_c.transpose() * R_b0_b1.transpose() * R_b_c;
}

}  // namespace hvio::pipeline
