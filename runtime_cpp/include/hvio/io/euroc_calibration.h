// Reader of EuRoC / ASL camera calibration files, mav0/camK/sensor.yaml:
//   T_BS {rows: 4, cols: 4, data: [row-major 16]}, resolution [w, h], camera_model pinhole,
//   intrinsics [fu, fv, cu, cv], distortion_model radial-tangential | equidistant,
//   distortion_coefficients [4].
#pragma once

#include <string>

#include "hvio/frontend/camera_model.h"

namespace hvio::io {

/// Throws InputError naming the file, the field and the value.
frontend::CameraCalibration readEurocCameraYaml(const std::string& path, const std::string& name = "");

/// mav0/cam0/sensor.yaml and mav0/cam1/sensor.yaml of an ASL folder (`mav0_dir`).
frontend::StereoCalibration readEurocStereo(const std::string& mav0_dir);

}  // namespace hvio::io
