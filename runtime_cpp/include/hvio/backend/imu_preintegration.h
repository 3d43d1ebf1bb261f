// IMU pre-integration between two instants with GTSAM's PreintegratedCombinedMeasurements
// (Forster et al. TRO 2017), the r_B term of method.md (M2).
#pragma once

#include <gtsam/navigation/CombinedImuFactor.h>

#include <vector>

#include "hvio/core/messages.h"
#include "hvio/core/option_table.h"

namespace hvio::backend {

/// IMU noise model, Kalibr/EuRoC units (docs/conventions.md).
struct ImuNoiseOptions {
  double gyro_noise_density = 1.6968e-4;  ///< rad/s/sqrt(Hz)
  double accel_noise_density = 2.0e-3;    ///< m/s^2/sqrt(Hz)
  double gyro_random_walk = 1.9393e-5;    ///< rad/s^2/sqrt(Hz)
  double accel_random_walk = 3.0e-3;      ///< m/s^3/sqrt(Hz)
  double integration_sigma = 1e-8;        ///< m/s^2, numerical integration error
  double gravity_mps2 = 9.81;
  /// Readings beyond the sensor's range are not readings: the pipeline rejects and counts them.
  double gyro_range_rps = 35.0;     ///< |rate|, rad/s (2000 deg/s, the widest common MEMS range)
  double accel_range_mps2 = 160.0;  ///< |specific force|, m/s^2 (16 g)

  /// One row per key of the `imu:` section (imu_preintegration.cpp).
  static const options::Table<ImuNoiseOptions>& table();
};

// boost::shared_ptr in GTSAM 4.1/4.2, std::shared_ptr in 4.3: take whatever GTSAM returns.
using PreintegrationParamsPtr = decltype(gtsam::PreintegrationCombinedParams::MakeSharedU(9.81));

/// Returns GTSAM parameters for gravity along -z of the world (method.md frames).
PreintegrationParamsPtr makePreintegrationParams(const ImuNoiseOptions& noise);

struct PreintegrationResult {
  double dt_s = 0.0;
  int n_samples = 0;                                  ///< IMU readings that contributed
  gtsam::Rot3 delta_R;                                ///< R_bi_bj
  Eigen::Vector3d delta_p = Eigen::Vector3d::Zero();  ///< in frame b_i, no gravity
  Eigen::Vector3d delta_v = Eigen::Vector3d::Zero();  ///< in frame b_i, no gravity
  Eigen::Matrix<double, 15, 15> covariance;           ///< GTSAM's order: rot, pos, vel, ba, bg
  gtsam::PreintegratedCombinedMeasurements pim;       ///< for factors and predictions
};

/// Integrates `samples` over [t0_ns, t1_ns] holding each reading until the next one
/// (zero-order hold), clipped at both ends. Throws InputError if the samples do not cover
/// the interval or if a gap between readings exceeds `max_gap_ns`.
PreintegrationResult preintegrate(const std::vector<ImuSample>& samples, TimeNs t0_ns, TimeNs t1_ns,
                                  const ImuNoiseOptions& noise, const gtsam::imuBias::ConstantBias& bias,
                                  TimeNs max_gap_ns = 100000000LL);

}  // namespace hvio::backend
