#include "hvio/backend/estimator_events.h"

namespace hvio::backend {

std::string toString(EventKind kind) {
  switch (kind) {
    case EventKind::kImuGap:
      return "imu_gap";
    case EventKind::kVisualGap:
      return "visual_gap";
    case EventKind::kVisualRecovered:
      return "visual_recovered";
    case EventKind::kDivergence:
      return "divergence";
    case EventKind::kReinit:
      return "reinit";
    case EventKind::kTimeJump:
      return "time_jump";
    case EventKind::kNanMeasurement:
      return "nan_measurement";
    case EventKind::kImuOutOfRange:
      return "imu_out_of_range";
    case EventKind::kMonoAlignment:
      return "mono_alignment";
    case EventKind::kMonoAlignmentFailed:
      return "mono_alignment_failed";
    case EventKind::kDelayedStart:
      return "delayed_start";
  }
  return "unknown";
}

}  // namespace hvio::backend
