#include "hvio/backend/state_plausibility.h"
#include "hvio/core/format.h"

#include <sstream>

namespace hvio::backend {

bool stateSane(const gtsam::NavState& s, const gtsam::imuBias::ConstantBias& b, double max_speed_mps,
               const PlausibilityBounds& bounds, std::string* why) {
  if (!s.pose().translation().allFinite() || !s.velocity().allFinite() || !s.pose().rotation().matrix().allFinite() ||
      !b.vector().allFinite()) {
    *why = "non-finite state";
    return false;
  }
  if (s.velocity().norm() > max_speed_mps) {
    *why = "speed " + significant(s.velocity().norm(), 4) + " m/s above max_speed_mps " + significant(max_speed_mps, 4);
    return false;
  }
  if (b.accelerometer().norm() > bounds.max_accel_bias_mps2 || b.gyroscope().norm() > bounds.max_gyro_bias_radps) {
    *why = "IMU bias out of range (|b_a| " + significant(b.accelerometer().norm(), 4) + " m/s^2, |b_g| " +
           significant(b.gyroscope().norm(), 4) + " rad/s)";
    return false;
  }
  return true;
}

bool accelerationSane(const gtsam::Vector3& v0_w, TimeNs t0_ns, const gtsam::Vector3& v1_w, TimeNs t1_ns,
                      const PlausibilityBounds& bounds, std::string* why) {
  const double dt = nsToSeconds(t1_ns - t0_ns);
  if (dt <= 0) return true;  // one instant: nothing to judge
  const double a = (v1_w - v0_w).norm() / dt;
  if (!(a <= bounds.max_accel_mps2)) {
    *why =
        "acceleration " + significant(a, 4) + " m/s^2 between keyframes above " + significant(bounds.max_accel_mps2, 4);
    return false;
  }
  return true;
}

bool imuSampleSane(const ImuSample& s, const ImuNoiseOptions& sensor, std::string* why) {
  if (!s.gyro_b_radps.allFinite() || !s.accel_b_mps2.allFinite()) {
    *why = "not finite";
    return false;
  }
  if (s.accel_b_mps2.norm() > sensor.accel_range_mps2 || s.gyro_b_radps.norm() > sensor.gyro_range_rps) {
    *why = "|a| " + significant(s.accel_b_mps2.norm(), 4) + " m/s^2, |w| " + significant(s.gyro_b_radps.norm(), 4) +
           " rad/s beyond the IMU bounds (" + significant(sensor.accel_range_mps2, 4) + " m/s^2, " +
           significant(sensor.gyro_range_rps, 4) + " rad/s)";
    return false;
  }
  return true;
}

}  // namespace hvio::backend
