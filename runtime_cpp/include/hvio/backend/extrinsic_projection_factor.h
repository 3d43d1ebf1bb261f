// Reprojection factor with the camera-IMU extrinsic as a variable (estimator.estimate_extrinsic).
//
//   r = pi(K, (T_w_b * T_b_c0 * T_c0_ci)^-1 * p_w) - z
//
// Keys: the body pose T_w_b, the extrinsic T_b_c0 of the rig's first camera, the landmark p_w.
// T_c0_ci is fixed (the stereo baseline from calibration; identity for camera 0): a rig's
// cameras are bolted together, while its mount on the vehicle is what drifts after a re-fit.
// Behind the camera the factor returns GenericProjectionFactor's 2 * fx error with zero
// Jacobians, so a landmark that crosses the image plane during a relinearisation stays harmless.
#pragma once

#include <gtsam/geometry/Cal3_S2.h>
#include <gtsam/geometry/PinholeCamera.h>
#include <gtsam/geometry/Pose3.h>
#include <gtsam/nonlinear/NonlinearFactor.h>

namespace hvio::backend {

class ExtrinsicProjectionFactor : public gtsam::NoiseModelFactor3<gtsam::Pose3, gtsam::Pose3, gtsam::Point3> {
 public:
  ExtrinsicProjectionFactor(const gtsam::Point2& measured_px, const gtsam::SharedNoiseModel& noise, gtsam::Key pose_key,
                            gtsam::Key extrinsic_key, gtsam::Key point_key, const gtsam::Cal3_S2::shared_ptr& K,
                            const gtsam::Pose3& T_c0_ci = gtsam::Pose3())
      : NoiseModelFactor3(noise, pose_key, extrinsic_key, point_key),
        measured_px_(measured_px),
        K_(K),
        T_c0_ci_(T_c0_ci) {}

  gtsam::Vector evaluateError(const gtsam::Pose3& T_w_b, const gtsam::Pose3& T_b_c0, const gtsam::Point3& p_w,
                              boost::optional<gtsam::Matrix&> H_pose = boost::none,
                              boost::optional<gtsam::Matrix&> H_extrinsic = boost::none,
                              boost::optional<gtsam::Matrix&> H_point = boost::none) const override {
    const bool want = H_pose || H_extrinsic || H_point;
    gtsam::Matrix66 D_wc0_wb, D_wc0_bc0, D_wci_wc0;
    const gtsam::Pose3 T_w_c0 = T_w_b.compose(T_b_c0, want ? &D_wc0_wb : nullptr, want ? &D_wc0_bc0 : nullptr);
    const gtsam::Pose3 T_w_ci = T_w_c0.compose(T_c0_ci_, want ? &D_wci_wc0 : nullptr);
    const gtsam::PinholeCamera<gtsam::Cal3_S2> camera(T_w_ci, *K_);
    try {
      gtsam::Matrix26 D_uv_wci;
      gtsam::Matrix23 D_uv_p;
      const gtsam::Point2 uv = camera.project(p_w, want ? &D_uv_wci : nullptr, want ? &D_uv_p : nullptr);
      if (want) {
        const gtsam::Matrix26 D_uv_wc0 = D_uv_wci * D_wci_wc0;
        if (H_pose) *H_pose = D_uv_wc0 * D_wc0_wb;
        if (H_extrinsic) *H_extrinsic = D_uv_wc0 * D_wc0_bc0;
        if (H_point) *H_point = D_uv_p;
      }
      return uv - measured_px_;
    } catch (const gtsam::CheiralityException&) {
      if (H_pose) *H_pose = gtsam::Matrix::Zero(2, 6);
      if (H_extrinsic) *H_extrinsic = gtsam::Matrix::Zero(2, 6);
      if (H_point) *H_point = gtsam::Matrix::Zero(2, 3);
      return gtsam::Vector2::Constant(2.0 * K_->fx());
    }
  }

  gtsam::NonlinearFactor::shared_ptr clone() const override {
    return gtsam::NonlinearFactor::shared_ptr(new ExtrinsicProjectionFactor(*this));
  }

  const gtsam::Point2& measured() const { return measured_px_; }

 private:
  gtsam::Point2 measured_px_;
  gtsam::Cal3_S2::shared_ptr K_;
  gtsam::Pose3 T_c0_ci_;
};

}  // namespace hvio::backend
