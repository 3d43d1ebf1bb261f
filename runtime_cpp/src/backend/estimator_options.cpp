#include "hvio/backend/estimator_options.h"

namespace hvio::backend {

EstimatorOptions EstimatorOptions::fromYaml(YamlReader r) {
  EstimatorOptions o;
  o.keyframe_interval_s = r.get<double>("keyframe_interval_s");
  o.min_keyframe_interval_s = r.get<double>("min_keyframe_interval_s");
  o.relinearize_skip = r.get<int>("relinearize_skip");
  o.relinearize_threshold = r.get<double>("relinearize_threshold");
  o.solver_iterations = r.get<int>("solver_iterations");
  o.factorization = r.get<std::string>("factorization");
  o.pixel_sigma_px = r.get<double>("pixel_sigma_px");
  o.use_huber = r.get<bool>("use_huber");
  o.huber_k = r.get<double>("huber_k");
  o.weight_mode = r.get<std::string>("weight_mode");
  o.min_weight = r.get<double>("min_weight");
  o.min_track_observations = r.get<int>("min_track_observations");
  o.min_depth_m = r.get<double>("min_depth_m");
  o.max_depth_m = r.get<double>("max_depth_m");
  o.max_reprojection_px = r.get<double>("max_reprojection_px");
  o.min_features = r.get<int>("min_features");
  o.landmark_prior_sigma_m = r.get<double>("landmark_prior_sigma_m");
  o.init_velocity_sigma_mps = r.get<double>("init_velocity_sigma_mps");
  o.init_accel_bias_sigma = r.get<double>("init_accel_bias_sigma");
  o.init_gyro_bias_sigma = r.get<double>("init_gyro_bias_sigma");
  o.init_imu_window_s = r.get<double>("init_imu_window_s");
  o.mono_init_window_s = r.get<double>("mono_init_window_s");
  o.estimate_extrinsic = r.get<bool>("estimate_extrinsic");
  o.extrinsic_rotation_sigma_rad = r.get<double>("extrinsic_rotation_sigma_rad");
  o.extrinsic_translation_sigma_m = r.get<double>("extrinsic_translation_sigma_m");
  o.use_depth = r.get<bool>("use_depth");
  o.depth_sigma_m = r.get<double>("depth_sigma_m");
  o.max_speed_mps = r.get<double>("max_speed_mps");
  o.max_imu_gap_s = r.get<double>("max_imu_gap_s");
  r.finish();
  const std::string& f = r.file();
  auto positive = [&](const char* key, double v) {
    if (!(v > 0.0)) throw ConfigError(f + ": key 'estimator." + key + "' must be > 0, got " + std::to_string(v));
  };
  positive("keyframe_interval_s", o.keyframe_interval_s);
  positive("relinearize_threshold", o.relinearize_threshold);
  positive("pixel_sigma_px", o.pixel_sigma_px);
  positive("huber_k", o.huber_k);
  positive("min_weight", o.min_weight);
  positive("depth_sigma_m", o.depth_sigma_m);
  positive("landmark_prior_sigma_m", o.landmark_prior_sigma_m);
  positive("extrinsic_rotation_sigma_rad", o.extrinsic_rotation_sigma_rad);
  positive("extrinsic_translation_sigma_m", o.extrinsic_translation_sigma_m);
  positive("max_speed_mps", o.max_speed_mps);
  if (o.solver_iterations < 1) {
    throw ConfigError(f + ": key 'estimator.solver_iterations' must be >= 1, got " + std::to_string(o.solver_iterations));
  }
  if (!(o.min_keyframe_interval_s >= 0.0 && o.min_keyframe_interval_s <= o.keyframe_interval_s)) {
    throw ConfigError(f + ": key 'estimator.min_keyframe_interval_s' must be within 0.." +
                      std::to_string(o.keyframe_interval_s) + " (keyframe_interval_s), got " +
                      std::to_string(o.min_keyframe_interval_s));
  }
  if (!(o.mono_init_window_s >= 0.0 && o.mono_init_window_s <= 30.0)) {
    throw ConfigError(f + ": key 'estimator.mono_init_window_s' must be within 0..30 s, got " +
                      std::to_string(o.mono_init_window_s));
  }
  if (o.factorization != "cholesky" && o.factorization != "qr") {
    throw ConfigError(f + ": key 'estimator.factorization' is '" + o.factorization + "', expected cholesky or qr");
  }
  if (o.weight_mode != "uniform" && o.weight_mode != "handmade" && o.weight_mode != "learned") {
    throw ConfigError(f + ": key 'estimator.weight_mode' is '" + o.weight_mode +
                      "', expected uniform, handmade or learned");
  }
  return o;
}

}  // namespace hvio::backend
