#include "hvio/backend/imu_preintegration.h"

#include <algorithm>
#include <cmath>

#include "hvio/core/errors.h"

namespace hvio::backend {

const options::Table<ImuNoiseOptions>& ImuNoiseOptions::table() {
  using namespace options;
  using I = ImuNoiseOptions;
  // clang-format off
  static const Table<I> rows = {
      number("gyro_noise_density", &I::gyro_noise_density, Bounds::positive(), "rad/s/sqrt(Hz)"),
      number("accel_noise_density", &I::accel_noise_density, Bounds::positive(), "m/s^2/sqrt(Hz)"),
      number("gyro_random_walk", &I::gyro_random_walk, Bounds::positive(), "rad/s^2/sqrt(Hz)"),
      number("accel_random_walk", &I::accel_random_walk, Bounds::positive(), "m/s^3/sqrt(Hz)"),
      number("integration_sigma", &I::integration_sigma, Bounds::positive(), "m/s^2, numerical integration error"),
      number("gravity_mps2", &I::gravity_mps2, Bounds::positive(), "magnitude of gravity, m/s^2"),
      number("gyro_range_rps", &I::gyro_range_rps, Bounds::positive(), "sensor range |rate|, rad/s; beyond: rejected"),
      number("accel_range_mps2", &I::accel_range_mps2, Bounds::positive(), "sensor range |specific force|, m/s^2; beyond: rejected"),
  };
  // clang-format on
  return rows;
}

PreintegrationParamsPtr makePreintegrationParams(const ImuNoiseOptions& n) {
  auto p = gtsam::PreintegrationCombinedParams::MakeSharedU(n.gravity_mps2);
  const auto I3 = gtsam::Matrix33::Identity();
  // Continuous-time densities squared; GTSAM divides by dt internally.
  p->setGyroscopeCovariance(I3 * n.gyro_noise_density * n.gyro_noise_density);
  p->setAccelerometerCovariance(I3 * n.accel_noise_density * n.accel_noise_density);
  p->setBiasOmegaCovariance(I3 * n.gyro_random_walk * n.gyro_random_walk);
  p->setBiasAccCovariance(I3 * n.accel_random_walk * n.accel_random_walk);
  p->setIntegrationCovariance(I3 * n.integration_sigma * n.integration_sigma);
  p->setBiasAccOmegaInt(gtsam::Matrix66::Identity() * 1e-5);
  return p;
}

PreintegrationResult preintegrate(const std::vector<ImuSample>& samples, TimeNs t0_ns, TimeNs t1_ns,
                                  const ImuNoiseOptions& noise, const gtsam::imuBias::ConstantBias& bias,
                                  TimeNs max_gap_ns) {
  if (t1_ns <= t0_ns) {
    throw InputError("preintegrate: t1_ns " + std::to_string(t1_ns) + " is not after t0_ns " + std::to_string(t0_ns));
  }
  // The last reading may be held up to max_gap_ns past its stamp (a frame that arrives just
  // after the latest IMU sample).
  if (samples.empty() || samples.front().t_ns > t0_ns || samples.back().t_ns + max_gap_ns < t1_ns) {
    throw InputError("preintegrate: IMU samples [" +
                     (samples.empty()
                          ? std::string("none")
                          : std::to_string(samples.front().t_ns) + ", " + std::to_string(samples.back().t_ns)) +
                     "] ns do not cover [" + std::to_string(t0_ns) + ", " + std::to_string(t1_ns) + "] ns");
  }
  PreintegrationResult result{0.0,
                              0,
                              gtsam::Rot3(),
                              Eigen::Vector3d::Zero(),
                              Eigen::Vector3d::Zero(),
                              Eigen::Matrix<double, 15, 15>::Zero(),
                              gtsam::PreintegratedCombinedMeasurements(makePreintegrationParams(noise), bias)};
  // First sample at or before t0: it holds over the start of the interval.
  auto it =
      std::upper_bound(samples.begin(), samples.end(), t0_ns, [](TimeNs t, const ImuSample& s) { return t < s.t_ns; });
  --it;
  for (; it != samples.end() && it->t_ns < t1_ns; ++it) {
    const auto next = std::next(it);
    const TimeNs seg_begin = std::max(it->t_ns, t0_ns);
    const TimeNs seg_end = next == samples.end() ? t1_ns : std::min(next->t_ns, t1_ns);
    if (next != samples.end() && next->t_ns - it->t_ns > max_gap_ns) {
      throw InputError("preintegrate: IMU gap of " + std::to_string(nsToSeconds(next->t_ns - it->t_ns)) +
                       " s after t_ns " + std::to_string(it->t_ns));
    }
    if (seg_end <= seg_begin) continue;
    result.pim.integrateMeasurement(it->accel_b_mps2, it->gyro_b_radps, nsToSeconds(seg_end - seg_begin));
    ++result.n_samples;
  }
  result.dt_s = result.pim.deltaTij();
  result.delta_R = result.pim.deltaRij();
  result.delta_p = result.pim.deltaPij();
  result.delta_v = result.pim.deltaVij();
  result.covariance = result.pim.preintMeasCov();
  return result;
}

}  // namespace hvio::backend
