#include "hvio/pipeline/run_report.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "hvio/commands.h"
#include "hvio/core/errors.h"
#include "hvio/frontend/reliability_weight.h"
#include "hvio/pipeline/census_report.h"
#include "hvio/pipeline/loop_report.h"

namespace hvio::pipeline {

namespace fs = std::filesystem;

namespace {

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  return v[i];
}

std::string segmentComment(const Segment& s) {
  std::ostringstream os;
  os << "# segment " << s.index << " from t_ns=" << s.t_start_ns << ": " << s.reason
     << " (a new world frame: evaluate it on its own)\n";
  return os.str();
}

nlohmann::json poseRows(const gtsam::Pose3& T) {
  nlohmann::json m = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) m.push_back({T.matrix()(i, 0), T.matrix()(i, 1), T.matrix()(i, 2), T.matrix()(i, 3)});
  return m;
}

nlohmann::json eventsJson(const PipelineSummary& s, const RunContext& c) {
  nlohmann::json events = nlohmann::json::array();
  for (const auto& note : c.source_notes) {
    events.push_back({{"t_ns", nullptr}, {"kind", toString(note.kind)}, {"detail", note.detail}});
  }
  for (const auto& e : s.events) {
    events.push_back({{"t_ns", e.t_ns}, {"kind", toString(e.kind)}, {"detail", e.detail}, {"size", e.size}});
  }
  for (const auto& seg : s.segments) {
    for (const auto& e : seg.events) {
      const std::string kind = backend::toString(e.kind);
      events.push_back({{"t_ns", e.t_ns}, {"kind", kind}, {"detail", e.detail}, {"segment", seg.segment.index}});
    }
  }
  return events;
}

nlohmann::json timingJson(const PipelineSummary& s, const RunContext& c, const std::vector<double>& rss) {
  const double seq_s = nsToSeconds(s.t_last_ns - s.t_first_ns);  // first to last frame fed
  // realtime_factor: sequence time / wall time (images decoded beside the pipeline);
  // realtime_factor_cpu: sequence time / the pipeline thread's CPU time (front-end + estimator,
  // single-threaded, unaffected by other processes); decode_cpu_s: the decoding thread's.
  return {{"wall_s", c.wall_s},
          {"sequence_s", seq_s},
          {"realtime_factor", c.wall_s > 0 ? seq_s / c.wall_s : 0.0},
          {"pipeline_cpu_s", c.pipeline_cpu_s},
          {"realtime_factor_cpu", c.pipeline_cpu_s > 0 ? seq_s / c.pipeline_cpu_s : 0.0},
          {"decode_cpu_s", c.decode_cpu_s},
          {"total_cpu_ms_median", percentile(s.frame_cpu_ms, 0.5)},
          {"total_cpu_ms_p99", percentile(s.frame_cpu_ms, 0.99)},
          {"rss_mb_per_minute", rss},
          {"rss_mb_end", residentMb()},
          {"frontend_ms_median", percentile(s.frontend_ms, 0.5)},
          {"backend_ms_median", percentile(s.backend_ms, 0.5)},
          {"total_ms_median", percentile(s.total_ms, 0.5)},
          {"total_ms_p99", percentile(s.total_ms, 0.99)}};
}

}  // namespace

const char* toString(SourceNoteKind kind) {
  switch (kind) {
    case SourceNoteKind::kNonFinite:
      return "nan_measurement";
    case SourceNoteKind::kStamp:
      return "time_jump";
    case SourceNoteKind::kOther:
      return "source";
  }
  return "source";
}

