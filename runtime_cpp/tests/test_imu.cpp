// ASL IMU reader and pre-integration against closed-form answers.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "hvio/backend/imu_preintegration.h"
#include "hvio/core/errors.h"
#include "hvio/io/asl_imu_reader.h"

namespace {

std::string writeImu(const std::string& name, const std::vector<std::string>& rows) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream out(path);
  out << "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
         "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";
  for (const auto& r : rows) out << r << "\n";
  return path;
}

void expectInputError(const std::vector<std::string>& rows, const std::string& fragment) {
  const auto path = writeImu("bad_imu.csv", rows);
  try {
    hvio::io::readAslImuCsv(path);
    FAIL() << "expected InputError with '" << fragment << "'";
  } catch (const hvio::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(AslImuReader, ReadsRows) {
  const auto path = writeImu(
      "imu.csv", {"1403715273262142976,0.1,0.2,0.3,9.0,0.1,-0.2", "1403715273267142912,0.1,0.2,0.3,9.0,0.1,-0.2"});
  const auto s = hvio::io::readAslImuCsv(path);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[1].t_ns, 1403715273267142912LL);
  EXPECT_DOUBLE_EQ(s[0].accel_b_mps2.z(), -0.2);
}

TEST(AslImuReader, BadRowsNameLineColumnAndValue) {
  expectInputError({"1403715273262142976,0.1,0.2"}, ":2: expected 7 columns");
  expectInputError({"1403715273262142976,0.1,abc,0.3,9,0,0"}, "'w_y' has value 'abc'");
  expectInputError({"1403715273262142976,0,0,0,9,0,0", "1403715273262142976,0,0,0,9,0,0"}, "not after");
  expectInputError({"1403715273.26,0,0,0,9,0,0"}, "timestamp");
  expectInputError({"1403715,0,0,0,9,0,0"}, "looks like seconds");
  expectInputError({"1403715273262142976,0,nan,0,9,0,0"}, "not finite");
}

TEST(Preintegration, ConstantRateAndForceMatchClosedForm) {
  // Body spins at w_z about its own z with zero linear acceleration in the world:
  // specific force = -g rotated into the body = (0, 0, +9.81) whatever the yaw.
  std::vector<hvio::ImuSample> samples;
  const double wz = 0.5;
  for (int i = 0; i <= 400; ++i) {
    hvio::ImuSample s;
    s.t_ns = 1000000000LL + i * 5000000LL;  // 200 Hz from t = 1 s
    s.gyro_b_radps = {0, 0, wz};
    s.accel_b_mps2 = {0, 0, 9.81};
    samples.push_back(s);
  }
  hvio::backend::ImuNoiseOptions noise;
  const auto r =
      hvio::backend::preintegrate(samples, 1100000000LL, 2100000000LL, noise, gtsam::imuBias::ConstantBias());
  EXPECT_NEAR(r.dt_s, 1.0, 1e-12);
  EXPECT_NEAR(gtsam::Rot3::Logmap(r.delta_R).z(), wz * 1.0, 1e-9);
  // Pre-integrated (gravity-free) velocity: integral of R(t) * f dt = (0, 0, 9.81 * 1 s).
  EXPECT_NEAR(r.delta_v.z(), 9.81, 1e-9);
  EXPECT_NEAR(r.delta_p.z(), 0.5 * 9.81, 1e-9);
  EXPECT_EQ(r.n_samples, 200);
  // Predicted state at t1 from rest: stays put (gravity cancels the specific force).
  const gtsam::NavState x1 = r.pim.predict(gtsam::NavState(), gtsam::imuBias::ConstantBias());
  EXPECT_LT(x1.position().norm(), 1e-9);
  EXPECT_LT(x1.velocity().norm(), 1e-9);
}

TEST(Preintegration, RefusesUncoveredIntervalAndGaps) {
  std::vector<hvio::ImuSample> samples(3);
  samples[0].t_ns = 0;
  samples[1].t_ns = 5000000;
  samples[2].t_ns = 900000000;  // 0.895 s gap
  hvio::backend::ImuNoiseOptions noise;
  EXPECT_THROW(hvio::backend::preintegrate(samples, 0, 2000000000LL, noise, {}), hvio::InputError);
  try {
    hvio::backend::preintegrate(samples, 0, 800000000LL, noise, {});
    FAIL();
  } catch (const hvio::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("gap"), std::string::npos) << e.what();
  }
}
