// Mono visual-inertial alignment at start-up (method.md section 1, initialisation): gravity,
// velocity, IMU biases and so the scale, from the first seconds of a mono + IMU (+ pressure) dive.
//
// A batch MAP fit over the window with the estimator's own factors (pre-integrated IMU, the
// pressure/depth factor, Huber-weighted reprojections) and no landmark priors, solved with
// Levenberg-Marquardt from a start built of the gyro's rotations and the tracks' direction of
// travel. Why batch, not a linear alignment (VINS-Mono style): over a start at near-constant
// speed the IMU barely sees the scale and a linear fit of coplanarity residuals pulls it
// towards zero; the batch fit keeps the reprojections exact and lets the pressure sensor and
// the IMU set the scale (bench/bench_scale_observability.py gives what they can at best).
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <gtsam/linear/NoiseModel.h>
#include <gtsam/navigation/ImuBias.h>
#include <gtsam/navigation/NavState.h>

#include "hvio/backend/estimator_options.h"
#include "hvio/backend/imu_preintegration.h"
#include "hvio/backend/vio_estimator.h"

namespace hvio::backend {

struct MonoAlignmentResult {
  bool ok = false;
  std::string detail;      ///< why it failed, or what it found (speed, biases, keyframes, landmarks, residual)
  gtsam::NavState state0;  ///< at the window's first frame; world: gravity-aligned, origin and yaw there
  gtsam::imuBias::ConstantBias bias;
};

/// What the alignment needs from the estimator: measurements and its noise models.
struct MonoAlignmentInputs {
  const std::vector<FrameFeatures>* frames = nullptr;         ///< the window, in time order
  const std::vector<ImuSample>* imu = nullptr;                ///< covering the window
  std::function<std::optional<double>(TimeNs)> depth_at;      ///< measured depth near t, if any
  std::function<gtsam::SharedNoiseModel(float)> pixel_noise;  ///< of a reliability weight
  gtsam::Rot3 R_w_b0;  ///< attitude at the first frame from the accelerometer (yaw 0)
};

/// Fits the window; `ok` false (with the reason) where it cannot: too few keyframes or tracks,
/// too little parallax (the vehicle at rest: the prior start is right there), or a fit whose
/// residuals are poor. Whether its state is sane is the estimator's call (its divergence checks).
MonoAlignmentResult alignMonoStart(const MonoAlignmentInputs& in, const EstimatorOptions& opt,
                                   const ImuNoiseOptions& imu_noise, const RigGeometry& rig);

}  // namespace hvio::backend
