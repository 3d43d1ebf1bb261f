// Whether a run's output can be trusted (issue #17): ok, degraded (usable, with reasons a user
// must read) or failed (not usable; hvio run / hvio-run exit 5). Judged from what the run
// measured about itself, never from the ground truth.
#pragma once

#include <string>
#include <vector>

#include "hvio/pipeline/pipeline.h"

namespace hvio::pipeline {

enum class RunStatus { kOk, kDegraded, kFailed };
const char* toString(RunStatus status);

struct RunHealth {
  RunStatus status = RunStatus::kOk;
  std::vector<std::string> reasons;  ///< one line each, with the numbers behind it
};

/// Thresholds of the judgement, each with why it is where it is.
struct HealthLimits {
  int failed_divergences = 5;                  ///< repeated divergences: the estimate keeps breaking
  double failed_uncovered_fraction = 0.5;      ///< less than half the frames with a state
  double degraded_visual_gap_fraction = 0.25;  ///< a quarter of the keyframe time IMU-only
  double degraded_start_wait_s = 1.0;          ///< a start that waited longer for stereo features
  double max_speed_mps = 4.0;                  ///< a step between frames faster than this is a jump
};

/// What the estimator's events say, over every segment.
struct EstimatorCounts {
  int divergences = 0, imu_gaps = 0, visual_gaps = 0, reinitialisations = 0;
  double start_wait_s = 0;  ///< the longest wait of a start for stereo features, s
};
EstimatorCounts countEstimatorEvents(const PipelineSummary& summary);

/// What the source knows about the recording that the pipeline did not see.
struct SourceFacts {
  bool interrupted = false;  ///< stopped by the user before the end
  int issues = 0;            ///< rows the reader skipped or dropped
  int missing_images = 0;    ///< listed by the recording, absent
};

RunHealth judgeRun(const PipelineSummary& summary, const SourceFacts& source, const HealthLimits& limits = {});

}  // namespace hvio::pipeline
