#include "hvio/pipeline/loop_report.h"

#include <iomanip>
#include <sstream>

#include "hvio/pipeline/run_report.h"

namespace hvio::pipeline {

namespace {

std::string segmentLine(const Segment& s) {
  return "# segment " + std::to_string(s.index) + " from t_ns=" + std::to_string(s.t_start_ns) + ": " + s.reason +
         " (a new world frame: evaluate it on its own)\n";
}

std::string loopRow(const loop::LoopRecord& r) {
  const gtsam::Quaternion q = r.T_query_match.rotation().toQuaternion();
  const gtsam::Point3 p = r.T_query_match.translation();
  std::ostringstream os;
  os << r.t_query_ns << "," << r.t_match_ns << std::setprecision(9) << std::fixed << "," << p.x() << "," << p.y() << ","
     << p.z() << "," << q.x() << "," << q.y() << "," << q.z() << "," << q.w() << "," << r.inliers << ","
     << std::setprecision(4) << r.score << "," << (r.accepted ? 1 : 0) << "," << r.reason << "\n";
  return os.str();
}

}  // namespace

void writeLoopFiles(const std::string& dir, const PipelineSummary& summary) {
  bool any = false;
  std::ostringstream kf, traj, loops;
  kf << "# timestamp[s] tx ty tz qx qy qz qw  (pose-graph nodes, T_map_b after the final loop-closure solve)\n";
  traj << "# timestamp[s] tx ty tz qx qy qz qw  (every frame, T_map_b: live pose corrected by its latest node)\n";
  loops << "t_query_ns,t_match_ns,x,y,z,qx,qy,qz,qw,inliers,score,accepted,reason\n";
  for (const auto& seg : summary.segments) {
    if (!seg.loop) continue;
    any = true;
    if (seg.segment.index > 0) {
      kf << segmentLine(seg.segment);
      traj << segmentLine(seg.segment);
    }
    for (const auto& n : seg.loop->nodes) kf << RunReport::tumLine(n.t_ns, n.T_w_b_optimised);
    for (const auto& [t, T] : seg.loop->frames_optimised) traj << RunReport::tumLine(t, T);
    for (const auto& r : seg.loop->loops) loops << loopRow(r);
  }
  if (!any) return;
  writeFileAtomically(dir + "/keyframes_optimised.tum", kf.str());
  writeFileAtomically(dir + "/trajectory_optimised.tum", traj.str());
  writeFileAtomically(dir + "/loops.csv", loops.str());
}

nlohmann::json loopJson(const PipelineSummary& summary) {
  nlohmann::json segments = nlohmann::json::array();
  int accepted = 0;
  double cpu_s = 0;
  for (const auto& seg : summary.segments) {
    if (!seg.loop) continue;
    nlohmann::json j = seg.loop->toJson();
    j["segment"] = seg.segment.index;
    accepted += seg.loop->counts.accepted;
    cpu_s += seg.loop->counts.thread_cpu_s;
    segments.push_back(j);
  }
  if (segments.empty()) {
    nlohmann::json off = {{"enabled", false}};
    if (!summary.loop_note.empty()) off["note"] = summary.loop_note;
    return off;
  }
  return {{"enabled", true}, {"accepted", accepted}, {"thread_cpu_s", cpu_s}, {"segments", segments}};
}

}  // namespace hvio::pipeline
