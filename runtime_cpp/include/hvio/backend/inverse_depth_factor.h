// Reprojection factor of a mono landmark in anchored inverse depth (estimator.mono_landmarks:
// inverse_depth).
//
// The landmark is the ray b_a = (x_n, y_n, 1) of its first view in the anchor keyframe's camera
// (fixed: that view's undistorted measurement) and the inverse depth rho along it (the variable):
//
//   p_ca = b_a / rho,   r = pi(K, T_ck_ca * p_ca) - z = pi(K, R_ck_ca * b_a + rho * t_ck_ca) - z
//
// Keys: the anchor body pose T_w_ba, the observing body pose T_w_bk, rho (1/m). The camera is
// T_w_b * T_b_c with T_b_c from calibration. The second form (scaled by rho, which pi ignores)
// stays finite as rho -> 0, so a distant point with little parallax is one well-conditioned
// scalar near 0 rather than a 3D point whose along-ray coordinate is nearly free: with no prior on
// its world position (the estimator's weak prior is on rho, along the ray) Cholesky can factor it.
// Behind either camera (rho <= 0, or the point behind the observer) the factor returns
// GenericProjectionFactor's 2 * fx error with zero Jacobians, as ExtrinsicProjectionFactor does.
#pragma once

#include <gtsam/geometry/Cal3_S2.h>
#include <gtsam/geometry/Pose3.h>
#include <gtsam/nonlinear/NonlinearFactor.h>

namespace hvio::backend {

class InverseDepthFactor : public gtsam::NoiseModelFactor3<gtsam::Pose3, gtsam::Pose3, double> {
 public:
  /// `bearing_ca`: the anchor view's ray in the anchor camera, z = 1.
  InverseDepthFactor(const gtsam::Point2& measured_px, const gtsam::SharedNoiseModel& noise, gtsam::Key anchor_pose_key,
                     gtsam::Key pose_key, gtsam::Key inverse_depth_key, const gtsam::Point3& bearing_ca,
                     const gtsam::Cal3_S2::shared_ptr& K, const gtsam::Pose3& T_b_c)
      : NoiseModelFactor3(noise, anchor_pose_key, pose_key, inverse_depth_key),
        measured_px_(measured_px),
        bearing_ca_(bearing_ca),
        K_(K),
        T_b_c_(T_b_c) {}

  gtsam::Vector evaluateError(const gtsam::Pose3& T_w_ba, const gtsam::Pose3& T_w_bk, const double& rho,
                              boost::optional<gtsam::Matrix&> H_anchor = boost::none,
                              boost::optional<gtsam::Matrix&> H_pose = boost::none,
                              boost::optional<gtsam::Matrix&> H_rho = boost::none) const override {
    const bool want = H_anchor || H_pose || H_rho;
    gtsam::Matrix66 D_wca_wba, D_wck_wbk, D_rel_wck, D_rel_wca;
    const gtsam::Pose3 T_w_ca = T_w_ba.compose(T_b_c_, want ? &D_wca_wba : nullptr);
    const gtsam::Pose3 T_w_ck = T_w_bk.compose(T_b_c_, want ? &D_wck_wbk : nullptr);
    const gtsam::Pose3 T_ck_ca = T_w_ck.between(T_w_ca, want ? &D_rel_wck : nullptr, want ? &D_rel_wca : nullptr);
    const gtsam::Matrix3 R = T_ck_ca.rotation().matrix();
    const gtsam::Vector3 t = T_ck_ca.translation();
    const gtsam::Vector3 q = R * bearing_ca_ + rho * t;  // rho * p_ck
    if (!(rho > 0) || !(q.z() > kMinScaledDepth * rho)) return behind(H_anchor, H_pose, H_rho);
    const double iz = 1.0 / q.z();
    const gtsam::Point2 uv(K_->fx() * q.x() * iz + K_->px(), K_->fy() * q.y() * iz + K_->py());
    if (want) {
      gtsam::Matrix23 D_uv_q;
      D_uv_q << K_->fx() * iz, 0, -K_->fx() * q.x() * iz * iz, 0, K_->fy() * iz, -K_->fy() * q.y() * iz * iz;
      // Right perturbation T_ck_ca * Exp([w, v]): dq = -R [b]x w + rho R v.
      gtsam::Matrix36 D_q_rel;
      D_q_rel << -R * gtsam::skewSymmetric(bearing_ca_), rho * R;
      const gtsam::Matrix26 D_uv_rel = D_uv_q * D_q_rel;
      if (H_anchor) *H_anchor = D_uv_rel * D_rel_wca * D_wca_wba;
      if (H_pose) *H_pose = D_uv_rel * D_rel_wck * D_wck_wbk;
      if (H_rho) *H_rho = D_uv_q * t;
    }
    return uv - measured_px_;
  }

  gtsam::NonlinearFactor::shared_ptr clone() const override {
    return gtsam::NonlinearFactor::shared_ptr(new InverseDepthFactor(*this));
  }

  /// The landmark in the world for anchor pose T_w_ba and inverse depth rho (rho > 0).
  static gtsam::Point3 pointInWorld(const gtsam::Pose3& T_w_ba, const gtsam::Pose3& T_b_c,
                                    const gtsam::Point3& bearing_ca, double rho) {
    return T_w_ba.compose(T_b_c).transformFrom(bearing_ca / rho);
  }

 private:
  // Points closer than 1 mm in front of the observing camera are taken as behind it.
  static constexpr double kMinScaledDepth = 1e-3;

  gtsam::Vector behind(boost::optional<gtsam::Matrix&> H_anchor, boost::optional<gtsam::Matrix&> H_pose,
                       boost::optional<gtsam::Matrix&> H_rho) const {
    if (H_anchor) *H_anchor = gtsam::Matrix::Zero(2, 6);
    if (H_pose) *H_pose = gtsam::Matrix::Zero(2, 6);
    if (H_rho) *H_rho = gtsam::Matrix::Zero(2, 1);
    return gtsam::Vector2::Constant(2.0 * K_->fx());
  }

  gtsam::Point2 measured_px_;
  gtsam::Point3 bearing_ca_;
  gtsam::Cal3_S2::shared_ptr K_;
  gtsam::Pose3 T_b_c_;
};

}  // namespace hvio::backend
