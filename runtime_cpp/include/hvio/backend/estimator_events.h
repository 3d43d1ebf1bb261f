// What the estimator reports about its own run: typed events (gaps, divergences, restarts,
// dropped measurements, the mono start-up alignment). run.json writes each one with
// toString(kind) as its "kind", so the strings below are part of the output format.
#pragma once

#include <limits>
#include <string>

#include "hvio/core/messages.h"

namespace hvio::backend {

enum class EventKind {
  kImuGap,               ///< no IMU over more than max_imu_gap_s; size: the gap's length, s
  kVisualGap,            ///< fewer than min_features features: IMU-only from here
  kVisualRecovered,      ///< features are back; size: how long the visual gap lasted, s
  kDivergence,           ///< an implausible or failed estimate (detail: which check, or the solver's error)
  kReinit,               ///< the smoother restarted (after a divergence or an IMU gap)
  kTimeJump,             ///< a stamp not after the previous one; size: how far back it went, s
  kNanMeasurement,       ///< non-finite IMU samples dropped; size: how many in this burst
  kImuOutOfRange,        ///< IMU samples beyond physical bounds dropped; size: how many in this burst
  kMonoAlignment,        ///< the mono start-up alignment's fit (detail: speed, biases, landmarks, ...)
  kMonoAlignmentFailed,  ///< the alignment did not fit; the start is the prior one
  kDelayedStart,         ///< the start waited for stereo features; size: how long, s
};

/// The event kind as run.json writes it: "imu_gap", "visual_gap", "visual_recovered",
/// "divergence", "reinit", "time_jump", "nan_measurement", "imu_out_of_range",
/// "mono_alignment", "mono_alignment_failed", "delayed_start".
std::string toString(EventKind kind);

struct EstimatorEvent {
  TimeNs t_ns = 0;
  EventKind kind = EventKind::kDivergence;
  std::string detail;  ///< for people: what happened, with numbers and units
  /// The event's size where it has one (see EventKind for its unit), else NaN.
  double size = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace hvio::backend
