#include "hvio/io/asl_source.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "hvio/core/errors.h"
#include "hvio/io/asl_imu_reader.h"
#include "hvio/io/csv_cells.h"
#include "hvio/io/euroc_calibration.h"
#include "hvio/io/stamp_filter.h"

namespace hvio::io {

namespace fs = std::filesystem;

namespace {

// The IMU and pressure run this far past the last frame, so the pipeline sees it covered.
constexpr double kSensorTailS = 0.1;

std::string mav0Of(const std::string& dir) {
  if (fs::is_directory(fs::path(dir) / "mav0")) return (fs::path(dir) / "mav0").string();
  if (fs::is_directory(fs::path(dir) / "imu0")) return dir;
  throw InputError(dir + ": not an ASL folder (no mav0/imu0)");
}

// hybrid_vio's extension of sensor.yaml: t_imu = t_cam + time_offset_ns (absent: 0).
TimeNs timeOffsetNs(const std::string& sensor_yaml) {
  std::ifstream in(sensor_yaml);
  std::stringstream text;
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("%YAML", 0) != 0) text << line << "\n";
  try {
    const YAML::Node n = YAML::Load(text.str());
    return n["time_offset_ns"] ? n["time_offset_ns"].as<long long>() : 0;
  } catch (const YAML::Exception& e) {
    throw InputError(sensor_yaml + ": field 'time_offset_ns' is not an integer of nanoseconds (" + e.what() + ")");
  }
}

// Pressure extension of the ASL layout: pressure0/data.csv "#timestamp [ns],pressure [Pa],depth [m]".
std::vector<PressureSample> readPressure(const std::string& mav0) {
  std::vector<PressureSample> out;
  const std::string path = mav0 + "/pressure0/data.csv";
  std::ifstream in(path);
  if (!in) return out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string t, pa, depth;
    std::getline(ss, t, ',');
    std::getline(ss, pa, ',');
    std::getline(ss, depth, ',');
    PressureSample s;
    s.t_ns = stampCell(t, path, line_no);
    s.pressure_pa = numberCell(pa, path, line_no, "pressure");
    s.depth_m = numberCell(depth, path, line_no, "depth");
    out.push_back(s);
  }
  return out;
}

}  // namespace

AslRecording readAslRecording(const std::string& dir, TimeNs max_jump_ns) {
  AslRecording r;
  r.mav0 = mav0Of(dir);
  const bool stereo = fs::is_directory(r.mav0 + "/cam1");
  r.rig.left = readEurocCameraYaml(r.mav0 + "/cam0/sensor.yaml", "cam0");
  if (stereo) r.rig.right = readEurocCameraYaml(r.mav0 + "/cam1/sensor.yaml", "cam1");
  r.time_offset_ns = timeOffsetNs(r.mav0 + "/cam0/sensor.yaml");
  const std::string imu_csv = r.mav0 + "/imu0/data.csv";
  r.imu = readAslImuCsv(imu_csv, &r.nonfinite_notes);
  dropStampOutliers(
      &r.imu, [](const ImuSample& s) { return s.t_ns; }, max_jump_ns, imu_csv, &r.stamp_notes);
  r.pressure = readPressure(r.mav0);
  dropStampOutliers(
      &r.pressure, [](const PressureSample& s) { return s.t_ns; }, max_jump_ns, r.mav0 + "/pressure0/data.csv",
      &r.stamp_notes);
  r.cams[0] = readAslImageList(r.mav0 + "/cam0", max_jump_ns, &r.stamp_notes);
  if (stereo) r.cams[1] = readAslImageList(r.mav0 + "/cam1", max_jump_ns, &r.stamp_notes);
  return r;
}

namespace {

// The stamp after which nothing is pushed (frames: their own limit; sensors: a tail past it).
TimeNs lastFrameStamp(const AslRecording& r, double max_duration_s) {
  const auto& left = r.cams[0].frames;
  if (left.empty()) return 0;
  const TimeNs t_first = left.front().t_ns + r.time_offset_ns;
  TimeNs t_last = left.back().t_ns + r.time_offset_ns;
  if (max_duration_s > 0) t_last = std::min(t_last, t_first + secondsToNs(max_duration_s));
  return t_last;
}

}  // namespace

void streamAsl(const AslRecording& r, double max_duration_s, const std::function<bool(pipeline::Message)>& push) {
  const TimeNs frames_end = lastFrameStamp(r, max_duration_s);
  const TimeNs sensors_end = r.imu.empty() ? 0 : frames_end + secondsToNs(kSensorTailS);
  size_t i_imu = 0, i_p = 0, i_cam[2] = {0, 0};
  const int n_cams = r.rig.right ? 2 : 1;
  // A k-way merge by stamp; at equal stamps the stream order IMU, pressure, cam0, cam1.
  while (true) {
    int best = -1;
    TimeNs best_t = 0;
    auto consider = [&](int stream, bool has, TimeNs t) {
      if (has && (best < 0 || t < best_t)) best = stream, best_t = t;
    };
    consider(0, i_imu < r.imu.size() && r.imu[i_imu].t_ns <= sensors_end, i_imu < r.imu.size() ? r.imu[i_imu].t_ns : 0);
    consider(1, i_p < r.pressure.size() && r.pressure[i_p].t_ns <= sensors_end,
             i_p < r.pressure.size() ? r.pressure[i_p].t_ns : 0);
    for (int c = 0; c < n_cams; ++c) {
      const auto& f = r.cams[c].frames;
      const bool has = i_cam[c] < f.size() && f[i_cam[c]].t_ns + r.time_offset_ns <= frames_end;
      consider(2 + c, has, has ? f[i_cam[c]].t_ns + r.time_offset_ns : 0);
    }
    if (best < 0) return;
    pipeline::Message m;
    if (best == 0) {
      m = r.imu[i_imu++];
    } else if (best == 1) {
      m = r.pressure[i_p++];
    } else {
      const int c = best - 2;
      const AslImageEntry& e = r.cams[c].frames[i_cam[c]++];
      pipeline::ImageMessage img;
      img.t_ns = best_t;
      img.cam_id = c;
      img.image.source = e.path;
      img.image.path = e.path;
      m = std::move(img);
    }
    if (!push(std::move(m))) return;
  }
}

}  // namespace hvio::io
