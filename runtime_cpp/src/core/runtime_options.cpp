#include "hvio/runtime_options.h"

#include <nlohmann/json.hpp>

namespace hvio {

RuntimeOptions RuntimeOptions::fromFile(const std::string& path) {
  YamlReader root = YamlReader::fromFile(path);
  RuntimeOptions o;
  o.name = root.get<std::string>("name");
  o.imu = backend::ImuNoiseOptions::fromYaml(root.child("imu"));
  {
    YamlReader s = root.child("smoother");
    o.smoother.lag_s = s.get<double>("lag_s");
    s.finish();
    if (!(o.smoother.lag_s > 0.0)) {
      throw ConfigError(path + ": key 'smoother.lag_s' must be > 0, got " + std::to_string(o.smoother.lag_s));
    }
  }
  o.frontend = frontend::FrontendOptions::fromYaml(root.child("frontend"));
  o.estimator = backend::EstimatorOptions::fromYaml(root.child("estimator"));
  o.estimator.lag_s = o.smoother.lag_s;  // one window length, stated once in smoother.lag_s
  if (o.smoother.lag_s < 2 * o.estimator.keyframe_interval_s) {
    throw ConfigError(path + ": key 'smoother.lag_s' (" + std::to_string(o.smoother.lag_s) +
                      " s) must hold at least two estimator.keyframe_interval_s");
  }
  {
    YamlReader inf = root.child("inference");
    o.inference.library_path = inf.get<std::string>("onnx_library");
    o.inference.intra_op_threads = inf.get<int>("intra_op_threads");
    inf.finish();
    if (o.inference.intra_op_threads < 1) {
      throw ConfigError(path + ": key 'inference.intra_op_threads' must be >= 1, got " +
                        std::to_string(o.inference.intra_op_threads));
    }
  }
  root.finish();
  return o;
}

std::string RuntimeOptions::toJson() const {
  nlohmann::json j;
  j["name"] = name;
  j["imu"] = {{"gyro_noise_density", imu.gyro_noise_density},
              {"accel_noise_density", imu.accel_noise_density},
              {"gyro_random_walk", imu.gyro_random_walk},
              {"accel_random_walk", imu.accel_random_walk},
              {"integration_sigma", imu.integration_sigma},
              {"gravity_mps2", imu.gravity_mps2}};
  j["smoother"] = {{"lag_s", smoother.lag_s}};
  j["frontend"] = nlohmann::json::parse(frontend.toJson());
  const auto& e = estimator;
  j["estimator"] = {{"keyframe_interval_s", e.keyframe_interval_s}, {"min_keyframe_interval_s", e.min_keyframe_interval_s},
                    {"relinearize_skip", e.relinearize_skip},
                    {"relinearize_threshold", e.relinearize_threshold}, {"solver_iterations", e.solver_iterations}, {"factorization", e.factorization},
                    {"pixel_sigma_px", e.pixel_sigma_px}, {"use_huber", e.use_huber}, {"huber_k", e.huber_k},
                    {"weight_mode", e.weight_mode}, {"min_weight", e.min_weight},
                    {"min_track_observations", e.min_track_observations}, {"min_depth_m", e.min_depth_m},
                    {"max_depth_m", e.max_depth_m}, {"max_reprojection_px", e.max_reprojection_px},
                    {"min_features", e.min_features}, {"landmark_prior_sigma_m", e.landmark_prior_sigma_m}, {"init_velocity_sigma_mps", e.init_velocity_sigma_mps},
                    {"init_accel_bias_sigma", e.init_accel_bias_sigma}, {"init_gyro_bias_sigma", e.init_gyro_bias_sigma},
                    {"init_imu_window_s", e.init_imu_window_s}, {"mono_init_window_s", e.mono_init_window_s},
                    {"estimate_extrinsic", e.estimate_extrinsic},
                    {"extrinsic_rotation_sigma_rad", e.extrinsic_rotation_sigma_rad},
                    {"extrinsic_translation_sigma_m", e.extrinsic_translation_sigma_m}, {"use_depth", e.use_depth},
                    {"depth_sigma_m", e.depth_sigma_m}, {"max_speed_mps", e.max_speed_mps},
                    {"max_imu_gap_s", e.max_imu_gap_s}};
  j["inference"] = {{"onnx_library", inference.library_path},
                    {"intra_op_threads", inference.intra_op_threads}};
  return j.dump(2);
}

}  // namespace hvio
