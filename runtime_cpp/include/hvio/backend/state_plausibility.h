// Is an estimate physically possible? The estimator's divergence checks (issue 17): a state
// that fails them is never continued from; and the IMU samples it refuses to integrate.
#pragma once

#include <gtsam/navigation/ImuBias.h>
#include <gtsam/navigation/NavState.h>

#include <string>

#include "hvio/backend/imu_preintegration.h"
#include "hvio/core/messages.h"

namespace hvio::backend {

/// Bounds beyond which an estimate or a sample is not physics but a fault. The speed bound is
/// EstimatorOptions::max_speed_mps (a configured key); these have defaults wide enough for any
/// vehicle the toolkit is for (AUVs, ROVs, hand-held diver rigs, EuRoC's MAV).
struct PlausibilityBounds {
  /// Between consecutive keyframes (smoothed velocities). 2 g: an underwater vehicle reaches a
  /// few m/s^2 at most, the simulator's agile segments about 3.
  double max_accel_mps2 = 20.0;
  /// |b_a|, |b_g|: several times a MEMS IMU's turn-on bias (~0.1 m/s^2, ~0.01 rad/s); an
  /// estimate beyond them has absorbed an error the model does not have.
  double max_accel_bias_mps2 = 2.0;
  double max_gyro_bias_radps = 0.5;
};

/// Finite, |v| <= max_speed_mps, biases within the bounds; else false with the reason.
bool stateSane(const gtsam::NavState& s, const gtsam::imuBias::ConstantBias& b, double max_speed_mps,
               const PlausibilityBounds& bounds, std::string* why);

/// |v1 - v0| / dt within max_accel_mps2 (dt from the two stamps); else false with the reason.
bool accelerationSane(const gtsam::Vector3& v0_w, TimeNs t0_ns, const gtsam::Vector3& v1_w, TimeNs t1_ns,
                      const PlausibilityBounds& bounds, std::string* why);

/// Finite and within the sensor's range (imu.gyro_range_rps, imu.accel_range_mps2: a reading
/// beyond them is a corrupted row, not a measurement); else false with the reason.
bool imuSampleSane(const ImuSample& s, const ImuNoiseOptions& sensor, std::string* why);

}  // namespace hvio::backend
