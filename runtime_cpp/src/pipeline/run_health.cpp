#include "hvio/pipeline/run_health.h"

#include "hvio/core/format.h"

#include <sstream>

namespace hvio::pipeline {

namespace {

class Judge {
 public:
  void fail(const std::string& why) {
    health_.status = RunStatus::kFailed;
    health_.reasons.push_back(why);
  }
  void degrade(const std::string& why) {
    if (health_.status == RunStatus::kOk) health_.status = RunStatus::kDegraded;
    health_.reasons.push_back(why);
  }
  RunHealth result() const { return health_; }

 private:
  RunHealth health_;
};

// What makes the output unusable.
void judgeFailures(const PipelineSummary& s, const EstimatorCounts& e, const SourceFacts& src, const HealthLimits& l,
                   Judge& judge) {
  const auto& n = s.counts;
  if (src.interrupted) judge.fail("interrupted before the end of the sequence");
  if (n.frames == 0) {
    judge.fail("no usable frames (" + std::to_string(src.missing_images) + " listed images absent, " +
               std::to_string(n.bad_frames) + " undecodable, " + std::to_string(n.frames_without_imu) +
               " without IMU, " + std::to_string(n.unpaired_right) + " right images without a left one)");
    return;
  }
  if (n.initialised_frames == 0)
    judge.fail("the estimator never initialised (" + std::to_string(n.frames) + " frames)");
  if (e.divergences >= l.failed_divergences) {
    judge.fail("repeated divergences: " + std::to_string(e.divergences) + " (failed from " +
               std::to_string(l.failed_divergences) + ")");
  }
  const double covered = static_cast<double>(n.initialised_frames) / static_cast<double>(n.frames);
  if (n.initialised_frames > 0 && covered < l.failed_uncovered_fraction) {
    judge.fail("only " + fixed(100 * covered, 0) + " % of the frames have a state");
  }
  if (s.max_step_speed_mps > 10 * l.max_speed_mps) {
    judge.fail("the trajectory jumps: " + fixed(s.max_step_m, 3) + " m between two frames (" +
               fixed(s.max_step_speed_mps, 1) + " m/s)");
  }
}

// What makes it usable with care.
void judgeDegradations(const PipelineSummary& s, const EstimatorCounts& e, const HealthLimits& l, Judge& judge) {
  const auto& n = s.counts;
  if (e.divergences > 0 && e.divergences < l.failed_divergences) {
    judge.degrade(std::to_string(e.divergences) + " divergence(s), re-initialised");
  }
  if (s.segments.size() > 1) {
    judge.degrade(std::to_string(s.segments.size() - 1) + " restart(s) of the estimator (clock jumps): " +
                  std::to_string(s.segments.size()) + " segments, each its own world frame");
  }
  if (e.start_wait_s > l.degraded_start_wait_s) {
    judge.degrade("a start waited " + fixed(e.start_wait_s, 2) + " s for enough stereo features (no state before)");
  }
  if (e.imu_gaps > 0) judge.degrade(std::to_string(e.imu_gaps) + " IMU gap(s)");
  if (n.imu_rejected > 0)
    judge.degrade(std::to_string(n.imu_rejected) + " IMU sample(s) outside the sensor range, rejected");
  if (n.stamps_dropped > 0)
    judge.degrade(std::to_string(n.stamps_dropped) + " message(s) with a stamp that went back, dropped");
  if (n.unpaired_stereo > 0) {
    judge.degrade(std::to_string(n.unpaired_stereo) + " of " + std::to_string(n.frames + n.bad_frames) +
                  " frames without a right image, run left-only");
  }
  if (n.unpaired_right > 0)
    judge.degrade(std::to_string(n.unpaired_right) + " right image(s) without a left one, unused");
  if (n.frames_without_imu > 0) {
    judge.degrade(std::to_string(n.frames_without_imu) +
                  " frame(s) without IMU (an outage or after the IMU ended), not run");
  }
  if (n.bad_frames > 0) judge.degrade(std::to_string(n.bad_frames) + " frame(s) could not be used (bad_frames)");
  const double seq_s = nsToSeconds(s.t_last_ns - s.t_first_ns);
  if (seq_s > 0 && s.visual_gap_s > l.degraded_visual_gap_fraction * seq_s) {
    judge.degrade(fixed(s.visual_gap_s, 1) + " s of " + fixed(seq_s, 1) + " s without visual updates (IMU only)");
  }
  if (s.max_step_speed_mps > l.max_speed_mps && s.max_step_speed_mps <= 10 * l.max_speed_mps) {
    judge.degrade("a step of " + fixed(s.max_step_m, 3) + " m between two frames (" + fixed(s.max_step_speed_mps, 1) +
                  " m/s)");
  }
}

}  // namespace

EstimatorCounts countEstimatorEvents(const PipelineSummary& s) {
  EstimatorCounts c;
  for (const auto& seg : s.segments) {
    c.reinitialisations += seg.reinitialisations;
    for (const auto& e : seg.events) {
      c.divergences += e.kind == backend::EventKind::kDivergence;
      c.imu_gaps += e.kind == backend::EventKind::kImuGap;
      c.visual_gaps += e.kind == backend::EventKind::kVisualGap;
      if (e.kind == backend::EventKind::kDelayedStart) c.start_wait_s = std::max(c.start_wait_s, e.size);
    }
  }
  return c;
}

const char* toString(RunStatus status) {
  switch (status) {
    case RunStatus::kOk:
      return "ok";
    case RunStatus::kDegraded:
      return "degraded";
    case RunStatus::kFailed:
      return "failed";
  }
  return "failed";
}

RunHealth judgeRun(const PipelineSummary& summary, const SourceFacts& source, const HealthLimits& limits) {
  const EstimatorCounts e = countEstimatorEvents(summary);
  Judge judge;
  judgeFailures(summary, e, source, limits, judge);
  judgeDegradations(summary, e, limits, judge);
  if (source.issues > 0)
    judge.degrade(std::to_string(source.issues) + " row(s) skipped or dropped by the reader (events)");
  if (source.missing_images > 0 && summary.counts.frames > 0) {
    judge.degrade(std::to_string(source.missing_images) + " listed image(s) absent from the recording");
  }
  return judge.result();
}

}  // namespace hvio::pipeline
