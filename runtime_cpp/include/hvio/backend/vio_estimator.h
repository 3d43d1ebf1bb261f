// Tightly coupled visual-inertial estimator on GTSAM (method.md section 1).
//
// States per keyframe k: X(k) = T_w_b, V(k) = v_w_b, B(k) = IMU biases. Landmarks L(j) are
// 3D points in the world (stereo: triangulated from the pair at first sight; mono: from two
// or more keyframes once there is parallax). We keep explicit points rather than smart
// factors because the biological map (back-projection of detections, M6 deformation) needs
// the landmarks themselves, and because an explicit point keeps the reliability weight per
// observation (a smart factor has one noise model for all its views). Mono with
// mono_landmarks: inverse_depth: I(j), the inverse depth along the ray of the landmark's view in
// its anchor keyframe (inverse_depth_factor.h; docs/estimator.md compares the two).
//
// Factors: CombinedImuFactor between keyframes (r_B of M2); one reprojection factor per
// camera observation with noise Robust(Huber(k), Isotropic(2, sigma_px / sqrt(w))) (M2, M3);
// DepthFactor from the pressure sensor on X(k) and the surface height Z(k) (a variable: prior
// from the first reading, a slow random walk between keyframes); priors at (re-)initialisation. With
// estimate_extrinsic, T_b_c0 is the variable E(0) (prior from calibration, kept in the window)
// and the reprojection factors are ExtrinsicProjectionFactor. Fixed-lag smoothing
// with IncrementalFixedLagSmoother marginalises old keyframes into a linear prior (M5);
// non-keyframes are only predicted through IMU pre-integration.
//
// Initialisation: attitude from the accelerometer mean over init_imu_window_s (yaw 0), v = 0
// and zero biases with the init_* prior sigmas. Mono with mono_init_window_s > 0: the frames of
// the first seconds are held back, fitted as one batch (mono_alignment.h: gravity, velocity,
// biases, scale), the smoother starts from that fit at the window's first frame, and the
// held-back frames are replayed through it (their states: takeDelayedStates, finish).
//
// Failure handling: IMU-only keyframes through visual gaps. A divergence (non-finite state, speed,
// acceleration or biases beyond the bounds of state_plausibility.h, a mount that moved, a solver
// exception) re-initialises the smoother, never from the diverged estimate: from the IMU
// prediction since the last sane keyframe, or that keyframe's pose at rest. An IMU gap is bridged
// at constant velocity (for at most a few seconds, then the position is held) while it lasts,
// and reported and re-initialised once, when the IMU is back. Every such event is recorded
// (estimator_events.h); nothing throws out of addFrame.
#pragma once

#include <gtsam/navigation/CombinedImuFactor.h>
#include <gtsam/navigation/ImuBias.h>

#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hvio/backend/estimator_events.h"
#include "hvio/backend/estimator_options.h"
#include "hvio/backend/imu_preintegration.h"
#include "hvio/backend/state_plausibility.h"
#include "hvio/core/features.h"
#include "hvio/core/messages.h"

namespace hvio::backend {

/// One camera as the back-end sees it: measurements arrive undistorted (FeatureObs::xn*),
/// so an ideal pinhole with the camera's focal length keeps sigma in pixels.
struct CameraGeometry {
  gtsam::Pose3 T_b_c;
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

struct RigGeometry {
  std::vector<CameraGeometry> cameras;  ///< 1 (mono) or 2 (stereo)
  gtsam::Point3 pressure_lever_arm_b{0, 0, 0};
};

struct EstimatorState {
  TimeNs t_ns = 0;
  gtsam::Pose3 T_w_b;
  gtsam::Vector3 v_w = gtsam::Vector3::Zero();
  gtsam::imuBias::ConstantBias bias;
  bool is_keyframe = false;
  bool initialised = false;
  int n_visual_factors = 0;  ///< reprojection factors added with this frame
};

/// estimate_extrinsic: the mount T_b_c0 against its calibration.
struct ExtrinsicEstimate {
  gtsam::Pose3 calibrated, estimated;
  double rotation_change_deg = 0, translation_change_m = 0;
};

struct LandmarkEstimate {
  std::int64_t track_id;
  gtsam::Point3 p_w;
  int n_observations;
};

/// estimator.map_reuse: what the local map did over the run.
struct MapReuseStats {
  int archived = 0;  ///< landmarks stored as they left the window (re-found ones again each time)
  int refound = 0;   ///< features matched to a map landmark that re-entered the smoother
  int rejoined = 0;  ///< features matched to a smoother landmark no track saw (a re-detected track)
  int refused = 0;   ///< descriptor matches refused by the reprojection / stereo gates
  int entries = 0;   ///< map landmarks now
};

class VioEstimator {
 public:
  /// `bounds`: what the divergence checks and the IMU sample check take as physically possible.
  VioEstimator(const EstimatorOptions& options, const ImuNoiseOptions& imu, const RigGeometry& rig,
               const PlausibilityBounds& bounds = {});
  ~VioEstimator();

  /// Non-finite samples and samples beyond the bounds are dropped (one event per burst), as are
  /// stamps not after the previous one (a time_jump event).
  void addImu(const ImuSample& sample);
  void addPressure(const PressureSample& sample);
  /// Processes one frame's features; returns the state at the frame's time.
  EstimatorState addFrame(const FrameFeatures& features);
  /// States of earlier frames decided only now, in time order, all before the state addFrame
  /// just returned: the frames of the mono start-up window (mono_init_window_s), which addFrame
  /// returned uninitialised while it waited. Empty otherwise; each state is handed out once.
  std::vector<EstimatorState> takeDelayedStates();
  /// The end of the sequence: frames still held back (a mono start-up window longer than what
  /// was left) are decided now; takeDelayedStates then hands them out.
  void finish();
  /// Whether a frame at t_ns would be taken as a keyframe, asked before its features exist
  /// (the pipeline matches stereo for keyframes only): before initialisation, when
  /// keyframe_interval_s is due, or for a front-end keyframe min_keyframe_interval_s after the
  /// last one. addFrame decides with the same rule (and may still refuse for too few features).
  bool wantsKeyframe(TimeNs t_ns, bool frontend_keyframe) const;

  /// Whether features need descriptors (FeatureObs::descriptor) at keyframes: estimator.map_reuse
  /// on point landmarks. The pipeline computes them (frontend/feature_descriptors.h).
  bool wantsDescriptors() const;
  MapReuseStats mapReuseStats() const;

  const std::vector<EstimatorEvent>& events() const { return events_; }
  /// Keyframe poses, the latest estimate of each (smoothed while in the window).
  std::vector<std::pair<TimeNs, gtsam::Pose3>> keyframePoses() const;
  /// Landmarks currently in the window.
  std::vector<LandmarkEstimate> landmarks() const;
  int reinitCount() const { return reinit_count_; }
  /// The latest estimate of T_b_c0 (body to the first camera) where estimate_extrinsic is on.
  std::optional<ExtrinsicEstimate> extrinsicEstimate() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::vector<EstimatorEvent> events_;
  int reinit_count_ = 0;
};

}  // namespace hvio::backend
