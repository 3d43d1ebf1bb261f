// Writes the run folder (docs/architecture.md "Run folder"): trajectory.tum (every frame,
// body = IMU, seconds), keyframes.tum, landmarks.ply, timing.csv, run.json.
// It is the pipeline's sink: states and timings stream to "<name>.partial" files that are
// renamed when the run closes, so a crashed or interrupted run never shows a complete-looking
// file. A segment after the first (the estimator restarted) is marked by a comment line in
// both trajectories and listed in run.json.
#pragma once

#include <gtsam/geometry/Pose3.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hvio/pipeline/pipeline.h"
#include "hvio/pipeline/run_health.h"

namespace hvio::pipeline {

/// Something a source skipped or repaired while reading, by file and line.
enum class SourceNoteKind { kNonFinite, kStamp, kOther };
const char* toString(SourceNoteKind kind);  ///< run.json's event kind: nan_measurement, time_jump, source

struct SourceNote {
  SourceNoteKind kind = SourceNoteKind::kOther;
  std::string detail;
};

/// What the run's caller knows that the pipeline does not.
struct RunContext {
  std::string sequence;       ///< the recording, as named on the command line
  std::string source_format;  ///< asl, mcap, bag, aqualoc_raw, ...
  std::string config_path;
  nlohmann::json config;                 ///< the resolved config (echo)
  std::vector<SourceNote> source_notes;  ///< what the reader skipped or repaired, by name
  int missing_images = 0;                ///< listed by the source but absent
  double wall_s = 0, pipeline_cpu_s = 0, decode_cpu_s = 0;
  bool interrupted = false;  ///< stopped by the user (Ctrl-C): the run is incomplete
};

class RunReport : public PipelineSink {
 public:
  explicit RunReport(const std::string& out_dir);  ///< creates the folder; OutputError-like InputError if it cannot
  ~RunReport() override;

  void onSegment(const Segment& segment) override;
  void onState(const backend::EstimatorState& state) override;
  void onTiming(const FrameTiming& timing) override;
  /// features.csv: one row per observation (header in run_report.cpp), written when asked.
  void onFeatures(const FrameFeatures& features) override;

  /// run.json's content from the summary (pure: also what tests check).
  static nlohmann::json runJson(const PipelineSummary& summary, const RunContext& context,
                                const std::vector<double>& rss_mb_per_minute);
  /// Writes keyframes.tum, landmarks.ply, run.json and renames the streams into place (an
  /// interrupted run keeps them as .partial). Returns run.json's content.
  nlohmann::json close(const PipelineSummary& summary, const RunContext& context);
  /// A run that stopped with an error before it could close: run.json says failed, why.
  void fail(const std::string& why, const RunContext& context);

  const std::string& dir() const { return dir_; }
  static std::string tumLine(TimeNs t_ns, const gtsam::Pose3& T_w_b);

 private:
  std::string dir_;
  std::ofstream trajectory_, timing_, features_;
  std::vector<double> rss_mb_per_minute_;
  TimeNs t_first_ns_ = -1;
  bool closed_ = false;
};

/// Writes `text` to `path` atomically (temporary file in the same folder, then rename).
void writeFileAtomically(const std::string& path, const std::string& text);

/// Resident memory of the process now, MB (0 where /proc is absent).
double residentMb();

}  // namespace hvio::pipeline
