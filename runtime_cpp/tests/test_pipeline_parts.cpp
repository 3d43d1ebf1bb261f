// Parts of the pipeline around the front-end and estimator: the gyro rotation between frames
// the stamp filter, the stream runner's queue and decoding, the run's health judgement, the run
// report (folder, segments, interrupted runs) and the staged run folder.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>

#include <thread>

#include "hvio/core/errors.h"
#include "hvio/io/stamp_filter.h"
#include "hvio/pipeline/gyro_rotation.h"
#include "hvio/pipeline/recording_run.h"
#include "hvio/pipeline/run_health.h"
#include "hvio/pipeline/run_report.h"
#include "hvio/pipeline/stream_runner.h"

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

TEST(StampFilter, DropsStampsThatGoBackAndSingleCorruptedOnesKeepsRealJumps) {
  const TimeNs s = kNsPerSecond, J = 5 * s;
  std::vector<std::string> notes;
  // 3 goes back, 5 is a corrupted stamp (7e18) the next row ignores, 8.. is a real 1-h jump.
  const std::vector<TimeNs> t = {100 * s,        101 * s, 102 * s, 101 * s,  103 * s,
                                 7000000000 * s, 104 * s, 105 * s, 3705 * s, 3706 * s};
  EXPECT_EQ(io::stampOutliers(t, J, "imu.csv", &notes), (std::vector<size_t>{3, 5}));
  ASSERT_EQ(notes.size(), 2u);
  EXPECT_NE(notes[0].find("imu.csv: row 4"), std::string::npos) << notes[0];
  EXPECT_NE(notes[1].find("corrupted"), std::string::npos) << notes[1];
  // A corrupted first row: the rows after it agree with each other, not with it.
  EXPECT_EQ(io::stampOutliers({9000 * s, 100 * s, 101 * s, 102 * s}, J, "x", nullptr), (std::vector<size_t>{0}));
  EXPECT_TRUE(io::stampOutliers({100 * s, 101 * s, 102 * s}, J, "x", nullptr).empty());
}

TEST(BoundedQueue, KeepsOrderClosesAndCancelUnblocksAWaitingProducer) {
  pipeline::BoundedQueue<int> q(2);
  std::thread producer([&] {
    for (int i = 0; i < 100; ++i) ASSERT_TRUE(q.push(i));
    q.close();
  });
  int v = -1, n = 0;
  while (q.pop(&v)) EXPECT_EQ(v, n++);
  producer.join();
  EXPECT_EQ(n, 100);
  pipeline::BoundedQueue<int> full(1);
  ASSERT_TRUE(full.push(1));
  std::thread blocked([&] { EXPECT_FALSE(full.push(2)); });  // waits for room until cancelled
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  full.cancel();
  blocked.join();
  EXPECT_FALSE(full.pop(&v));
}

