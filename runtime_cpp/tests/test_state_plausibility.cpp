// The divergence checks and the IMU sample check (backend/state_plausibility.h).
#include <gtest/gtest.h>

#include <cmath>

#include "hvio/backend/state_plausibility.h"

using hvio::backend::PlausibilityBounds;

TEST(StatePlausibility, StateChecksSpeedBiasesAndFiniteness) {
  const PlausibilityBounds bounds;
  std::string why;
  const gtsam::NavState ok(gtsam::Rot3(), gtsam::Point3(1, 2, 3), gtsam::Vector3(0.5, 0, 0));
  EXPECT_TRUE(hvio::backend::stateSane(ok, {}, 4.0, bounds, &why));
  EXPECT_FALSE(hvio::backend::stateSane(ok, {}, 0.4, bounds, &why));
  EXPECT_NE(why.find("speed"), std::string::npos) << why;
  EXPECT_FALSE(hvio::backend::stateSane(
      ok, gtsam::imuBias::ConstantBias(gtsam::Vector3(2.5, 0, 0), gtsam::Vector3::Zero()), 4.0, bounds, &why));
  EXPECT_NE(why.find("bias"), std::string::npos) << why;
  EXPECT_FALSE(hvio::backend::stateSane(
      ok, gtsam::imuBias::ConstantBias(gtsam::Vector3::Zero(), gtsam::Vector3(0, 0.6, 0)), 4.0, bounds, &why));
  const gtsam::NavState nan(gtsam::Rot3(), gtsam::Point3(std::nan(""), 0, 0), gtsam::Vector3::Zero());
  EXPECT_FALSE(hvio::backend::stateSane(nan, {}, 4.0, bounds, &why));
  EXPECT_EQ(why, "non-finite state");
}

TEST(StatePlausibility, AccelerationBetweenKeyframes) {
  const PlausibilityBounds bounds;  // 20 m/s^2
  std::string why;
  EXPECT_TRUE(hvio::backend::accelerationSane({0, 0, 0}, 0, {1, 0, 0}, 100000000, bounds, &why));   // 10 m/s^2
  EXPECT_FALSE(hvio::backend::accelerationSane({0, 0, 0}, 0, {3, 0, 0}, 100000000, bounds, &why));  // 30 m/s^2
  EXPECT_NE(why.find("acceleration 30"), std::string::npos) << why;
}

TEST(StatePlausibility, ImuSamplesBeyondTheSensorsRange) {
  const hvio::backend::ImuNoiseOptions sensor;  // 35 rad/s, 160 m/s^2
  std::string why;
  hvio::ImuSample s;
  s.accel_b_mps2 = {0, 0, 9.81};
  s.gyro_b_radps = {0.1, 0, 0};
  EXPECT_TRUE(hvio::backend::imuSampleSane(s, sensor, &why));
  s.accel_b_mps2.x() = 1e20;
  EXPECT_FALSE(hvio::backend::imuSampleSane(s, sensor, &why));
  s.accel_b_mps2.x() = 0;
  s.gyro_b_radps.z() = 40.0;  // 2300 deg/s
  EXPECT_FALSE(hvio::backend::imuSampleSane(s, sensor, &why));
  s.gyro_b_radps.z() = std::nan("");
  EXPECT_FALSE(hvio::backend::imuSampleSane(s, sensor, &why));
  EXPECT_EQ(why, "not finite");
}
