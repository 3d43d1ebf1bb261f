// Runtime config loading: the shipped configs load; bad files are refused naming key and file.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "hvio/core/errors.h"
#include "hvio/runtime_options.h"

namespace {

std::string writeTemp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

const char* kValid = R"(name: test
imu:
  gyro_noise_density: 1.7e-4
  accel_noise_density: 2.0e-3
  gyro_random_walk: 1.9e-5
  accel_random_walk: 3.0e-3
  integration_sigma: 1.0e-8
  gravity_mps2: 9.81
smoother:
  lag_s: 2.0
estimator:
  keyframe_interval_s: 0.25
  relinearize_skip: 1
  pixel_sigma_px: 1.0
  use_huber: true
  huber_k: 1.345
  weight_mode: handmade
  min_weight: 0.05
  min_track_observations: 2
  min_depth_m: 0.2
  max_depth_m: 25.0
  max_reprojection_px: 8.0
  min_features: 12
  init_velocity_sigma_mps: 0.3
  init_accel_bias_sigma: 0.05
  init_gyro_bias_sigma: 0.01
  init_imu_window_s: 0.5
  use_depth: true
  depth_sigma_m: 0.02
  max_speed_mps: 4.0
  max_imu_gap_s: 0.5
inference:
  onnx_library: ""
  intra_op_threads: 1
)";

void expectConfigError(const std::string& text, const std::string& fragment) {
  const std::string path = writeTemp("bad.yaml", text);
  try {
    hvio::RuntimeOptions::fromFile(path);
    FAIL() << "expected ConfigError containing '" << fragment << "'";
  } catch (const hvio::ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(fragment), std::string::npos) << msg;
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
  }
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  s.replace(s.find(from), from.size(), to);
  return s;
}

}  // namespace

TEST(RuntimeConfig, ShippedDefaultLoads) {
  const auto o = hvio::RuntimeOptions::fromFile(std::string(HVIO_SOURCE_DIR) + "/../configs/runtime/default.yaml");
  EXPECT_EQ(o.name, "default");
  EXPECT_GT(o.smoother.lag_s, 0.0);
  EXPECT_GT(o.imu.gyro_noise_density, 0.0);
}

TEST(RuntimeConfig, ValidFileRoundTrips) {
  const auto o = hvio::RuntimeOptions::fromFile(writeTemp("ok.yaml", kValid));
  EXPECT_DOUBLE_EQ(o.imu.accel_random_walk, 3.0e-3);
  EXPECT_DOUBLE_EQ(o.smoother.lag_s, 2.0);
}

TEST(RuntimeConfig, UnknownKeyNamesKeyAndFile) {
  expectConfigError(replace(kValid, "  lag_s: 2.0\n", "  lag_s: 2.0\n  lag_frames: 3\n"), "smoother.lag_frames");
}

TEST(RuntimeConfig, MissingKeyNamesKeyAndFile) {
  expectConfigError(replace(kValid, "  gravity_mps2: 9.81\n", ""), "imu.gravity_mps2");
}

TEST(RuntimeConfig, WrongTypeNamesKeyAndValue) {
  expectConfigError(replace(kValid, "lag_s: 2.0", "lag_s: two"), "smoother.lag_s");
}

TEST(RuntimeConfig, OutOfRangeValueNamesKey) {
  expectConfigError(replace(kValid, "gyro_noise_density: 1.7e-4", "gyro_noise_density: -1"), "gyro_noise_density");
}

TEST(RuntimeConfig, MissingFileAndBadYaml) {
  expectConfigError("name: [unclosed", "not valid YAML");
  EXPECT_THROW(hvio::RuntimeOptions::fromFile("/nonexistent/x.yaml"), hvio::ConfigError);
}
