// The whole onboard pipeline on an ASL folder: readers -> front-end -> estimator -> run folder.
// Used by `hvio-run run` and by the Python extension (`hvio run`), so both are one code path.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "hvio/runtime_options.h"

namespace hvio::pipeline {

struct RunRequest {
  std::string sequence_dir;   ///< ASL folder (with or without the mav0/ level)
  std::string out_dir;        ///< run folder to write
  std::string config_path;    ///< echoed into run.json
  double max_duration_s = 0;  ///< > 0: stop after this much sequence time
};

/// Runs the sequence; returns the summary also written to run.json. Bad input files raise
/// InputError before anything runs; trouble during the run (bad frames, gaps, divergence)
/// is reported in run.json and the run goes on.
nlohmann::json runAslSequence(const RunRequest& request, const RuntimeOptions& options);

}  // namespace hvio::pipeline
