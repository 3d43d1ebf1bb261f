// Pressure/depth factor (AQUALOC-like vehicles): a binary factor on the body pose T_w_b and the
// surface height z_s (world z of depth zero), as GTSAM's BarometricFactor keeps its offset.
//
//   r = (z_s - z_w(T_w_b * l_b)) - depth_m
//
// depth_m is the measured depth (positive down) of the pressure sensor, l_b its lever arm in
// the body frame (the world is z up, so depth grows as z falls). z_s is a variable: its prior
// comes from the first reading (with the sensor's sigma), and the estimator lets it drift as a
// slow random walk between keyframes (atmospheric pressure, tide, sensor drift). A surface
// frozen at the first reading would make that one sample's noise a bias on every height.
#pragma once

#include <gtsam/geometry/Pose3.h>
#include <gtsam/nonlinear/NonlinearFactor.h>

namespace hvio::backend {

class DepthFactor : public gtsam::NoiseModelFactor2<gtsam::Pose3, double> {
 public:
  DepthFactor(gtsam::Key pose_key, gtsam::Key surface_key, double depth_m, const gtsam::Point3& lever_arm_b,
              const gtsam::SharedNoiseModel& noise)
      : NoiseModelFactor2(noise, pose_key, surface_key), depth_m_(depth_m), lever_arm_b_(lever_arm_b) {}

  gtsam::Vector evaluateError(const gtsam::Pose3& T_w_b, const double& z_s_w,
                              boost::optional<gtsam::Matrix&> H_pose = boost::none,
                              boost::optional<gtsam::Matrix&> H_surface = boost::none) const override {
    gtsam::Point3 p_w;
    if (H_pose) {
      gtsam::Matrix36 H;  // d p_w / d T_w_b in GTSAM's local (rotation, translation) order
      p_w = T_w_b.transformFrom(lever_arm_b_, H);
      *H_pose = -H.row(2);
    } else {
      p_w = T_w_b.transformFrom(lever_arm_b_);
    }
    if (H_surface) *H_surface = gtsam::Matrix11::Identity();
    return gtsam::Vector1((z_s_w - p_w.z()) - depth_m_);
  }

  gtsam::NonlinearFactor::shared_ptr clone() const override {
    return gtsam::NonlinearFactor::shared_ptr(new DepthFactor(*this));
  }

  double depth() const { return depth_m_; }

 private:
  double depth_m_;
  gtsam::Point3 lever_arm_b_;
};

}  // namespace hvio::backend
