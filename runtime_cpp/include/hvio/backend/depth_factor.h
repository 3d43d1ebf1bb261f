// Pressure/depth factor (AQUALOC-like vehicles): a unary factor on the body pose T_w_b.
//
//   r = (z_ref_w - z_w(T_w_b * l_b)) - depth_m
//
// depth_m is the measured depth (positive down) of the pressure sensor, l_b its lever arm in
// the body frame, z_ref_w the world height of the surface (the world is z up, so depth grows
// as z falls). z_ref_w is fixed at initialisation: z of the sensor at the first pose plus the
// first depth, which removes the atmospheric offset of the sensor.
#pragma once

#include <gtsam/geometry/Pose3.h>
#include <gtsam/nonlinear/NonlinearFactor.h>

namespace hvio::backend {

class DepthFactor : public gtsam::NoiseModelFactor1<gtsam::Pose3> {
 public:
  DepthFactor(gtsam::Key pose_key, double depth_m, double z_ref_w, const gtsam::Point3& lever_arm_b,
              const gtsam::SharedNoiseModel& noise)
      : NoiseModelFactor1(noise, pose_key), depth_m_(depth_m), z_ref_w_(z_ref_w), lever_arm_b_(lever_arm_b) {}

  gtsam::Vector evaluateError(const gtsam::Pose3& T_w_b,
                              boost::optional<gtsam::Matrix&> H = boost::none) const override {
    gtsam::Point3 p_w;
    if (H) {
      gtsam::Matrix36 H_pose;  // d p_w / d T_w_b in GTSAM's local (rotation, translation) order
      p_w = T_w_b.transformFrom(lever_arm_b_, H_pose);
      *H = -H_pose.row(2);
    } else {
      p_w = T_w_b.transformFrom(lever_arm_b_);
    }
    return gtsam::Vector1((z_ref_w_ - p_w.z()) - depth_m_);
  }

  gtsam::NonlinearFactor::shared_ptr clone() const override {
    return gtsam::NonlinearFactor::shared_ptr(new DepthFactor(*this));
  }

  double depth() const { return depth_m_; }

 private:
  double depth_m_;
  double z_ref_w_;
  gtsam::Point3 lever_arm_b_;
};

}  // namespace hvio::backend
