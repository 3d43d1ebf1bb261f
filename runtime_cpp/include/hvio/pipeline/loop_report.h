// The loop closer's part of the run folder (docs/loop_closure.md): keyframes_optimised.tum (the
// pose-graph nodes after the final solve), trajectory_optimised.tum (every frame, corrected by
// its latest node), loops.csv (one row per candidate that reached a pose), run.json's `loop`.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "hvio/pipeline/pipeline.h"

namespace hvio::pipeline {

/// Writes the files when a segment ran loop closure; nothing otherwise.
void writeLoopFiles(const std::string& dir, const PipelineSummary& summary);
/// run.json's `loop`: {"enabled": false} when no segment ran it (with the note why, if any).
nlohmann::json loopJson(const PipelineSummary& summary);

}  // namespace hvio::pipeline
