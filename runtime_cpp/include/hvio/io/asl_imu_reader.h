// Reader of the EuRoC / ASL IMU file mav0/imu0/data.csv:
//   #timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y,w_RS_S_z,a_RS_S_x [m s^-2],a_RS_S_y,a_RS_S_z
#pragma once

#include <string>
#include <vector>

#include "hvio/core/messages.h"

namespace hvio::io {

/// Reads every row; throws InputError naming file, line, column and value for a malformed
/// row, a timestamp that is not increasing, or stamps that look like seconds.
std::vector<ImuSample> readAslImuCsv(const std::string& path);

/// As above, but a row with a non-finite value is skipped and described in `skipped`
/// ("<file>:<line>: ...") instead of ending the run, and stamps are returned in file order
/// whatever their order (io/stamp_filter.h judges them): a logger glitch mid-dive is reported,
/// the rest of the dive still processed. Malformed rows still throw.
std::vector<ImuSample> readAslImuCsv(const std::string& path, std::vector<std::string>* skipped);

}  // namespace hvio::io
