// The census's part of the run folder (docs/census.md): animals.csv, census.json, run.json's `census`.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "hvio/pipeline/pipeline.h"

namespace hvio::pipeline {

/// Writes animals.csv and census.json when a segment ran the census; nothing otherwise.
void writeCensusFiles(const std::string& dir, const PipelineSummary& summary);
/// run.json's `census`: enabled, counts per species, CPU of the census thread.
nlohmann::json censusRunJson(const PipelineSummary& summary);

}  // namespace hvio::pipeline
