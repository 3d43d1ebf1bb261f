// Runtime config loading: the shipped configs load; bad files are refused naming key and file.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "hvio/core/errors.h"
#include "hvio/runtime_options.h"

namespace {

// Named after the running test: ctest -j runs tests as parallel processes sharing TempDir().
std::string writeTemp(const std::string& name, const std::string& text) {
  const std::string path =
      ::testing::TempDir() + ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" + name;
  std::ofstream(path) << text;
  return path;
}

// The shipped default, as text, is the valid base that each test breaks in one place.
std::string readDefault() {
  std::ifstream in(std::string(HVIO_SOURCE_DIR) + "/../configs/runtime/default.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
const std::string kValid = readDefault();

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
  EXPECT_EQ(o.estimator.weight_mode, "handmade");
  EXPECT_EQ(o.frontend.detector.max_features, 150);
}

TEST(RuntimeConfig, UnknownKeyNamesKeyAndFile) {
  expectConfigError(replace(kValid, "  lag_s: 2.0", "  lag_s: 2.0\n  lag_frames: 3"), "smoother.lag_frames");
}

TEST(RuntimeConfig, MissingKeyNamesKeyAndFile) {
  expectConfigError(replace(kValid, "  gravity_mps2: 9.81", ""), "imu.gravity_mps2");
}

TEST(RuntimeConfig, WrongTypeNamesKeyAndValue) {
  expectConfigError(replace(kValid, "lag_s: 2.0", "lag_s: two"), "smoother.lag_s");
}

TEST(RuntimeConfig, OutOfRangeValueNamesKey) {
  expectConfigError(replace(kValid, "gyro_noise_density: 1.6968e-4", "gyro_noise_density: -1"), "gyro_noise_density");
}

TEST(RuntimeConfig, UnknownSolverNamesKeyAndValue) {
  expectConfigError(replace(kValid, "factorization: cholesky", "factorization: lu"), "estimator.factorization' is 'lu'");
}

TEST(RuntimeConfig, MonoInitWindowOutOfRangeNamesKeyAndValue) {
  expectConfigError(replace(kValid, "mono_init_window_s: 0.0", "mono_init_window_s: -1.0"),
                    "estimator.mono_init_window_s' must be within 0..30 s, got -1");
}

TEST(RuntimeConfig, MissingFileAndBadYaml) {
  expectConfigError("name: [unclosed", "not valid YAML");
  EXPECT_THROW(hvio::RuntimeOptions::fromFile("/nonexistent/x.yaml"), hvio::ConfigError);
}
