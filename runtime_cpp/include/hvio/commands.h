// The runtime's commands, shared by the hvio-run program and the Python extension so that
// both return the very same numbers. Each returns a JSON document (nlohmann::json).
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>

#include "hvio/runtime_options.h"

namespace hvio::commands {

/// Pre-integrates an ASL imu0/data.csv over [t0_ns, t1_ns] with the given IMU bias
/// (accelerometer m/s^2, gyroscope rad/s; zero by default).
nlohmann::json preintegrateAslImu(const std::string& imu_csv, TimeNs t0_ns, TimeNs t1_ns, const RuntimeOptions& options,
                                  const Eigen::Vector3d& bias_accel = Eigen::Vector3d::Zero(),
                                  const Eigen::Vector3d& bias_gyro = Eigen::Vector3d::Zero());

/// Loads an ONNX model (any kind) and reports its contract and the ONNX Runtime in use.
nlohmann::json modelInfo(const std::string& model_path, const RuntimeOptions& options);

/// Version of the runtime and of the libraries it was built with.
nlohmann::json versions();

}  // namespace hvio::commands
