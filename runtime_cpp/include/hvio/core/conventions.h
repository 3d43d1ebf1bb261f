// Frames, time and units of the whole toolkit: docs/conventions.md says it in prose.
//  - T_a_b maps points from frame b into frame a (p_a = T_a_b * p_b).
//  - w: world, z up, gravity g_w = (0, 0, -kGravityMps2); b: body = IMU; c0/c1: cameras.
//  - Timestamps are int64 nanoseconds on the IMU clock; seconds only at file boundaries.
#pragma once

#include <cstdint>

namespace hvio {

using TimeNs = std::int64_t;

constexpr double kGravityMps2 = 9.81;
constexpr TimeNs kNsPerSecond = 1000000000LL;

inline double nsToSeconds(TimeNs t_ns) { return static_cast<double>(t_ns) * 1e-9; }
inline TimeNs secondsToNs(double t_s) {
  // Round to the nearest ns: a plain cast truncates 0.3 s to 299999999 ns.
  return static_cast<TimeNs>(t_s * 1e9 + (t_s >= 0 ? 0.5 : -0.5));
}

}  // namespace hvio
