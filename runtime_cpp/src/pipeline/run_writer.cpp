#include "hvio/pipeline/run_writer.h"

#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "hvio/core/errors.h"

namespace hvio::pipeline {

namespace fs = std::filesystem;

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

std::string RunWriter::tumLine(TimeNs t_ns, const gtsam::Pose3& T) {
  const gtsam::Quaternion q = T.rotation().toQuaternion();
  std::ostringstream os;
  // Seconds with 9 decimals keep every nanosecond of the stamp.
  os << t_ns / kNsPerSecond << "." << std::setw(9) << std::setfill('0') << t_ns % kNsPerSecond << std::setfill(' ');
  os << std::setprecision(9) << std::fixed << " " << T.x() << " " << T.y() << " " << T.z() << " " << q.x() << " "
     << q.y() << " " << q.z() << " " << q.w() << "\n";
  return os.str();
}

RunWriter::RunWriter(const std::string& out_dir) : dir_(out_dir) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw InputError(dir_ + ": cannot create the run folder (" + ec.message() + ")");
  trajectory_.open(dir_ + "/trajectory.tum.partial");
  timing_.open(dir_ + "/timing.csv.partial");
  if (!trajectory_ || !timing_) throw InputError(dir_ + ": cannot write into the run folder");
  trajectory_ << "# timestamp[s] tx ty tz qx qy qz qw  (T_w_b, body = IMU frame, every frame)\n";
  timing_ << "t_ns,frontend_ms,backend_ms,total_ms,frontend_cpu_ms,backend_cpu_ms\n";
}

RunWriter::~RunWriter() = default;

void RunWriter::addState(const backend::EstimatorState& s) {
  if (!s.initialised) return;
  trajectory_ << tumLine(s.t_ns, s.T_w_b);
}

void RunWriter::addTiming(const FrameTiming& t) {
  timing_ << t.t_ns << "," << t.frontend_ms << "," << t.backend_ms << "," << t.total_ms << "," << t.frontend_cpu_ms
          << "," << t.backend_cpu_ms << "\n";
}

void RunWriter::close(const std::vector<std::pair<TimeNs, gtsam::Pose3>>& keyframes,
                      const std::vector<backend::LandmarkEstimate>& landmarks, const nlohmann::json& run_info) {
  if (closed_) return;
  closed_ = true;
  std::ostringstream kf;
  kf << "# timestamp[s] tx ty tz qx qy qz qw  (keyframes, T_w_b, latest estimate)\n";
  for (const auto& [t, T] : keyframes) kf << tumLine(t, T);
  writeFileAtomically(dir_ + "/keyframes.tum", kf.str());

  std::ostringstream ply;
  ply << "ply\nformat ascii 1.0\ncomment hybrid_vio landmarks, world frame, metres\nelement vertex "
      << landmarks.size() << "\nproperty float x\nproperty float y\nproperty float z\nproperty int track_id\n"
      << "property int n_observations\nend_header\n";
  for (const auto& l : landmarks)
    ply << l.p_w.x() << " " << l.p_w.y() << " " << l.p_w.z() << " " << l.track_id << " " << l.n_observations << "\n";
  writeFileAtomically(dir_ + "/landmarks.ply", ply.str());

  trajectory_.close();
  timing_.close();
  fs::rename(dir_ + "/trajectory.tum.partial", dir_ + "/trajectory.tum");
  fs::rename(dir_ + "/timing.csv.partial", dir_ + "/timing.csv");
  writeFileAtomically(dir_ + "/run.json", run_info.dump(2) + "\n");
}

}  // namespace hvio::pipeline
