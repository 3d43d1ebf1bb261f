// InverseDepthFactor (backend/inverse_depth_factor.h): a mono landmark as its anchor view's ray
// and an inverse depth. Jacobians against numerical differentiation; the error equals GTSAM's
// projection factor at the world point the ray and depth describe; behind a camera it is the
// harmless constant with zero Jacobians.
#include <gtest/gtest.h>
#include <gtsam/base/TestableAssertions.h>
#include <gtsam/geometry/Cal3_S2.h>
#include "factor_jacobians.h"

#include "hvio/backend/inverse_depth_factor.h"
#include "hvio/backend/start_priors.h"
#include "sim_scenario.h"

using gtsam::symbol_shorthand::I;
using hvio::backend::InverseDepthFactor;
using hvio::backend::L;
using hvio::backend::X;

namespace {

struct TwoViews {
  gtsam::Cal3_S2::shared_ptr K{new gtsam::Cal3_S2(400, 400, 0, 320, 240)};
  gtsam::SharedNoiseModel noise = gtsam::noiseModel::Isotropic::Sigma(2, 1.0);
  gtsam::Pose3 T_b_c;
  gtsam::Pose3 T_w_ba, T_w_bk;
  gtsam::Point3 bearing{0.1, -0.05, 1.0};

  TwoViews() {
    hvio::testing::Scenario sc;
    T_b_c = sc.rig().cameras[0].T_b_c;
    T_w_ba = sc.pose(0);
    T_w_bk = sc.pose(0.75);  // 0.3 m on at the scenario's speed, turned a little
  }
  InverseDepthFactor factor(const gtsam::Point2& z) const {
    return InverseDepthFactor(z, noise, X(0), X(1), I(0), bearing, K, T_b_c);
  }
  gtsam::Values values(double rho) const {
    gtsam::Values v;
    v.insert(X(0), T_w_ba);
    v.insert(X(1), T_w_bk);
    v.insert(I(0), rho);
    return v;
  }
};

}  // namespace

TEST(InverseDepthFactor, JacobiansMatchNumericalAndTheProjectionFactor) {
  const TwoViews s;
  for (const double rho : {0.4, 0.05, 2.0}) {  // 2.5 m, 20 m (little parallax), 0.5 m
    const gtsam::Values v = s.values(rho);
    const InverseDepthFactor f = s.factor(gtsam::Point2(300, 250));
    EXPECT_TRUE(hvio::testing::factorJacobiansMatchNumerical("InverseDepthFactor", f, v, 1e-6, 1e-5)) << rho;
    // The same landmark as a world point, seen from the observing pose.
    gtsam::Values pv;
    pv.insert(X(1), s.T_w_bk);
    pv.insert(L(0), InverseDepthFactor::pointInWorld(s.T_w_ba, s.T_b_c, s.bearing, rho));
    const hvio::backend::ProjectionFactor proj(gtsam::Point2(300, 250), s.noise, X(1), L(0), s.K, s.T_b_c);
    EXPECT_TRUE(gtsam::assert_equal(proj.unwhitenedError(pv), f.unwhitenedError(v), 1e-7)) << rho;
  }
  // Seen from its anchor the landmark reprojects onto the anchor's ray at any depth.
  const InverseDepthFactor self(gtsam::Point2(400 * 0.1 + 320, 400 * -0.05 + 240), s.noise, X(0), X(0), I(0), s.bearing,
                                s.K, s.T_b_c);
  gtsam::Values v0;
  v0.insert(X(0), s.T_w_ba);
  v0.insert(I(0), 0.3);
  EXPECT_LT(self.unwhitenedError(v0).norm(), 1e-9);
}

TEST(InverseDepthFactor, BehindTheCameraIsHarmless) {
  const TwoViews s;
  const InverseDepthFactor f = s.factor(gtsam::Point2(300, 250));
  for (const double rho : {-0.3, 0.0}) {
    gtsam::Matrix Ha, Hk, Hr;
    const gtsam::Vector e = f.evaluateError(s.T_w_ba, s.T_w_bk, rho, Ha, Hk, Hr);
    EXPECT_TRUE(gtsam::assert_equal(gtsam::Vector2(800, 800), e)) << rho;
    EXPECT_EQ(Ha.norm() + Hk.norm() + Hr.norm(), 0.0) << rho;
  }
}