double residentMb() {
  std::ifstream statm("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(statm >> pages_total >> pages_resident)) return 0.0;
  return static_cast<double>(pages_resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

void writeFileAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw InputError(path + ": cannot write");
    out << text;
    if (!out) throw InputError(path + ": write failed (disk full?)");
  }
  fs::rename(tmp, path);
}

std::string RunReport::tumLine(TimeNs t_ns, const gtsam::Pose3& T) {
  const gtsam::Quaternion q = T.rotation().toQuaternion();
  std::ostringstream os;
  // Seconds with 9 decimals keep every nanosecond of the stamp.
  os << t_ns / kNsPerSecond << "." << std::setw(9) << std::setfill('0') << t_ns % kNsPerSecond << std::setfill(' ');
  os << std::setprecision(9) << std::fixed << " " << T.x() << " " << T.y() << " " << T.z() << " " << q.x() << " "
     << q.y() << " " << q.z() << " " << q.w() << "\n";
  return os.str();
}

RunReport::RunReport(const std::string& out_dir) : dir_(out_dir) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw InputError(dir_ + ": cannot create the run folder (" + ec.message() + ")");
  trajectory_.open(dir_ + "/trajectory.tum.partial");
  timing_.open(dir_ + "/timing.csv.partial");
  if (!trajectory_ || !timing_) throw InputError(dir_ + ": cannot write into the run folder");
  trajectory_ << "# timestamp[s] tx ty tz qx qy qz qw  (T_w_b, body = IMU frame, every frame)\n";
  timing_ << "t_ns,frontend_ms,backend_ms,total_ms,frontend_cpu_ms,backend_cpu_ms\n";
}

RunReport::~RunReport() = default;

void RunReport::onSegment(const Segment& segment) {
  if (segment.index > 0) trajectory_ << segmentComment(segment);
}

void RunReport::onState(const backend::EstimatorState& s) {
  if (!s.initialised) return;
  trajectory_ << tumLine(s.t_ns, s.T_w_b);
}

void RunReport::onFeatures(const FrameFeatures& f) {
  if (!features_.is_open()) {
    features_.open(dir_ + "/features.csv.partial");
    if (!features_) throw InputError(dir_ + ": cannot write features.csv into the run folder");
    features_ << "t_ns,track_id,u0,v0,xn0_x,xn0_y,has_right,xn1_x,xn1_y";
    for (const auto& name : frontend::evidenceFeatureNames()) features_ << "," << name;
    features_ << ",weight\n";
    features_ << std::setprecision(7);
  }
  for (const auto& o : f.obs) {
    features_ << f.t_ns << "," << o.track_id << "," << o.uv0.x << "," << o.uv0.y << "," << o.xn0.x << "," << o.xn0.y
              << "," << int(o.has_right) << "," << (o.has_right ? o.xn1.x : 0.f) << ","
              << (o.has_right ? o.xn1.y : 0.f);
    for (float v : o.evidence.asArray()) features_ << "," << v;
    features_ << "," << o.weight << "\n";
  }
}

void RunReport::onTiming(const FrameTiming& t) {
  timing_ << t.t_ns << "," << t.frontend_ms << "," << t.backend_ms << "," << t.total_ms << "," << t.frontend_cpu_ms
          << "," << t.backend_cpu_ms << "\n";
  // Memory over the run, once a minute of sequence time: a long dive must stay flat.
  if (t_first_ns_ < 0) t_first_ns_ = t.t_ns;
  if (nsToSeconds(t.t_ns - t_first_ns_) >= 60.0 * static_cast<double>(rss_mb_per_minute_.size())) {
    rss_mb_per_minute_.push_back(residentMb());
  }
}

