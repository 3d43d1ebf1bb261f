#include "hvio/pipeline/pipeline.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/core/utility.hpp>
#include <sstream>

#include "hvio/backend/vio_estimator.h"
#include "hvio/commands.h"
#include "hvio/core/errors.h"
#include "hvio/core/thread_clock.h"
#include "hvio/frontend/frontend.h"
#include "hvio/io/asl_image_reader.h"
#include "hvio/io/asl_imu_reader.h"
#include "hvio/io/euroc_calibration.h"
#include "hvio/io/image_prefetcher.h"
#include "hvio/pipeline/gyro_rotation.h"
#include "hvio/pipeline/run_writer.h"

namespace hvio::pipeline {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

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
  const YAML::Node n = YAML::Load(text.str());
  return n["time_offset_ns"] ? n["time_offset_ns"].as<long long>() : 0;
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
    try {
      s.t_ns = std::stoll(t);
      if (!pa.empty()) s.pressure_pa = std::stod(pa);
      if (!depth.empty() && depth != "\r") s.depth_m = std::stod(depth);
    } catch (const std::exception&) {
      throw InputError(path + ":" + std::to_string(line_no) + ": malformed row '" + line + "'");
    }
    if (!out.empty() && s.t_ns <= out.back().t_ns) {
      throw InputError(path + ":" + std::to_string(line_no) + ": column 'timestamp' value " + t +
                       " ns is not after the previous row");
    }
    out.push_back(s);
  }
  return out;
}

backend::CameraGeometry geometryOf(const frontend::CameraCalibration& c) {
  backend::CameraGeometry g;
  g.T_b_c = gtsam::Pose3(c.T_b_c);
  g.fx = c.fx;
  g.fy = c.fy;
  g.cx = c.cx;
  g.cy = c.cy;
  return g;
}

