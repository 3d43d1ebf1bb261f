// Parts of the pipeline around the front-end and estimator: the gyro rotation between frames
// and the image prefetcher (order, errors named, bounded queue).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>

#include "hvio/io/image_prefetcher.h"
#include "hvio/pipeline/gyro_rotation.h"

namespace fs = std::filesystem;
using namespace hvio;

namespace {

ImuSample gyroSample(TimeNs t_ns, const Eigen::Vector3d& w) {
  ImuSample s;
  s.t_ns = t_ns;
  s.gyro_b_radps = w;
  return s;
}

double angleBetween(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  return Eigen::AngleAxisd(A.transpose() * B).angle();
}

}  // namespace

TEST(GyroRotation, ConstantRateBetweenFramesOffTheImuGrid) {
  // 200 Hz gyro, frames at 3 ms past the IMU grid; 0.5 rad/s about x then y (bias 0.01 removed).
  const Eigen::Vector3d bias(0.01, -0.02, 0.005);
  pipeline::GyroRotation g;
  g.setGyroBias(bias);
  const TimeNs dt = 5'000'000;
  const TimeNs t_frame0 = 100 * dt + 3'000'000, t_frame1 = t_frame0 + 50'000'000;
  std::optional<Eigen::Matrix3d> first, second;
  for (TimeNs t = 0; t <= t_frame1; t += dt) {
    if (t > t_frame0 && !first) first = g.take(t_frame0).value_or(Eigen::Matrix3d::Zero());
    g.addImu(gyroSample(t, (t < t_frame0 ? Eigen::Vector3d(0.5, 0, 0) : Eigen::Vector3d(0, 0.5, 0)) + bias));
  }
  // First take of all: no previous frame, no rotation.
  pipeline::GyroRotation fresh;
  EXPECT_FALSE(fresh.take(0).has_value());
  second = g.take(t_frame1);
  ASSERT_TRUE(second.has_value());
  // The rate switched at the first IMU sample after t_frame0 (zero-order hold): 2 ms of x-rate,
  // then 48 ms of y-rate.
  const Eigen::Matrix3d expected = Eigen::AngleAxisd(0.5 * 0.002, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                                   Eigen::AngleAxisd(0.5 * 0.048, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_LT(angleBetween(*second, expected), 1e-9);
}

TEST(GyroRotation, GapMakesThePredictionInvalid) {
  pipeline::GyroRotation g(0.05);
  g.addImu(gyroSample(0, Eigen::Vector3d::Zero()));
  EXPECT_FALSE(g.take(1'000'000).has_value());  // first frame
  g.addImu(gyroSample(5'000'000, Eigen::Vector3d(0, 0, 1)));
  EXPECT_TRUE(g.take(10'000'000).has_value());
  g.addImu(gyroSample(200'000'000, Eigen::Vector3d(0, 0, 1)));  // 190 ms without a sample
  EXPECT_FALSE(g.take(210'000'000).has_value());
  g.addImu(gyroSample(215'000'000, Eigen::Vector3d(0, 0, 1)));
  EXPECT_TRUE(g.take(220'000'000).has_value());
}

TEST(GyroRotation, CameraRotationMovesBearingsLikeTheBody) {
  // A camera looking along body +x; the body yaws +0.1 rad: a point straight ahead of the
  // earlier camera appears rotated by -0.1 rad about the camera's axis that is body z.
  Eigen::Matrix3d R_b_c;
  R_b_c << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // optical z = body x, optical x = -body y, optical y = -body z
  const Eigen::Matrix3d R_b0_b1 = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d R_c1_c0 = pipeline::cameraRotation(R_b0_b1, R_b_c);
  const Eigen::Vector3d p_b0(5, 0, 0);  // on the optical axis of c0
  const Eigen::Vector3d p_b1 = R_b0_b1.transpose() * p_b0;
  const Eigen::Vector3d b_c1_expected = R_b_c.transpose() * p_b1;
  const Eigen::Vector3d b_c1 = R_c1_c0 * (R_b_c.transpose() * p_b0);
  EXPECT_LT((b_c1 - b_c1_expected).norm(), 1e-12);
  EXPECT_GT(b_c1.x(), 0.4);  // yaw left (+z up): the point moves to the right of the image
}

TEST(ImagePrefetcher, DeliversInOrderNamesBrokenFilesAndStopsEarly) {
  const fs::path d = fs::temp_directory_path() / ("hvio_test_prefetch_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  std::vector<io::ImageJob> jobs;
  for (int i = 0; i < 12; ++i) {
    const fs::path p = d / (std::to_string(i) + ".png");
    if (i == 5) {
      std::ofstream(p) << "not a png";
    } else {
      cv::imwrite(p.string(), cv::Mat(24, 32, CV_8UC1, cv::Scalar(10 * i)));
    }
    jobs.push_back({static_cast<TimeNs>(i) * 1000, {static_cast<TimeNs>(i), p.string()}, std::nullopt});
  }
  {
    io::ImagePrefetcher pf(jobs, 3);
    io::DecodedFrame f;
    int n = 0;
    while (pf.next(&f)) {
      EXPECT_EQ(f.t_ns, n * 1000);
      if (n == 5) {
        EXPECT_TRUE(f.left.empty());
        EXPECT_NE(f.error.find("5.png"), std::string::npos) << f.error;
      } else {
        ASSERT_EQ(f.left.rows, 24);
        EXPECT_EQ(f.left.at<uchar>(0, 0), 10 * n);
        EXPECT_TRUE(f.error.empty());
      }
      ++n;
    }
    EXPECT_EQ(n, 12);
  }
  {
    io::ImagePrefetcher pf(jobs, 2);  // destroyed with frames still queued: joins, no hang
    io::DecodedFrame f;
    ASSERT_TRUE(pf.next(&f));
  }
  fs::remove_all(d);
}