nlohmann::json RunReport::runJson(const PipelineSummary& s, const RunContext& c, const std::vector<double>& rss) {
  const RunHealth health = judgeRun(s, {c.interrupted, static_cast<int>(c.source_notes.size()), c.missing_images});
  nlohmann::json info;
  info["status"] = toString(health.status);
  info["reasons"] = health.reasons;
  info["sequence"] = c.sequence;
  info["source_format"] = c.source_format;
  info["config_path"] = c.config_path;
  info["config"] = c.config;
  info["versions"] = commands::versions();
  info["mode"] = s.stereo ? "stereo" : "mono";
  const EstimatorCounts e = countEstimatorEvents(s);
  nlohmann::json segments = nlohmann::json::array();
  for (const auto& seg : s.segments) {
    segments.push_back({{"index", seg.segment.index},
                        {"t_start_ns", seg.segment.t_start_ns},
                        {"reason", seg.segment.reason},
                        {"keyframes", seg.keyframes.size()}});
  }
  const auto& n = s.counts;
  info["counts"] = {{"frames", n.frames},
                    {"keyframes", n.keyframes},
                    {"imu_samples", n.imu_samples},
                    {"pressure_samples", n.pressure_samples},
                    {"missing_images", c.missing_images},
                    {"unpaired_stereo", n.unpaired_stereo},
                    {"unpaired_right", n.unpaired_right},
                    {"bad_frames", n.bad_frames},
                    {"reinitialisations", e.reinitialisations},
                    {"imu_rejected", n.imu_rejected},
                    {"stamps_dropped", n.stamps_dropped},
                    {"frames_without_imu", n.frames_without_imu},
                    {"initialised_frames", n.initialised_frames},
                    {"segments", s.segments.size()}};
  info["segments"] = segments;
  info["events"] = eventsJson(s, c);
  info["failures"] = {
      {"divergences", e.divergences}, {"gaps", e.imu_gaps + e.visual_gaps}, {"bad_frames", s.bad_frames}};
  info["health"] = {
      {"visual_gap_s", s.visual_gap_s}, {"max_step_m", s.max_step_m}, {"max_step_speed_mps", s.max_step_speed_mps}};
  if (!s.segments.empty() && s.segments.back().extrinsic) {
    // estimate_extrinsic: the mount the estimator ended with, and how far it is from the calibration.
    const auto& e = *s.segments.back().extrinsic;
    info["extrinsic_T_b_c0"] = {{"calibrated", poseRows(e.calibrated)},
                                {"estimated", poseRows(e.estimated)},
                                {"rotation_change_deg", e.rotation_change_deg},
                                {"translation_change_m", e.translation_change_m}};
  }
  info["warnings"] = s.warnings;
  info["loop"] = loopJson(s);
  info["census"] = censusRunJson(s);
  info["timing"] = timingJson(s, c, rss);
  return info;
}

nlohmann::json RunReport::close(const PipelineSummary& summary, const RunContext& context) {
  if (closed_) throw std::logic_error("RunReport closed twice");
  closed_ = true;
  std::ostringstream kf, ply_rows;
  kf << "# timestamp[s] tx ty tz qx qy qz qw  (keyframes, T_w_b, latest estimate)\n";
  size_t n_landmarks = 0;
  for (const auto& seg : summary.segments) {
    if (seg.segment.index > 0) kf << segmentComment(seg.segment);
    for (const auto& [t, T] : seg.keyframes) kf << tumLine(t, T);
    for (const auto& l : seg.landmarks) {
      ply_rows << l.p_w.x() << " " << l.p_w.y() << " " << l.p_w.z() << " " << l.track_id << " " << l.n_observations
               << " " << seg.segment.index << "\n";
      ++n_landmarks;
    }
  }
  writeFileAtomically(dir_ + "/keyframes.tum", kf.str());
  std::ostringstream ply;
  ply << "ply\nformat ascii 1.0\ncomment hybrid_vio landmarks, world frame of their segment, metres\nelement vertex "
      << n_landmarks << "\nproperty float x\nproperty float y\nproperty float z\nproperty int track_id\n"
      << "property int n_observations\nproperty int segment\nend_header\n"
      << ply_rows.str();
  writeFileAtomically(dir_ + "/landmarks.ply", ply.str());
  writeLoopFiles(dir_, summary);
  writeCensusFiles(dir_, summary);
  trajectory_.close();
  timing_.close();
  const bool has_features = features_.is_open();
  features_.close();
  if (!context.interrupted) {  // an interrupted run keeps its streams as .partial: incomplete
    fs::rename(dir_ + "/trajectory.tum.partial", dir_ + "/trajectory.tum");
    fs::rename(dir_ + "/timing.csv.partial", dir_ + "/timing.csv");
    if (has_features) fs::rename(dir_ + "/features.csv.partial", dir_ + "/features.csv");
  }
  nlohmann::json info = runJson(summary, context, rss_mb_per_minute_);
  writeFileAtomically(dir_ + "/run.json", info.dump(2) + "\n");
  return info;
}

void RunReport::fail(const std::string& why, const RunContext& context) {
  if (closed_) return;
  closed_ = true;
  trajectory_.close();
  timing_.close();
  nlohmann::json info = {{"status", "failed"},
                         {"reasons", {why}},
                         {"error", why},
                         {"sequence", context.sequence},
                         {"config_path", context.config_path}};
  writeFileAtomically(dir_ + "/run.json", info.dump(2) + "\n");
}

}  // namespace hvio::pipeline
