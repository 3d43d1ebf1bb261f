// Plain message structs at the boundary between readers and the estimator
// (docs/architecture.md). Python has the same fields in hybrid_vio.messages.
#pragma once

#include <limits>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "hvio/core/conventions.h"

namespace hvio {

/// One IMU reading in the body (= IMU) frame.
struct ImuSample {
  TimeNs t_ns = 0;
  Eigen::Vector3d gyro_b_radps = Eigen::Vector3d::Zero();  ///< angular rate, rad/s
  Eigen::Vector3d accel_b_mps2 = Eigen::Vector3d::Zero();  ///< specific force, m/s^2
};

/// One camera image; a stereo pair is two frames with one stamp (cam_id 0 and 1).
struct Frame {
  TimeNs t_ns = 0;
  int cam_id = 0;
  cv::Mat image;  ///< 8-bit, grey or BGR
};

/// A pressure (Pa) or depth (m, positive down) reading; NaN marks the field that is absent.
struct PressureSample {
  TimeNs t_ns = 0;
  double pressure_pa = std::numeric_limits<double>::quiet_NaN();
  double depth_m = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace hvio
