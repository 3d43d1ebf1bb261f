// A small synthetic visual-inertial scenario with exact truth for estimator tests: a smooth
// survey-like trajectory over a textured seabed of point landmarks, seen by a forward-down
// stereo rig. IMU readings are consistent with GTSAM's zero-order-hold integration.
#pragma once

#include <gtsam/geometry/Pose3.h>

#include <cmath>
#include <random>
#include <vector>

#include "hvio/backend/vio_estimator.h"

namespace hvio::testing {

struct Scenario {
  double speed_mps = 0.4;
  double duration_s = 12.0;
  double imu_rate_hz = 200.0;
  double cam_rate_hz = 20.0;
  double pixel_noise_px = 0.3;
  double wobble_rad = 0.0;         ///< extra roll/pitch/yaw oscillation (excites the camera-IMU extrinsic)
  bool mono = false;               ///< the left camera only
  double pressure_noise_m = -1.0;  ///< depth sensor at 15 Hz with this noise; < 0: none
  gtsam::Vector3 gyro_bias_radps = gtsam::Vector3::Zero();  ///< added to every gyro reading
  /// > 0: laps of a circle of this radius (yaw along the path), which come back over the same
  /// seabed once a lap (map reuse), instead of the lawn-mower leg.
  double circle_radius_m = 0.0;
  /// Features carry a descriptor per landmark with a few bits flipped per view, and a landmark
  /// back in view after leaving it gets a new track id, as a front-end would re-detect it.
  bool descriptors = false;

  // Lawn-mower-like leg with a gentle turn and heave; yaw follows the direction of travel.
  gtsam::Pose3 pose(double t) const {
    if (circle_radius_m > 0) {
      const double a = speed_mps * t / circle_radius_m;
      return gtsam::Pose3(
          gtsam::Rot3::Ypr(a, 0.03 * std::sin(0.5 * t), 0.02 * std::cos(0.3 * t)),
          gtsam::Point3(circle_radius_m * std::sin(a), circle_radius_m * (1 - std::cos(a)), 0.15 * std::sin(0.4 * t)));
    }
    const double x = speed_mps * t, y = 0.8 * std::sin(0.25 * t), z = 0.15 * std::sin(0.4 * t);
    const double yaw = std::atan2(0.8 * 0.25 * std::cos(0.25 * t), speed_mps);
    const double w = wobble_rad;
    return gtsam::Pose3(gtsam::Rot3::Ypr(yaw + w * std::sin(1.1 * t), 0.03 * std::sin(0.5 * t) + w * std::sin(0.9 * t),
                                         0.02 * std::cos(0.3 * t) + w * std::cos(1.3 * t)),
                        gtsam::Point3(x, y, z));
  }
  gtsam::Vector3 velocity(double t) const {
    const double h = 1e-5;
    return (pose(t + h).translation() - pose(t - h).translation()) / (2 * h);
  }
  // Specific force and angular rate in the body at t, from central differences of the exact
  // pose; held over [t, t + dt) as GTSAM integrates them.
  void imu(double t, gtsam::Vector3* f_b, gtsam::Vector3* w_b) const {
    const double dt = 1.0 / imu_rate_hz;
    // Mean world acceleration over the step: exact for ZOH integration of position/velocity.
    const gtsam::Vector3 a_w = (velocity(t + dt) - velocity(t)) / dt;
    const gtsam::Rot3 R = pose(t).rotation();
    *f_b = R.unrotate(a_w - gtsam::Vector3(0, 0, -9.81));
    *w_b = gtsam::Rot3::Logmap(R.between(pose(t + dt).rotation())) / dt;
  }

  backend::RigGeometry rig() const {
    // Forward-looking cameras tilted 30 deg down; optical z forward, x right, y down.
    const gtsam::Rot3 R_b_c = gtsam::Rot3::Ry(M_PI / 2) * gtsam::Rot3::Rz(-M_PI / 2);
    const gtsam::Rot3 tilt = gtsam::Rot3::Rx(-M_PI / 6);
    backend::RigGeometry r;
    backend::CameraGeometry c0{gtsam::Pose3(R_b_c * tilt, gtsam::Point3(0.2, 0.06, 0.0)), 400, 400, 320, 240};
    backend::CameraGeometry c1 = c0;
    c1.T_b_c = gtsam::Pose3(R_b_c * tilt, gtsam::Point3(0.2, -0.06, 0.0));
    r.cameras = {c0, c1};
    if (mono) r.cameras.resize(1);
    return r;
  }

  std::vector<gtsam::Point3> landmarks(unsigned seed = 1) const {
    std::mt19937 rng(seed);
    const double r = circle_radius_m;  // the circle: its centre is (0, r)
    std::uniform_real_distribution<double> ux(r > 0 ? -r - 5 : -3, r > 0 ? r + 5 : speed_mps * duration_s + 6),
        uy(-5, r > 0 ? 2 * r + 5 : 5), uz(-0.3, 0.3);
    std::vector<gtsam::Point3> pts;
    for (int i = 0; i < 2500; ++i) pts.emplace_back(ux(rng), uy(rng), -2.0 + uz(rng));  // seabed 2 m below
    return pts;
  }
};

}  // namespace hvio::testing
