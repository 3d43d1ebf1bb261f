// Options of the visual-inertial estimator (method.md section 1), the `estimator:` section of
// configs/runtime/<name>.yaml. Each key is a row of table() (estimator_options.cpp: type, range,
// doc); the member initialisers below are the built-in defaults.
#pragma once

#include <string>

#include "hvio/core/option_table.h"

namespace hvio::backend {

/// How a visual factor's sigma uses the front-end's reliability weight w (method.md M3).
enum class WeightMode { Uniform, Handmade, Learned };
/// iSAM2's linear solver.
enum class Factorization { Cholesky, Qr };
/// How a mono landmark enters the graph: a 3D point in the world with a weak prior there, or its
/// first view's ray and an inverse depth along it (inverse_depth_factor.h).
enum class MonoLandmarks { Point, InverseDepth };

struct EstimatorOptions {
  // Fixed-lag smoothing (M5).
  double lag_s = 3.0;                 ///< window length (from smoother.lag_s of the config)
  double keyframe_interval_s = 0.25;  ///< a keyframe at least this often (also in blackouts)
  /// Front-end keyframes closer than this are folded into pre-integration: stereo landmarks
  /// are triangulated per frame, so fewer keyframes cost little accuracy and halve the
  /// back-end time; mono needs every front-end keyframe (0.02) since its tracks are short.
  double min_keyframe_interval_s = 0.02;
  int relinearize_skip = 1;  ///< iSAM2: relinearise every n updates
  /// iSAM2: a variable is relinearised once its update exceeds this (rad / m / m/s, all
  /// tangent components alike). Larger relinearises fewer variables per keyframe.
  double relinearize_threshold = 0.01;
  /// iSAM2 steps per keyframe (1: the plain incremental step). A second step lets newly
  /// triangulated landmarks settle before the next keyframe builds on them (stereo in weak
  /// texture); mono keeps 1, a second step over-fits its short tracks.
  int solver_iterations = 1;
  /// iSAM2's linear solver: Cholesky (fast) or QR (several times the back-end time, but
  /// solvable where weak landmark priors leave Cholesky an indeterminate system).
  Factorization factorization = Factorization::Cholesky;

  // Visual factors (M2, M3): Robust(Huber(k), Isotropic(sigma_px / sqrt(w))).
  double pixel_sigma_px = 1.0;
  bool use_huber = true;
  double huber_k = 1.345;                         ///< in units of sigma
  WeightMode weight_mode = WeightMode::Handmade;  ///< uniform: w = 1; else w as the front-end set it
  /// weight_mode learned: the net's share s of log w, w = w_handmade^(1 - s) * w_net^s (1: the
  /// net alone). Below 1 the net corrects the hand-made weight instead of replacing it; the
  /// shipped model was chosen at 0.5 (docs/reliability.md).
  double learned_share = 0.5;
  double min_weight = 0.05;                      ///< floor of w, so no factor gets an infinite sigma
  int min_track_observations = 2;                ///< keyframe observations before a mono landmark enters
  double min_depth_m = 0.2, max_depth_m = 25.0;  ///< accepted stereo triangulation depths
  double max_reprojection_px = 8.0;              ///< observations further than this from the estimate are dropped
  int min_features = 12;                         ///< below this a frame is a visual gap (IMU-only)
  /// Prior on each new landmark's world position where it was triangulated. Stereo: 1 m. Mono:
  /// 10 m with factorization qr, as the prior holds the scale the trajectory had at that
  /// moment (test MonoWithPressureKeepsTheScale prints the effect).
  double landmark_prior_sigma_m = 1.0;
  /// Mono rigs only (stereo landmarks are points): inverse_depth anchors each landmark in its
  /// first keyframe and needs no world prior, so Cholesky factors the system (docs/estimator.md
  /// compares them, and GTSAM's smart factors).
  MonoLandmarks mono_landmarks = MonoLandmarks::Point;

  // Map reuse (local_map.h, docs/estimator.md): point landmarks that leave the window keep their
  // position, covariance and descriptor; features matched to them later bring them back with
  // that covariance as a prior. Off: landmarks are forgotten when they leave.
  bool map_reuse = false;
  int map_capacity = 20000;            ///< map landmarks kept outside the window (oldest go first)
  double map_search_radius_px = 10.0;  ///< from the map landmark's projection at the predicted pose
  int map_max_hamming_bits = 50;       ///< descriptor distance of a match, of 256 bits
  double map_prior_sigma_scale = 1.0;  ///< the stored covariance's sigmas times this as the prior

  // Priors and initialisation.
  double init_velocity_sigma_mps = 0.3;  ///< unknown start speed (AUVs move at 0.2-0.6 m/s)
  double init_accel_bias_sigma = 0.05;   ///< m/s^2
  double init_gyro_bias_sigma = 0.01;    ///< rad/s
  double init_imu_window_s = 0.5;        ///< accelerometer average for the gravity direction
  /// Stereo: a start waits for a frame with this many stereo-matched features. A start without
  /// vision has only the velocity prior, and IMU dead reckoning from it runs away (docs/estimator.md).
  int init_min_stereo_features = 20;
  /// Mono only: seconds of frames buffered at the start for the visual-inertial alignment
  /// (mono_alignment.h), whose velocity, attitude and biases then start the smoother and the
  /// buffered frames are run through it. 0: start at once from the priors above (v = 0).
  double mono_init_window_s = 0.0;

  // Camera-IMU extrinsic T_b_c0 as a variable (method.md section 1): its prior is the
  // calibration with these sigmas (body-frame tangent: rotation rad, translation m).
  bool estimate_extrinsic = false;
  double extrinsic_rotation_sigma_rad = 0.01;
  double extrinsic_translation_sigma_m = 0.01;

  // Pressure / depth factor.
  bool use_depth = true;  ///< if the sequence has pressure
  double depth_sigma_m = 0.02;

  // Failure detection (never crash: report, re-initialise, go on).
  double max_speed_mps = 4.0;  ///< above this the state is declared divergent
  double max_imu_gap_s = 0.5;  ///< IMU gaps longer than this are reported as gaps

  /// One row per key (estimator_options.cpp); relations between keys: RuntimeOptions::validate.
  static const options::Table<EstimatorOptions>& table();
};

}  // namespace hvio::backend
