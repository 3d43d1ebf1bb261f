#include "hvio/io/asl_imu_reader.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "hvio/core/errors.h"

namespace hvio::io {
namespace {

constexpr const char* kColumns[7] = {"timestamp", "w_x", "w_y", "w_z", "a_x", "a_y", "a_z"};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  const auto e = s.find_last_not_of(" \t\r");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

}  // namespace

std::vector<ImuSample> readAslImuCsv(const std::string& path) { return readAslImuCsv(path, nullptr); }

std::vector<ImuSample> readAslImuCsv(const std::string& path, std::vector<std::string>* skipped) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": IMU file not found or not readable");
  std::vector<ImuSample> samples;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    line = trim(line);
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string cell;
    double values[7];
    long long stamp = 0;
    std::string bad_value;
    for (int col = 0; col < 7; ++col) {
      if (!std::getline(ss, cell, ',')) {
        throw InputError(path + ":" + std::to_string(line_no) + ": expected 7 columns, found " + std::to_string(col));
      }
      cell = trim(cell);
      try {
        size_t used = 0;
        if (col == 0) {
          stamp = std::stoll(cell, &used);
        } else {
          values[col] = std::stod(cell, &used);
        }
        if (used != cell.size()) throw std::invalid_argument(cell);
      } catch (const std::exception&) {
        throw InputError(path + ":" + std::to_string(line_no) + ": column '" + kColumns[col] + "' has value '" + cell +
                         "', not a number");
      }
      if (col > 0 && !std::isfinite(values[col]) && bad_value.empty()) {
        bad_value =
            path + ":" + std::to_string(line_no) + ": column '" + kColumns[col] + "' is not finite ('" + cell + "')";
        if (skipped) continue;
        throw InputError(path + ":" + std::to_string(line_no) + ": column '" + kColumns[col] + "' is not finite ('" +
                         cell + "')");
      }
    }
    if (stamp < 100000000000LL) {  // < 100 s in ns: almost surely seconds or ms
      throw InputError(path + ":" + std::to_string(line_no) + ": column 'timestamp' has value " +
                       std::to_string(stamp) + ", which looks like seconds, not nanoseconds");
    }
    if (!bad_value.empty()) {  // only reached with `skipped`
      skipped->push_back(bad_value + "; row skipped");
      continue;
    }
    // Tolerant reading leaves the stamps' order to dropStampOutliers (io/stamp_filter.h).
    if (!skipped && !samples.empty() && stamp <= samples.back().t_ns) {
      throw InputError(path + ":" + std::to_string(line_no) + ": column 'timestamp' value " + std::to_string(stamp) +
                       " ns is not after the previous row's " + std::to_string(samples.back().t_ns) + " ns");
    }
    ImuSample s;
    s.t_ns = stamp;
    s.gyro_b_radps = {values[1], values[2], values[3]};
    s.accel_b_mps2 = {values[4], values[5], values[6]};
    samples.push_back(s);
  }
  if (samples.empty()) throw InputError(path + ": no IMU rows");
  return samples;
}

}  // namespace hvio::io
