#include "hvio/backend/estimator_options.h"

namespace hvio::backend {

const options::Table<EstimatorOptions>& EstimatorOptions::table() {
  using namespace options;
  using E = EstimatorOptions;
  // clang-format off
  static const Table<E> rows = {
      number("keyframe_interval_s", &E::keyframe_interval_s, Bounds::positive(), "a keyframe at least this often, s (also through visual gaps)"),
      number("min_keyframe_interval_s", &E::min_keyframe_interval_s, Bounds::atLeast(0), "front-end keyframes closer than this (s) are folded into pre-integration; <= keyframe_interval_s"),
      number("relinearize_skip", &E::relinearize_skip, Bounds::atLeast(1), "iSAM2: relinearise every n updates"),
      number("relinearize_threshold", &E::relinearize_threshold, Bounds::positive(), "iSAM2: relinearise a variable once its update exceeds this"),
      number("solver_iterations", &E::solver_iterations, Bounds::atLeast(1), "iSAM2 steps per keyframe"),
      choice("factorization", &E::factorization, {{Factorization::Cholesky, "cholesky"}, {Factorization::Qr, "qr"}}, "iSAM2 linear solver (qr: slower, for weak landmark priors)"),
      number("pixel_sigma_px", &E::pixel_sigma_px, Bounds::positive(), "visual noise: Robust(Huber(huber_k), Isotropic(sigma / sqrt(w)))"),
      flag("use_huber", &E::use_huber, "Huber loss on reprojection factors"),
      number("huber_k", &E::huber_k, Bounds::positive(), "Huber threshold in units of sigma"),
      choice("weight_mode", &E::weight_mode, {{WeightMode::Uniform, "uniform"}, {WeightMode::Handmade, "handmade"}, {WeightMode::Learned, "learned"}}, "reliability weight w of visual factors (uniform: w = 1)"),
      number("learned_share", &E::learned_share, Bounds::closed(0, 1), "weight_mode learned: w = w_handmade^(1 - s) * w_net^s; 1: the net alone"),
      number("min_weight", &E::min_weight, Bounds::positive(), "floor of w, so no factor gets an infinite sigma"),
      number("min_track_observations", &E::min_track_observations, Bounds::atLeast(1), "keyframe observations before a mono landmark enters"),
      number("min_depth_m", &E::min_depth_m, Bounds::positive(), "nearest accepted stereo triangulation depth, m"),
      number("max_depth_m", &E::max_depth_m, Bounds::positive(), "farthest accepted stereo triangulation depth, m"),
      number("max_reprojection_px", &E::max_reprojection_px, Bounds::positive(), "observations further than this from the estimate are dropped"),
      number("min_features", &E::min_features, Bounds::atLeast(0), "fewer tracked features: a visual gap, IMU only"),
      number("landmark_prior_sigma_m", &E::landmark_prior_sigma_m, Bounds::positive(), "prior on a new landmark where it was triangulated, m"),
      choice("mono_landmarks", &E::mono_landmarks, {{MonoLandmarks::Point, "point"}, {MonoLandmarks::InverseDepth, "inverse_depth"}}, "mono landmarks: world points with landmark_prior_sigma_m, or inverse depth in the first keyframe (landmark_prior_sigma_m along the ray only); stereo: points"),
      flag("map_reuse", &E::map_reuse, "keep landmarks that leave the window (position, covariance, descriptor) and re-find them by descriptor"),
      number("map_capacity", &E::map_capacity, Bounds::atLeast(1), "map_reuse: landmarks kept outside the window, the oldest go first"),
      number("map_search_radius_px", &E::map_search_radius_px, Bounds::positive(), "map_reuse: match radius around the map landmark's predicted pixel"),
      number("map_max_hamming_bits", &E::map_max_hamming_bits, Bounds::closed(0, 256), "map_reuse: largest descriptor distance of a match, bits"),
      number("map_prior_sigma_scale", &E::map_prior_sigma_scale, Bounds::positive(), "map_reuse: a re-found landmark's prior is its stored covariance with sigmas times this"),
      number("init_velocity_sigma_mps", &E::init_velocity_sigma_mps, Bounds::positive(), "start speed prior, m/s"),
      number("init_accel_bias_sigma", &E::init_accel_bias_sigma, Bounds::positive(), "start accelerometer bias prior, m/s^2"),
      number("init_gyro_bias_sigma", &E::init_gyro_bias_sigma, Bounds::positive(), "start gyroscope bias prior, rad/s"),
      number("init_imu_window_s", &E::init_imu_window_s, Bounds::positive(), "accelerometer average for the gravity direction, s"),
      number("init_min_stereo_features", &E::init_min_stereo_features, Bounds::atLeast(0), "stereo: the start waits for a frame with this many stereo matches"),
      number("mono_init_window_s", &E::mono_init_window_s, Bounds::closed(0, 30), "mono: seconds buffered for the visual-inertial alignment; 0 = start from the priors"),
      flag("estimate_extrinsic", &E::estimate_extrinsic, "camera-IMU T_b_c0 as a variable, prior = calibration"),
      number("extrinsic_rotation_sigma_rad", &E::extrinsic_rotation_sigma_rad, Bounds::positive(), "extrinsic prior, rotation, rad"),
      number("extrinsic_translation_sigma_m", &E::extrinsic_translation_sigma_m, Bounds::positive(), "extrinsic prior, translation, m"),
      flag("use_depth", &E::use_depth, "pressure/depth factor where the sequence has pressure"),
      number("depth_sigma_m", &E::depth_sigma_m, Bounds::positive(), "depth factor sigma, m"),
      number("max_speed_mps", &E::max_speed_mps, Bounds::positive(), "faster: divergence, re-initialise"),
      number("max_imu_gap_s", &E::max_imu_gap_s, Bounds::positive(), "IMU gaps longer than this are reported as gaps, s"),
  };
  // clang-format on
  return rows;
}

}  // namespace hvio::backend