TEST(DecodeGrey, SamePixelsFromFileBytesAndArrayNamesBrokenOnes) {
  const fs::path d = fs::temp_directory_path() / ("hvio_test_decode_" + std::to_string(::getpid()));
  fs::create_directories(d);
  cv::Mat bgr(24, 32, CV_8UC3);
  cv::randu(bgr, 0, 255);
  const std::string png = (d / "a.png").string();
  cv::imwrite(png, bgr);
  pipeline::ImageData from_file{png, png, {}, {}};
  std::ifstream in(png, std::ios::binary);
  pipeline::ImageData from_bytes{"bytes", "", std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {}), {}};
  const cv::Mat a = pipeline::decodeGrey(from_file), b = pipeline::decodeGrey(from_bytes);
  ASSERT_EQ(a.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  pipeline::ImageData broken{"cam0/7.png", "", {1, 2, 3}, {}};
  try {
    pipeline::decodeGrey(broken);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cam0/7.png"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}

namespace {

pipeline::PipelineSummary healthySummary() {
  pipeline::PipelineSummary s;
  s.counts.frames = s.counts.initialised_frames = 200;
  s.t_first_ns = 100 * kNsPerSecond;
  s.t_last_ns = 110 * kNsPerSecond;
  s.segments.resize(1);
  s.max_step_m = 0.02;
  s.max_step_speed_mps = 0.4;
  return s;
}

}  // namespace

TEST(RunHealth, OkDegradedAndFailedWithTheirReasons) {
  auto s = healthySummary();
  EXPECT_EQ(pipeline::judgeRun(s, {}).status, pipeline::RunStatus::kOk);
  s.counts.imu_rejected = 5;
  auto h = pipeline::judgeRun(s, {});
  EXPECT_EQ(h.status, pipeline::RunStatus::kDegraded);
  ASSERT_EQ(h.reasons.size(), 1u);
  EXPECT_NE(h.reasons[0].find("5 IMU sample"), std::string::npos) << h.reasons[0];
  s.segments.resize(2);  // a restart after a clock jump
  EXPECT_EQ(pipeline::judgeRun(s, {}).reasons.size(), 2u);
  s.max_step_m = 1e6;  // a kilometre-scale jump between two frames is never "degraded"
  s.max_step_speed_mps = 2e7;
  EXPECT_EQ(pipeline::judgeRun(s, {}).status, pipeline::RunStatus::kFailed);
  auto none = healthySummary();
  none.counts.frames = none.counts.initialised_frames = 0;
  EXPECT_EQ(pipeline::judgeRun(none, {}).status, pipeline::RunStatus::kFailed);
  EXPECT_EQ(pipeline::judgeRun(healthySummary(), {true, 0, 0}).status, pipeline::RunStatus::kFailed);
  EXPECT_EQ(pipeline::judgeRun(healthySummary(), {false, 3, 0}).status, pipeline::RunStatus::kDegraded);
}

TEST(RunHealth, ALateStartIsDegradedWithItsWait) {
  auto s = healthySummary();
  backend::EstimatorEvent wait;
  wait.kind = backend::EventKind::kDelayedStart;
  wait.size = 0.5;  // a few frames: a normal start
  s.segments[0].events.push_back(wait);
  EXPECT_EQ(pipeline::judgeRun(s, {}).status, pipeline::RunStatus::kOk);
  s.segments[0].events[0].size = 3.0;
  s.counts.initialised_frames = 140;  // 30 % of the frames before the start
  const auto h = pipeline::judgeRun(s, {});
  EXPECT_EQ(h.status, pipeline::RunStatus::kDegraded);
  ASSERT_EQ(h.reasons.size(), 1u);
  EXPECT_NE(h.reasons[0].find("waited 3.00 s"), std::string::npos) << h.reasons[0];
}

TEST(RunReport, WritesTheFolderMarksSegmentsAndKeepsAnInterruptedRunPartial) {
  const fs::path d = fs::temp_directory_path() / ("hvio_test_report_" + std::to_string(::getpid()));
  fs::remove_all(d);
  auto state = [](TimeNs t, double x) {
    backend::EstimatorState st;
    st.t_ns = t;
    st.initialised = true;
    st.T_w_b = gtsam::Pose3(gtsam::Rot3(), gtsam::Point3(x, 0, 0));
    return st;
  };
  auto s = healthySummary();
  s.segments.resize(2);
  s.segments[1].segment = {1, 105 * kNsPerSecond, "clock jump of 3600.000 s"};
  s.segments[1].keyframes = {{105 * kNsPerSecond, gtsam::Pose3()}};
  {
    pipeline::RunReport report((d / "run").string());
    report.onSegment({0, 100 * kNsPerSecond, "start"});
    report.onState(state(100 * kNsPerSecond, 0.0));
    report.onSegment(s.segments[1].segment);
    report.onState(state(105 * kNsPerSecond, 0.0));
    pipeline::RunContext c;
    c.sequence = "seq";
    const auto info = report.close(s, c);
    EXPECT_EQ(info["status"], "degraded");
    EXPECT_EQ(info["segments"].size(), 2u);
  }
  std::ifstream traj(d / "run" / "trajectory.tum");
  const std::string text((std::istreambuf_iterator<char>(traj)), {});
  EXPECT_NE(text.find("# segment 1 from t_ns=105000000000: clock jump"), std::string::npos) << text;
  EXPECT_TRUE(fs::exists(d / "run" / "keyframes.tum"));
  {
    pipeline::RunReport report((d / "stopped").string());
    report.onState(state(100 * kNsPerSecond, 0.0));
    pipeline::RunContext c;
    c.interrupted = true;
    EXPECT_EQ(report.close(healthySummary(), c)["status"], "failed");
  }
  EXPECT_FALSE(fs::exists(d / "stopped" / "trajectory.tum"));  // nothing that looks complete
  EXPECT_TRUE(fs::exists(d / "stopped" / "trajectory.tum.partial"));
  fs::remove_all(d);
}

TEST(StagedFolder, RefusesANonEmptyFolderAndReplacesItWhole) {
  const fs::path d = fs::temp_directory_path() / ("hvio_test_staged_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d / "out");
  std::ofstream(d / "out" / "run.mcap") << "stale";
  EXPECT_THROW(pipeline::StagedFolder((d / "out").string(), false), InputError);
  {
    pipeline::StagedFolder f((d / "out").string(), true);
    std::ofstream(fs::path(f.path()) / "run.json") << "{}";
    EXPECT_TRUE(fs::exists(d / "out" / "run.mcap"));  // untouched until the run is complete
    f.commit();
  }
  EXPECT_TRUE(fs::exists(d / "out" / "run.json"));
  EXPECT_FALSE(fs::exists(d / "out" / "run.mcap"));  // no stale file of the earlier run
  fs::remove_all(d);
}