// Resident memory of the process now, MB (/proc/self/statm; 0 where there is none).
double residentMb() {
  std::ifstream statm("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(statm >> pages_total >> pages_resident)) return 0.0;
  return static_cast<double>(pages_resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  return v[i];
}

}  // namespace

nlohmann::json runAslSequence(const RunRequest& req, const RuntimeOptions& options) {
  const std::string mav0 = mav0Of(req.sequence_dir);
  // Everything is read and checked before the run starts: a bad file fails fast, by name.
  // Non-finite IMU rows and stamps that jump back are reported in run.json, not fatal.
  std::vector<std::string> imu_skipped;
  const auto imu = io::readAslImuCsv(mav0 + "/imu0/data.csv", &imu_skipped);
  const bool stereo = fs::is_directory(mav0 + "/cam1");
  const auto left_calib = io::readEurocCameraYaml(mav0 + "/cam0/sensor.yaml", "cam0");
  std::optional<frontend::CameraCalibration> right_calib;
  if (stereo) right_calib = io::readEurocCameraYaml(mav0 + "/cam1/sensor.yaml", "cam1");
  const TimeNs offset0 = timeOffsetNs(mav0 + "/cam0/sensor.yaml");
  const auto left_list = io::readAslImageList(mav0 + "/cam0");
  io::AslImageList right_list;
  std::map<TimeNs, std::string> right_by_t;
  if (stereo) {
    right_list = io::readAslImageList(mav0 + "/cam1");
    for (const auto& e : right_list.frames) right_by_t[e.t_ns] = e.path;
  }
  const auto pressure = options.estimator.use_depth ? readPressure(mav0) : std::vector<PressureSample>{};

  cv::setNumThreads(1);  // the speed targets are stated single-threaded
  frontend::Frontend fe(options.frontend, left_calib, right_calib);
  backend::RigGeometry rig;
  rig.cameras.push_back(geometryOf(left_calib));
  if (stereo) rig.cameras.push_back(geometryOf(*right_calib));
  backend::VioEstimator est(options.estimator, options.imu, rig);
  RunWriter writer(req.out_dir);
  const frontend::CameraModel left_model(left_calib);
  std::optional<frontend::CameraModel> right_model;
  if (stereo) right_model.emplace(*right_calib);

  size_t i_imu = 0, i_p = 0;
  int n_frames = 0, n_keyframes = 0, n_unpaired = 0, n_bad_frames = 0;
  std::map<std::string, int> warning_counts;
  std::vector<double> total_ms, fe_ms, be_ms, total_cpu_ms, rss_mb_per_minute;
  std::vector<std::string> bad_frames;
  const TimeNs t_first = left_list.frames.empty() ? 0 : left_list.frames.front().t_ns + offset0;
  // The frames to run, in order; a left image without its right one is counted and skipped.
  std::vector<io::ImageJob> jobs;
  for (const auto& entry : left_list.frames) {
    const TimeNs t = entry.t_ns + offset0;
    if (req.max_duration_s > 0 && nsToSeconds(t - t_first) > req.max_duration_s) break;
    io::ImageJob job{t, entry, std::nullopt};
    if (stereo) {
      auto it = right_by_t.find(entry.t_ns);
      if (it == right_by_t.end()) {
        ++n_unpaired;
        continue;
      }
      job.right = io::AslImageEntry{entry.t_ns, it->second};
    }
    jobs.push_back(std::move(job));
  }
  io::ImagePrefetcher images(std::move(jobs), 4);
  GyroRotation gyro;
  const bool use_gyro_prior = options.frontend.klt.imu_rotation_prior || options.frontend.ransac.use_rotation_prior;
  const Eigen::Matrix3d R_b_c0 = left_calib.T_b_c.topLeftCorner<3, 3>();
  double decode_cpu_ms = 0;
  const auto wall0 = Clock::now();
  // The pipeline thread's own CPU: not the decoding thread's, not other processes'.
  const double cpu0_ms = threadCpuMs();
  io::DecodedFrame img;
  while (images.next(&img)) {
    const TimeNs t = img.t_ns;
    decode_cpu_ms += img.decode_cpu_ms;
    for (; i_imu < imu.size() && imu[i_imu].t_ns <= t; ++i_imu) {
      est.addImu(imu[i_imu]);
      if (use_gyro_prior) gyro.addImu(imu[i_imu]);
    }
    const std::optional<Eigen::Matrix3d> R_b0_b1 = use_gyro_prior ? gyro.take(t) : std::nullopt;
    Eigen::Matrix3d R_c1_c0;
    const Eigen::Matrix3d* rotation_prior = nullptr;
    if (R_b0_b1) {
      R_c1_c0 = cameraRotation(*R_b0_b1, R_b_c0);
      rotation_prior = &R_c1_c0;
    }
    for (; i_p < pressure.size() && pressure[i_p].t_ns <= t; ++i_p) est.addPressure(pressure[i_p]);
    const auto t0 = Clock::now();
    const double cpu_fe0_ms = threadCpuMs();
    frontend::FrontendResult fr;
    try {
      if (!img.error.empty()) throw InputError(img.error);
      // Only keyframes reach the graph: stereo matching for the others would be thrown away.
      const frontend::Frontend::StereoWanted for_keyframes = [&](bool fe_keyframe) {
        return est.wantsKeyframe(t, fe_keyframe);
      };
      fr = stereo ? fe.processStereo(t, img.left, img.right, rotation_prior, for_keyframes)
                  : fe.processMono(t, img.left, rotation_prior);
    } catch (const InputError& e) {
      // A broken image mid-run is a gap, not the end of the dive.
      ++n_bad_frames;
      if (bad_frames.size() < 20) bad_frames.push_back(e.what());
      continue;
    }
    // Count warnings by kind: "cam0: degenerate frame".
    for (const auto& w : fr.warnings) ++warning_counts[w.category()];
    // The back-end wants undistorted normalised coordinates; the front-end owns the models.
    auto& obs = fr.features.obs;
    obs.erase(std::remove_if(obs.begin(), obs.end(), [&](FeatureObs& o) {
                cv::Point2d xy;
                if (!left_model.undistortToNormalised(o.uv0, &xy)) return true;
                o.xn0 = cv::Point2f(static_cast<float>(xy.x), static_cast<float>(xy.y));
                if (o.has_right) {
                  if (right_model->undistortToNormalised(o.uv1, &xy)) {
                    o.xn1 = cv::Point2f(static_cast<float>(xy.x), static_cast<float>(xy.y));
                  } else {
                    o.has_right = false;
                  }
                }
                return false;
              }), obs.end());
    const double fe_time = msSince(t0);
    const auto t1 = Clock::now();
    const double cpu_be0_ms = threadCpuMs();
    const backend::EstimatorState state = est.addFrame(fr.features);
    const double be_cpu_ms = threadCpuMs() - cpu_be0_ms, fe_cpu_ms = cpu_be0_ms - cpu_fe0_ms;
    if (use_gyro_prior && state.initialised) gyro.setGyroBias(state.bias.gyroscope());
    const double be_time = msSince(t1);
    for (const auto& earlier : est.takeDelayedStates()) writer.addState(earlier);  // the mono start-up window
    writer.addState(state);
    writer.addTiming({t, fe_time, be_time, fe_time + be_time, fe_cpu_ms, be_cpu_ms});
    total_cpu_ms.push_back(fe_cpu_ms + be_cpu_ms);
    fe_ms.push_back(fe_time);
    be_ms.push_back(be_time);
    total_ms.push_back(fe_time + be_time);
    ++n_frames;
    n_keyframes += state.is_keyframe;
    // Memory over the run, once a minute of sequence time: a long dive must stay flat.
    if (nsToSeconds(t - t_first) >= 60.0 * static_cast<double>(rss_mb_per_minute.size())) {
      rss_mb_per_minute.push_back(residentMb());
    }
  }
  est.finish();  // a mono start-up window the sequence did not fill
  for (const auto& earlier : est.takeDelayedStates()) writer.addState(earlier);
  const double wall_s = msSince(wall0) / 1e3;
  const double pipeline_cpu_s = (threadCpuMs() - cpu0_ms) * 1e-3;
  const double seq_s = left_list.frames.empty() ? 0.0 : nsToSeconds(
      std::min<TimeNs>(left_list.frames.back().t_ns + offset0,
                       req.max_duration_s > 0 ? t_first + secondsToNs(req.max_duration_s) : INT64_MAX) - t_first);

  nlohmann::json info;
  info["status"] = "ok";
  info["sequence"] = req.sequence_dir;
  info["config_path"] = req.config_path;
  info["config"] = nlohmann::json::parse(options.toJson());
  info["versions"] = commands::versions();
  info["mode"] = stereo ? "stereo" : "mono";
  info["counts"] = {{"frames", n_frames}, {"keyframes", n_keyframes}, {"imu_samples", imu.size()},
                    {"pressure_samples", pressure.size()}, {"missing_images", left_list.missing_images + right_list.missing_images},
                    {"unpaired_stereo", n_unpaired}, {"bad_frames", n_bad_frames}, {"reinitialisations", est.reinitCount()}};
  nlohmann::json events = nlohmann::json::array();
  for (const auto& what : imu_skipped) {
    const bool jump = what.find("timestamp") != std::string::npos;
    events.push_back({{"t_ns", nullptr}, {"kind", jump ? "time_jump" : "nan_measurement"}, {"detail", what}});
  }
  int n_div = 0, n_gaps = 0;
  for (const auto& e : est.events()) {
    events.push_back({{"t_ns", e.t_ns}, {"kind", backend::toString(e.kind)}, {"detail", e.detail}});
    n_div += e.kind == backend::EventKind::kDivergence;
    n_gaps += e.kind == backend::EventKind::kImuGap || e.kind == backend::EventKind::kVisualGap;
  }
  info["events"] = events;
  info["failures"] = {{"divergences", n_div}, {"gaps", n_gaps}, {"bad_frames", bad_frames}};
  if (const auto e = est.extrinsicEstimate()) {
    // estimate_extrinsic: the mount the estimator ended with, and how far it is from the calibration.
    auto rows = [](const gtsam::Pose3& T) {
      nlohmann::json m = nlohmann::json::array();
      for (int i = 0; i < 4; ++i) m.push_back({T.matrix()(i, 0), T.matrix()(i, 1), T.matrix()(i, 2), T.matrix()(i, 3)});
      return m;
    };
    info["extrinsic_T_b_c0"] = {{"calibrated", rows(e->calibrated)}, {"estimated", rows(e->estimated)},
                                {"rotation_change_deg", e->rotation_change_deg},
                                {"translation_change_m", e->translation_change_m}};
  }
  info["warnings"] = warning_counts;
  // realtime_factor: sequence time / wall time (images decoded beside the pipeline);
  // realtime_factor_cpu: sequence time / the pipeline thread's CPU time (front-end + estimator,
  // single-threaded, unaffected by other processes); decode_cpu_s: the decoding thread's.
  info["timing"] = {{"wall_s", wall_s}, {"sequence_s", seq_s}, {"realtime_factor", wall_s > 0 ? seq_s / wall_s : 0.0},
                    {"pipeline_cpu_s", pipeline_cpu_s},
                    {"realtime_factor_cpu", pipeline_cpu_s > 0 ? seq_s / pipeline_cpu_s : 0.0},
                    {"decode_cpu_s", decode_cpu_ms / 1e3},
                    {"total_cpu_ms_median", percentile(total_cpu_ms, 0.5)},
                    {"total_cpu_ms_p99", percentile(total_cpu_ms, 0.99)},
                    {"rss_mb_per_minute", rss_mb_per_minute}, {"rss_mb_end", residentMb()},
                    {"frontend_ms_median", percentile(fe_ms, 0.5)}, {"backend_ms_median", percentile(be_ms, 0.5)},
                    {"total_ms_median", percentile(total_ms, 0.5)}, {"total_ms_p99", percentile(total_ms, 0.99)}};
  writer.close(est.keyframePoses(), est.landmarks(), info);
  return info;
}

}  // namespace hvio::pipeline
