// One run of a recording into a run folder: a Pipeline behind a StreamRunner with a RunReport
// as its sink, fed by any source (the C++ ASL source here, the Python readers through the
// extension). The folder is written beside its final place and moved there complete.
#pragma once

#include <atomic>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "hvio/pipeline/pipeline.h"
#include "hvio/pipeline/run_report.h"
#include "hvio/pipeline/stream_messages.h"
#include "hvio/pipeline/stream_runner.h"
#include "hvio/runtime_options.h"

namespace hvio::pipeline {

/// A folder written under a temporary name beside `final_dir` and renamed onto it by commit():
/// a reader never sees half a run, and a run never mixes with files of an earlier one.
class StagedFolder {
 public:
  /// InputError if final_dir exists, is not empty and overwrite is false (naming it).
  StagedFolder(const std::string& final_dir, bool overwrite);
  ~StagedFolder();  ///< removes the staging folder if commit() was not reached
  const std::string& path() const { return staging_; }
  /// Whether anything was written into the staging folder.
  bool written() const;
  /// Replaces final_dir with the staging folder (the old one is removed after the rename).
  void commit();

 private:
  std::string final_, staging_;
  bool committed_ = false;
};

class RecordingRun {
 public:
  RecordingRun(const std::string& out_dir, const RuntimeOptions& options, const RigCalibration& rig,
               RunContext context);
  ~RecordingRun();

  /// The source's next message, in time order; false once the run stopped.
  bool push(Message message);
  /// The end of the recording: waits for the pipeline, writes the run folder, returns run.json.
  /// `stop` (optional) is polled while waiting: set, the run is cancelled and marked interrupted.
  nlohmann::json finish(const std::atomic<bool>* stop = nullptr);
  /// Stops soon (Ctrl-C); finish() then writes an interrupted run.
  void cancel();
  /// Waits up to timeout_ms for the pipeline to drain what was pushed (for callers that poll).
  bool waitDone(int timeout_ms) { return runner_->waitDone(timeout_ms); }
  /// What a streaming reader skipped or repaired, known only once it has been read through.
  void addSourceNotes(const std::vector<std::string>& notes, int missing_images) {
    for (const auto& n : notes) context_.source_notes.push_back({SourceNoteKind::kOther, n});
    context_.missing_images += missing_images;
  }

 private:
  RunContext context_;
  std::unique_ptr<RunReport> report_;
  std::unique_ptr<Pipeline> pipeline_;
  std::unique_ptr<StreamRunner> runner_;
  double wall0_ms_ = 0;
  bool finished_ = false;
};

struct RunRequest {
  std::string sequence_dir;                 ///< ASL folder (with or without the mav0/ level)
  std::string out_dir;                      ///< run folder to write (itself, no staging: callers stage)
  std::string config_path;                  ///< echoed into run.json
  double max_duration_s = 0;                ///< > 0: stop after this much sequence time
  const std::atomic<bool>* stop = nullptr;  ///< set (e.g. by SIGINT): stop within a frame
};

/// Runs an ASL folder; returns the summary also written to run.json. Bad input files raise
/// InputError before anything runs; trouble during the run (bad frames, gaps, divergence,
/// clock jumps) is reported in run.json's status, reasons and events.
nlohmann::json runAslSequence(const RunRequest& request, const RuntimeOptions& options);

}  // namespace hvio::pipeline
