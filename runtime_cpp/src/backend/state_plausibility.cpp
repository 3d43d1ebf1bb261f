#include "hvio/backend/state_plausibility.h"

#include <sstream>

namespace hvio::backend {

std::string fmt4(double v) {
  std::ostringstream os;
  os.precision(4);
  os << v;
  return os.str();
}

bool stateSane(const gtsam::NavState& s, const gtsam::imuBias::ConstantBias& b, double max_speed_mps,
               const PlausibilityBounds& bounds, std::string* why) {
  if (!s.pose().translation().allFinite() || !s.velocity().allFinite() || !s.pose().rotation().matrix().allFinite() ||
      !b.vector().allFinite()) {
    *why = "non-finite state";
    return false;
  }
  if (s.velocity().norm() > max_speed_mps) {
    *why = "speed " + fmt4(s.velocity().norm()) + " m/s above max_speed_mps " + fmt4(max_speed_mps);
    return false;
  }
  if (b.accelerometer().norm() > bounds.max_accel_bias_mps2 || b.gyroscope().norm() > bounds.max_gyro_bias_radps) {
    *why = "IMU bias out of range (|b_a| " + fmt4(b.accelerometer().norm()) + " m/s^2, |b_g| " +
           fmt4(b.gyroscope().norm()) + " rad/s)";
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
    *why = "acceleration " + fmt4(a) + " m/s^2 between keyframes above " + fmt4(bounds.max_accel_mps2);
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
    *why = "|a| " + fmt4(s.accel_b_mps2.norm()) + " m/s^2, |w| " + fmt4(s.gyro_b_radps.norm()) +
           " rad/s beyond the IMU bounds (" + fmt4(sensor.accel_range_mps2) + " m/s^2, " + fmt4(sensor.gyro_range_rps) +
           " rad/s)";
    return false;
  }
  return true;
}

}  // namespace hvio::backend
