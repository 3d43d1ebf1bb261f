#include "hvio/pipeline/census_report.h"

#include "hvio/pipeline/run_report.h"

namespace hvio::pipeline {

namespace {

// The segment the files describe: one world frame per segment, the census of the longest one.
const SegmentResult* censusSegment(const PipelineSummary& s) {
  const SegmentResult* best = nullptr;
  for (const auto& seg : s.segments) {
    if (seg.census && (!best || seg.census->counts.frames > best->census->counts.frames)) best = &seg;
  }
  return best;
}

}  // namespace

void writeCensusFiles(const std::string& dir, const PipelineSummary& summary) {
  const SegmentResult* seg = censusSegment(summary);
  if (!seg) return;
  nlohmann::json j = seg->census_json;
  j["segment"] = seg->segment.index;
  j["world_frame"] = seg->loop ? "trajectory_optimised.tum" : "trajectory.tum";
  writeFileAtomically(dir + "/animals.csv", census::animalsCsv(*seg->census));
  writeFileAtomically(dir + "/census.json", j.dump(2) + "\n");
}

nlohmann::json censusRunJson(const PipelineSummary& summary) {
  const SegmentResult* seg = censusSegment(summary);
  if (!seg) return {{"enabled", false}};
  nlohmann::json counts = nlohmann::json::object();
  for (const auto& [name, v] : seg->census_json["species"].items()) counts[name] = v["count"];
  double cpu_s = 0;
  for (const auto& s : summary.segments)
    if (s.census) cpu_s += s.census->thread_cpu_s;
  return {{"enabled", true},
          {"segment", seg->segment.index},
          {"source", seg->census->source},
          {"animals", counts},
          {"keyframes_skipped", seg->census->keyframes_skipped},
          {"thread_cpu_s", cpu_s}};
}

}  // namespace hvio::pipeline
