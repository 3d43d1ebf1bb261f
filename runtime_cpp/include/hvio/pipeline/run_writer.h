// Writes the run folder (docs/architecture.md "Run folder"): trajectory.tum (every frame,
// body = IMU, seconds), keyframes.tum, landmarks.ply, timing.csv, run.json.
// Streams go to "<name>.partial" and are renamed when the run closes, so a crashed run keeps
// what it had written and a finished run never shows a half-written file.
#pragma once

#include <gtsam/geometry/Pose3.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hvio/backend/vio_estimator.h"

namespace hvio::pipeline {

struct FrameTiming {
  TimeNs t_ns = 0;
  double frontend_ms = 0, backend_ms = 0, total_ms = 0;  ///< wall time (latency on this machine, load included)
  double frontend_cpu_ms = 0, backend_cpu_ms = 0;         ///< the pipeline thread's CPU time (the work itself)
};

class RunWriter {
 public:
  explicit RunWriter(const std::string& out_dir);  ///< creates the folder; InputError if it cannot
  ~RunWriter();

  void addState(const backend::EstimatorState& state);
  void addTiming(const FrameTiming& timing);
  /// Writes keyframes.tum, landmarks.ply, run.json and renames the streams into place.
  void close(const std::vector<std::pair<TimeNs, gtsam::Pose3>>& keyframes,
             const std::vector<backend::LandmarkEstimate>& landmarks, const nlohmann::json& run_info);

  const std::string& dir() const { return dir_; }
  static std::string tumLine(TimeNs t_ns, const gtsam::Pose3& T_w_b);

 private:
  std::string dir_;
  std::ofstream trajectory_, timing_;
  bool closed_ = false;
};

/// Writes `text` to `path` atomically (temporary file in the same folder, then rename).
void writeFileAtomically(const std::string& path, const std::string& text);

}  // namespace hvio::pipeline
