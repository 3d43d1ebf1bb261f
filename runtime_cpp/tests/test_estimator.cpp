// The VIO estimator on a synthetic stereo (and mono + pressure) scenario with exact truth and its
// failure handling: gaps, bad IMU samples, divergences. The factors' own tests are one file each
// (test_<factor>.cpp).
#include <gtest/gtest.h>

#include "sim_scenario.h"

#include <algorithm>
#include <iostream>
#include <optional>

using hvio::backend::EventKind;
using hvio::testing::Scenario;

namespace {

struct RunResult {
  double max_pos_err_m = 0, final_pos_err_m = 0;
  double max_abs_position_m = 0;      ///< the largest |p_w| of any state
  double max_keyframe_speed_mps = 0;  ///< the largest |v_w| of any keyframe state
  int n_frames = 0, n_keyframes = 0;
  std::vector<hvio::backend::EstimatorEvent> events;
  int reinits = 0;
  double first_init_t_s = -1, last_kf_t_s = -1;
  double min_kf_gap_s = 1e9;                    ///< over all keyframes
  double min_kf_gap_settled_s = 1e9;            ///< over keyframes 1 s or more after the start
  int left_only_factors = 0;                    ///< visual factors added while the right camera matched nothing
  std::optional<gtsam::Pose3> T_b_c0_estimate;  ///< estimate_extrinsic: the final mount
  double distance_ratio = 0;                    ///< distance the estimate travelled since its start / the truth's
  double first_speed_error_mps = 0;             ///< estimated - true speed at the first initialised state
  double first_tilt_error_deg = 0;              ///< angle between estimated and true gravity (body frame) there
  double first_gyro_bias_error_radps = 0;       ///< |estimated - true gyro bias| there
  int unwritten_at_end = 0;                     ///< states finish() still had (a start-up window longer than the run)
  hvio::backend::MapReuseStats map;             ///< estimator.map_reuse: what the local map did
};

// Faults injected into the scenario (times in s from its start; from < 0: none).
struct Faults {
  double drop_imu_from = -1, drop_imu_to = -1;                 ///< an IMU gap
  double dark_from = -1, dark_to = -1;                         ///< frames with no features (a blackout)
  double left_only_from = -1, left_only_to = -1;               ///< the right camera matches nothing
  double absurd_imu_from = -1;                                 ///< 5 IMU rows from here with values 1e20..1e30
  const hvio::backend::RigGeometry* calibrated_rig = nullptr;  ///< what the estimator is told
};

hvio::backend::EstimatorOptions testOptions() {
  hvio::backend::EstimatorOptions o;
  o.lag_s = 2.0;
  o.keyframe_interval_s = 0.25;
  return o;
}

// The IMU reading at ts, or one of the absurd rows of `faults`.
hvio::ImuSample imuSample(const Scenario& sc, hvio::TimeNs t_ns, double ts, const Faults& faults, int* n_absurd) {
  hvio::ImuSample s;
  s.t_ns = t_ns;
  sc.imu(ts, &s.accel_b_mps2, &s.gyro_b_radps);
  s.gyro_b_radps += sc.gyro_bias_radps;
  if (faults.absurd_imu_from >= 0 && ts >= faults.absurd_imu_from && *n_absurd < 5) {
    const double v = std::pow(10.0, 20 + 2.5 * (*n_absurd)++);
    s.accel_b_mps2 = gtsam::Vector3(v, -v, v);
    s.gyro_b_radps = gtsam::Vector3(-v, v, 0.5 * v);
  }
  return s;
}

// Scenario::descriptors: each landmark's descriptor and, per landmark, the frame it was last seen
// in and how often it came back into view (its track id changes each time).
struct Retracking {
  std::vector<hvio::FeatureDescriptor> descriptor;
  std::vector<int> last_frame, pass;
  int frame = 0;
  std::mt19937 rng{11};
};

// The landmark's descriptor with 8 of 256 bits flipped (another view of it); a new track id if the
// landmark was not seen in the frame before.
void describeView(size_t j, hvio::FeatureObs* o, Retracking* rt) {
  if (rt->descriptor.empty()) {
    rt->descriptor.resize(5000);
    for (auto& d : rt->descriptor)
      for (auto& byte : d) byte = static_cast<std::uint8_t>(rt->rng() & 0xff);
    rt->last_frame.assign(5000, -10);
    rt->pass.assign(5000, 0);
  }
  if (rt->last_frame[j] < rt->frame - 1) ++rt->pass[j];
  rt->last_frame[j] = rt->frame;
  o->track_id = static_cast<std::int64_t>(j) + 100000LL * rt->pass[j];
  o->descriptor = rt->descriptor[j];
  for (int k = 0; k < 8; ++k) {
    const unsigned bit = rt->rng() % 256;
    o->descriptor[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
  }
  o->has_descriptor = true;
}

// The features of the scenario's landmarks at frame time tf (none in a blackout).
hvio::FrameFeatures frameFeatures(const Scenario& sc, const std::vector<gtsam::Point3>& lms, hvio::TimeNs t_frame,
                                  double tf, const Faults& faults, std::mt19937& rng, Retracking* rt) {
  const auto rig = sc.rig();
  std::normal_distribution<double> px_noise(0.0, sc.pixel_noise_px);
  hvio::FrameFeatures ff;
  ff.t_ns = t_frame;
  if (tf >= faults.dark_from && tf < faults.dark_to) return ff;
  const gtsam::Pose3 T_w_b = sc.pose(tf);
  for (size_t j = 0; j < lms.size(); ++j) {
    hvio::FeatureObs o;
    bool visible = true;
    for (int c = 0; c < static_cast<int>(rig.cameras.size()) && visible; ++c) {
      const gtsam::Point3 p_c = T_w_b.compose(rig.cameras[c].T_b_c).transformTo(lms[j]);
      const double u = 400 * p_c.x() / p_c.z() + 320 + px_noise(rng), v = 400 * p_c.y() / p_c.z() + 240 + px_noise(rng);
      visible = p_c.z() > 0.3 && p_c.z() < 12 && u > 0 && u < 640 && v > 0 && v < 480;
      const cv::Point2f xn(static_cast<float>((u - 320) / 400), static_cast<float>((v - 240) / 400));
      (c == 0 ? o.xn0 : o.xn1) = xn;
      (c == 0 ? o.uv0 : o.uv1) = cv::Point2f(static_cast<float>(u), static_cast<float>(v));
    }
    if (!visible) continue;
    o.track_id = static_cast<std::int64_t>(j);
    if (sc.descriptors) describeView(j, &o, rt);
    o.has_right = !sc.mono && !(tf >= faults.left_only_from && tf < faults.left_only_to);
    ff.obs.push_back(o);
    if (ff.obs.size() >= 150) break;
  }
  ++rt->frame;
  return ff;
}

// One state the estimator returned, against the truth.
void scoreState(const Scenario& sc, const hvio::backend::EstimatorState& state, hvio::TimeNs t0, const Faults& faults,
                hvio::TimeNs* first_t, RunResult* r) {
  const double tf_state = hvio::nsToSeconds(state.t_ns - t0);
  const gtsam::Pose3 T_w_b_true = sc.pose(tf_state);
  if (r->first_init_t_s < 0) {
    r->first_init_t_s = tf_state;
    r->first_speed_error_mps = (state.v_w.norm() - sc.velocity(tf_state).norm());
    const gtsam::Unit3 up_est(state.T_w_b.rotation().unrotate(gtsam::Point3(0, 0, 1)));
    const gtsam::Unit3 up_true(T_w_b_true.rotation().unrotate(gtsam::Point3(0, 0, 1)));
    r->first_tilt_error_deg = std::acos(std::clamp(up_est.dot(up_true), -1.0, 1.0)) * 180.0 / M_PI;
    r->first_gyro_bias_error_radps = (state.bias.gyroscope() - sc.gyro_bias_radps).norm();
  }
  if (state.is_keyframe) {
    if (r->last_kf_t_s >= 0) {
      r->min_kf_gap_s = std::min(r->min_kf_gap_s, tf_state - r->last_kf_t_s);
      if (tf_state - r->first_init_t_s >= 1.0 + 1e-6) {
        r->min_kf_gap_settled_s = std::min(r->min_kf_gap_settled_s, tf_state - r->last_kf_t_s);
      }
    }
    r->last_kf_t_s = tf_state;
    r->max_keyframe_speed_mps = std::max(r->max_keyframe_speed_mps, state.v_w.norm());
  }
  if (tf_state >= faults.left_only_from && tf_state < faults.left_only_to)
    r->left_only_factors += state.n_visual_factors;
  if (*first_t < 0) *first_t = state.t_ns;
  ++r->n_frames;
  r->n_keyframes += state.is_keyframe;
  // The estimator's world starts at the first body position with the first heading as yaw 0.
  const gtsam::Pose3 T0 = sc.pose(hvio::nsToSeconds(*first_t - t0));
  const gtsam::Pose3 T_est_truth(gtsam::Rot3::Rz(-T0.rotation().yaw()), gtsam::Point3(0, 0, 0));
  const gtsam::Point3 p_truth = T_est_truth.transformFrom(T_w_b_true.translation() - T0.translation());
  const double err = (state.T_w_b.translation() - p_truth).norm();
  // Errors after 1 s: the start speed is unknown to the estimator (prior 0 +- 0.3 m/s).
  if (tf_state - hvio::nsToSeconds(*first_t - t0) > 1.0) r->max_pos_err_m = std::max(r->max_pos_err_m, err);
  r->final_pos_err_m = err;
  r->max_abs_position_m = std::max(r->max_abs_position_m, state.T_w_b.translation().norm());
  // Both start at the estimator's origin: the distances travelled are the norms.
  if (p_truth.norm() > 1e-6) r->distance_ratio = state.T_w_b.translation().norm() / p_truth.norm();
}

// Feeds the scenario, with `faults`, to the estimator.
RunResult run(const Scenario& sc, const hvio::backend::EstimatorOptions& opt, const Faults& faults = {}) {
  hvio::backend::ImuNoiseOptions noise;
  // The measurements come from the true rig; the estimator may be given another calibration.
  hvio::backend::VioEstimator est(opt, noise, faults.calibrated_rig ? *faults.calibrated_rig : sc.rig());
  const auto lms = sc.landmarks();
  std::mt19937 rng(5), rng_depth(7);
  Retracking retracking;
  std::normal_distribution<double> depth_noise(0.0, std::max(0.0, sc.pressure_noise_m));
  const hvio::TimeNs t0 = 1000000000000LL;
  const hvio::TimeNs imu_dt = hvio::secondsToNs(1.0 / sc.imu_rate_hz), pressure_dt = hvio::secondsToNs(1.0 / 15.0);
  const int imu_per_frame = static_cast<int>(std::lround(sc.imu_rate_hz / sc.cam_rate_hz));
  RunResult r;
  hvio::TimeNs t_imu = t0, t_pressure = t0, first_t = -1;
  int n_absurd = 0;
  const int n_frames = static_cast<int>(sc.duration_s * sc.cam_rate_hz);
  for (int f = 0; f < n_frames; ++f) {
    const hvio::TimeNs t_frame = t0 + f * imu_per_frame * imu_dt;
    for (; t_imu <= t_frame; t_imu += imu_dt) {
      const double ts = hvio::nsToSeconds(t_imu - t0);
      if (ts < 0 || (ts >= faults.drop_imu_from && ts < faults.drop_imu_to)) continue;
      est.addImu(imuSample(sc, t_imu, ts, faults, &n_absurd));
    }
    for (; sc.pressure_noise_m >= 0 && t_pressure <= t_frame; t_pressure += pressure_dt) {
      hvio::PressureSample p;  // surface 5 m above the start
      p.t_ns = t_pressure;
      p.depth_m = 5.0 - sc.pose(hvio::nsToSeconds(t_pressure - t0)).translation().z() + depth_noise(rng_depth);
      est.addPressure(p);
    }
    const double tf = hvio::nsToSeconds(t_frame - t0);
    if (tf < 0.5) continue;  // frames start once 0.5 s of IMU (moving) is there
    hvio::FrameFeatures ff = frameFeatures(sc, lms, t_frame, tf, faults, rng, &retracking);
    // The front-end votes for a keyframe on every frame only where a test checks the
    // estimator's own spacing (elsewhere keyframes come from keyframe_interval_s: faster).
    ff.is_keyframe = opt.min_keyframe_interval_s > 0.1;
    // The frames the mono start-up window held back are decided with this one: their states
    // come first, each at its own time.
    const auto current = est.addFrame(ff);
    std::vector<hvio::backend::EstimatorState> states = est.takeDelayedStates();
    states.push_back(current);
    for (const auto& state : states) {
      if (state.initialised) scoreState(sc, state, t0, faults, &first_t, &r);
    }
  }
  est.finish();
  r.unwritten_at_end = static_cast<int>(est.takeDelayedStates().size());
  r.events = est.events();
  r.reinits = est.reinitCount();
  r.map = est.mapReuseStats();
  if (const auto e = est.extrinsicEstimate()) r.T_b_c0_estimate = e->estimated;
  return r;
}

Faults imuGap(double from_s, double to_s) {
  Faults f;
  f.drop_imu_from = from_s;
  f.drop_imu_to = to_s;
  return f;
}

const hvio::backend::EstimatorEvent& firstEvent(const RunResult& r, EventKind kind) {
  return *std::find_if(r.events.begin(), r.events.end(), [&](const auto& e) { return e.kind == kind; });
}

int countEvents(const RunResult& r, EventKind kind) {
  return static_cast<int>(
      std::count_if(r.events.begin(), r.events.end(), [&](const auto& e) { return e.kind == kind; }));
}

bool hasEvent(const RunResult& r, hvio::backend::EventKind kind) {
  for (const auto& e : r.events)
    if (e.kind == kind) return true;
  return false;
}

}  // namespace

TEST(VioEstimator, StereoScenarioTracksTruth) {
  Scenario sc;
  const RunResult r = run(sc, testOptions());
  EXPECT_GT(r.n_frames, 200);
  EXPECT_GT(r.n_keyframes, 40);
  EXPECT_EQ(r.reinits, 0);
  // 4.8 m of travel with 0.3 px noise: errors of a few centimetres at most.
  EXPECT_LT(r.max_pos_err_m, 0.05) << "final " << r.final_pos_err_m;
  for (const auto& e : r.events) ADD_FAILURE() << toString(e.kind) << ": " << e.detail;
}

TEST(VioEstimator, BlackoutIsBridgedByImuAndReported) {
  Scenario sc;
  Faults faults;
  faults.dark_from = 4.0;
  faults.dark_to = 6.0;
  const RunResult r = run(sc, testOptions(), faults);
  EXPECT_TRUE(hasEvent(r, EventKind::kVisualGap));
  EXPECT_TRUE(hasEvent(r, EventKind::kVisualRecovered));
  EXPECT_LT(r.max_pos_err_m, 0.15);
}

TEST(VioEstimator, StereoStartWaitsForFeatures) {
  // The recording begins in a blackout while the vehicle moves: no start from the velocity prior
  // alone (its dead reckoning ran away, issue #17); the start comes with the features, reported.
  Scenario sc;
  Faults faults;
  faults.dark_from = 0.0;
  faults.dark_to = 3.0;
  const RunResult r = run(sc, testOptions(), faults);
  EXPECT_GE(r.first_init_t_s, 3.0);
  ASSERT_EQ(countEvents(r, EventKind::kDelayedStart), 1);
  EXPECT_NEAR(firstEvent(r, EventKind::kDelayedStart).size, 2.5, 0.06);  // frames from 0.5 s
  EXPECT_LT(r.max_pos_err_m, 0.05);
  EXPECT_EQ(r.reinits, 0);
}

TEST(VioEstimator, LeftOnlyTracksStillConstrainTheStereoRig) {
  // The right camera matches nothing (dim water, weak texture): the tracks become multi-view
  // landmarks of the left camera instead of being dropped (before, no new landmark entered the graph).
  Scenario sc;
  Faults faults;
  faults.left_only_from = 3.0;
  faults.left_only_to = 1e9;
  const RunResult r = run(sc, testOptions(), faults);
  EXPECT_GT(r.left_only_factors, 1000);
  EXPECT_EQ(r.reinits, 0);
  EXPECT_LT(r.max_pos_err_m, 0.08) << "final " << r.final_pos_err_m;
}

TEST(VioEstimator, KeyframesKeepTheMinimumSpacing) {
  Scenario sc;
  auto opt = testOptions();
  opt.min_keyframe_interval_s = 0.14;
  const RunResult r = run(sc, opt);
  // the spacing holds once the start has settled; in the first second every vote is taken
  EXPECT_GE(r.min_kf_gap_settled_s, 0.14 - 1e-6);
  EXPECT_LT(r.min_kf_gap_s, 0.14 - 1e-6);
  EXPECT_LT(r.n_keyframes, r.n_frames / 2);
  EXPECT_LT(r.max_pos_err_m, 0.05) << "final " << r.final_pos_err_m;
}

TEST(VioEstimator, ImuGapIsReportedAndTheRunGoesOn) {
  Scenario sc;
  const RunResult r = run(sc, testOptions(), imuGap(5.0, 8.0));  // a 3-s IMU gap
  // Reported once, with its length, and one restart (before: one of each per frame of the gap).
  ASSERT_EQ(countEvents(r, EventKind::kImuGap), 1);
  EXPECT_EQ(countEvents(r, EventKind::kReinit), 1);
  EXPECT_EQ(r.reinits, 1);
  EXPECT_GT(r.n_frames, 200);  // it went on to the end, the frames of the gap bridged
  // 3 s without IMU on a turning path cannot be bridged exactly; it must stay bounded.
  EXPECT_LT(r.final_pos_err_m, 1.5);
}

TEST(VioEstimator, OneSecondImuGapIsOneEventOfOneSecond) {
  Scenario sc;
  const RunResult r = run(sc, testOptions(), imuGap(5.0, 6.0));
  ASSERT_EQ(countEvents(r, EventKind::kImuGap), 1);
  EXPECT_EQ(countEvents(r, EventKind::kReinit), 1);
  const auto& gap = firstEvent(r, EventKind::kImuGap);
  // The samples either side are 5 ms outside the gap.
  EXPECT_NEAR(gap.size, 1.0, 0.02) << gap.detail;
  EXPECT_EQ(toString(gap.kind), "imu_gap");
  EXPECT_LT(r.final_pos_err_m, 0.5);
}

TEST(VioEstimator, AbsurdImuRowsAreRefusedAndTheTrajectoryHolds) {
  // Five rows of 1e20..1e30 (a corrupted log): before, positions near 1e28 m for the rest of the run.
  Scenario sc;
  Faults faults;
  faults.absurd_imu_from = 4.0;
  const RunResult r = run(sc, testOptions(), faults);
  EXPECT_LT(r.max_abs_position_m, 1e3);
  EXPECT_LT(r.max_pos_err_m, 0.1) << "final " << r.final_pos_err_m;
  EXPECT_EQ(r.reinits, 0);
  ASSERT_EQ(countEvents(r, EventKind::kImuOutOfRange), 1);  // one burst, one event
  const auto& e = firstEvent(r, EventKind::kImuOutOfRange);
  EXPECT_EQ(e.size, 5.0) << e.detail;
}

TEST(VioEstimator, DivergenceNeverRestartsFromTheDivergedState) {
  // A speed bound below the vehicle's 0.4 m/s: every solved keyframe is "diverged". Each restart
  // must come from a plausible state (the IMU prediction only where it is itself within the
  // bounds, else at rest), so no keyframe state ever leaves the bounds and the run stays bounded.
  Scenario sc;
  sc.duration_s = 6.0;
  auto opt = testOptions();
  opt.max_speed_mps = 0.3;
  const RunResult r = run(sc, opt);
  EXPECT_GT(countEvents(r, EventKind::kDivergence), 3);
  EXPECT_EQ(countEvents(r, EventKind::kDivergence), countEvents(r, EventKind::kReinit));
  EXPECT_LE(r.max_keyframe_speed_mps, opt.max_speed_mps + 1e-9);
  EXPECT_LT(r.max_abs_position_m, 10.0);
}

TEST(VioEstimator, BadImuSamplesAreDroppedAndReported) {
  hvio::backend::VioEstimator est(testOptions(), {}, Scenario().rig());
  hvio::ImuSample s;
  s.t_ns = 2000000000;
  s.accel_b_mps2 = {0, 0, 9.81};
  est.addImu(s);
  s.t_ns = 1000000000;  // backwards
  est.addImu(s);
  s.t_ns = 3000000000;
  s.accel_b_mps2.x() = std::nan("");
  est.addImu(s);
  ASSERT_EQ(est.events().size(), 2u);
  EXPECT_EQ(est.events()[0].kind, EventKind::kTimeJump);
  EXPECT_NEAR(est.events()[0].size, 1.0, 1e-12);  // 1 s back
  EXPECT_EQ(est.events()[1].kind, EventKind::kNanMeasurement);
  // A burst of bad samples is one event that counts them; a good sample ends the burst.
  for (int i = 1; i <= 3; ++i) {
    s.t_ns = 3000000000 + i;
    est.addImu(s);
  }
  ASSERT_EQ(est.events().size(), 2u);
  EXPECT_EQ(est.events()[1].size, 4.0) << est.events()[1].detail;
  s.accel_b_mps2 = {0, 0, 9.81};
  s.t_ns = 3100000000;
  est.addImu(s);
  s.t_ns = 3200000000;
  s.gyro_b_radps = {0, 1e3, 0};  // 57000 deg/s: no gyroscope measures that
  est.addImu(s);
  ASSERT_EQ(est.events().size(), 3u);
  EXPECT_EQ(est.events()[2].kind, EventKind::kImuOutOfRange);
  EXPECT_EQ(toString(est.events()[2].kind), "imu_out_of_range");
}

// A mount knocked by 1.5 deg and 3.7 cm (the rig as a whole, as after a re-fit): with
// estimate_extrinsic the estimator finds the mount's rotation again (measured 1.5 -> 0.1 deg)
// and tracks better than with the knocked calibration held fixed.
TEST(VioEstimator, EstimatedExtrinsicMovesTowardsTheTrueMount) {
  Scenario sc;
  sc.wobble_rad = 0.15;  // rotation about every axis: the extrinsic is observable
  const auto truth = sc.rig();
  const gtsam::Pose3 knock(gtsam::Rot3::AxisAngle(gtsam::Unit3(1, -2, 0.5).point3(), 1.5 * M_PI / 180),
                           gtsam::Point3(0.03, -0.02, 0.01));
  auto calibrated = truth;
  for (auto& c : calibrated.cameras)
    c.T_b_c = truth.cameras[0].T_b_c.compose(knock).compose(truth.cameras[0].T_b_c.between(c.T_b_c));
  auto err = [&](const gtsam::Pose3& T) {
    const gtsam::Pose3 d = truth.cameras[0].T_b_c.between(T);
    return std::make_pair(gtsam::Rot3::Logmap(d.rotation()).norm() * 180 / M_PI, d.translation().norm());
  };
  const auto [rot0_deg, trans0_m] = err(calibrated.cameras[0].T_b_c);
  auto opt = testOptions();
  opt.estimate_extrinsic = true;
  opt.extrinsic_rotation_sigma_rad = 0.05;
  opt.extrinsic_translation_sigma_m = 0.05;
  Faults faults;
  faults.calibrated_rig = &calibrated;
  const RunResult r = run(sc, opt, faults);
  ASSERT_TRUE(r.T_b_c0_estimate.has_value());
  const auto [rot_deg, trans_m] = err(*r.T_b_c0_estimate);
  EXPECT_EQ(r.reinits, 0);
  EXPECT_LT(rot_deg, 0.3 * rot0_deg) << "from " << rot0_deg << " deg";
  // The lever arm is barely observable in 12 s (a few mm/s of rotation-induced camera motion):
  // it must not wander off, no more is claimed.
  EXPECT_LT(trans_m, trans0_m + 0.01) << "from " << trans0_m << " m";
  // The same knock with the extrinsic held fixed costs accuracy.
  const RunResult fixed = run(sc, testOptions(), faults);
  EXPECT_FALSE(fixed.T_b_c0_estimate.has_value());
  EXPECT_LT(r.max_pos_err_m, fixed.max_pos_err_m);
  std::cout << "extrinsic error: rotation " << rot0_deg << " -> " << rot_deg << " deg, translation " << trans0_m
            << " -> " << trans_m << " m; max position error " << fixed.max_pos_err_m << " m (fixed) vs "
            << r.max_pos_err_m << " m (estimated)\n";
}

// Mono + IMU + pressure, starting at the scenario's 0.4 m/s with a velocity prior of 0: the
// 15-cm heave seen by the pressure sensor and the camera brings the scale in within the run
// (distance 0.90x the truth after 8 s, 0.95x after 12 s, 0.99x after 16 s; 0.99x at 16 s with
// 0.2 or 0.5 px of noise too), if the landmark priors let it. With the stereo configs' 1-m
// prior on every landmark's world position the scale stays where the start left it (the
// test prints the ratio after 8 s; docs/numbers.md).
namespace {

// 16 s of mono + IMU + pressure (6 mm) and the estimator options both mono tests start from.
std::pair<Scenario, hvio::backend::EstimatorOptions> monoPressureCase() {
  Scenario sc;
  sc.duration_s = 16.0;
  sc.mono = true;
  sc.pressure_noise_m = 0.006;
  auto opt = testOptions();
  opt.keyframe_interval_s = 0.2;
  opt.depth_sigma_m = 0.006;
  opt.landmark_prior_sigma_m = 10.0;
  return {sc, opt};
}

}  // namespace

TEST(VioEstimator, MonoWithPressureKeepsTheScale) {
  auto [sc, opt] = monoPressureCase();
  opt.factorization = hvio::backend::Factorization::Qr;
  const RunResult r = run(sc, opt);
  EXPECT_EQ(r.reinits, 0);
  EXPECT_NEAR(r.distance_ratio, 1.0, 0.05);
  opt.landmark_prior_sigma_m = 1.0;
  sc.duration_s = 8.0;  // long enough to show it
  const RunResult pinned = run(sc, opt);
  EXPECT_LT(pinned.distance_ratio, 0.8);  // the prior, not the data, holds the scale
  std::cout << "mono + pressure: estimated / true distance " << r.distance_ratio
            << " after 16 s (landmark prior 10 m), " << pinned.distance_ratio << " after 8 s (1 m)\n";
}

// The same case with mono_landmarks: inverse_depth (landmarks as inverse depths in their first
// keyframe, the 10-m prior along the ray only): the distance holds with QR (0.98x, max position
// error 0.39 m; the points: 0.99x, 0.33 m) and with Cholesky (0.99x, 0.40 m), where one
// indeterminate system at the start (pose x2, 0.4 s in) still costs a re-initialisation.
TEST(VioEstimator, MonoInverseDepthKeepsTheScale) {
  auto [sc, opt] = monoPressureCase();
  opt.mono_landmarks = hvio::backend::MonoLandmarks::InverseDepth;
  for (const auto f : {hvio::backend::Factorization::Qr, hvio::backend::Factorization::Cholesky}) {
    opt.factorization = f;
    const RunResult inv = run(sc, opt);
    const bool qr = f == hvio::backend::Factorization::Qr;
    EXPECT_LE(inv.reinits, qr ? 0 : 1);
    EXPECT_NEAR(inv.distance_ratio, 1.0, 0.05);
    EXPECT_LT(inv.max_pos_err_m, 0.5);
    std::cout << "inverse depth (" << (qr ? "QR" : "Cholesky") << "): distance ratio " << inv.distance_ratio
              << ", max position error " << inv.max_pos_err_m << " m, re-initialisations " << inv.reinits << "\n";
  }
}

// The mono start-up alignment on a vehicle already cruising at 0.8 m/s (the prior start assumes
// 0 +- 0.3) with a gyro bias of 5.4 mrad/s: the window's batch fit finds the speed, the gyro bias
// and gravity, and the frames it held back are all output.
TEST(VioEstimator, MonoAlignmentFindsTheCruisingSpeed) {
  Scenario sc;
  sc.speed_mps = 0.8;
  sc.duration_s = 8.0;
  sc.mono = true;
  sc.pressure_noise_m = 0.006;
  sc.gyro_bias_radps = gtsam::Vector3(0.004, -0.003, 0.002);
  auto opt = testOptions();
  opt.keyframe_interval_s = 0.2;
  opt.depth_sigma_m = 0.006;
  opt.landmark_prior_sigma_m = 10.0;
  opt.factorization = hvio::backend::Factorization::Qr;
  opt.mono_init_window_s = 3.0;
  const RunResult aligned = run(sc, opt);
  for (const auto& e : aligned.events) std::cout << toString(e.kind) << ": " << e.detail << "\n";  // the fit's summary
  EXPECT_TRUE(hasEvent(aligned, EventKind::kMonoAlignment));
  EXPECT_FALSE(hasEvent(aligned, EventKind::kMonoAlignmentFailed));
  EXPECT_EQ(aligned.reinits, 0);
  EXPECT_LT(aligned.first_init_t_s, 0.6);  // the window's frames were not lost
  EXPECT_EQ(aligned.unwritten_at_end, 0);
  EXPECT_LT(std::abs(aligned.first_speed_error_mps), 0.1 * sc.speed_mps);  // 3 s give it to ~5 %
  EXPECT_LT(aligned.first_gyro_bias_error_radps, 0.001);                   // of 5.4 mrad/s
  EXPECT_LT(aligned.first_tilt_error_deg, 0.3);
  EXPECT_NEAR(aligned.distance_ratio, 1.0, 0.1);
  opt.mono_init_window_s = 0.0;
  const RunResult prior = run(sc, opt);
  EXPECT_LT(prior.first_speed_error_mps, -0.7);  // the prior start: v = 0 while cruising
  EXPECT_GT(aligned.distance_ratio, prior.distance_ratio + 0.1);
  std::cout << "mono start at 0.8 m/s, aligned (from the prior): speed error " << aligned.first_speed_error_mps << " ("
            << prior.first_speed_error_mps << ") m/s, gyro bias error " << aligned.first_gyro_bias_error_radps << " ("
            << prior.first_gyro_bias_error_radps << ") rad/s, tilt error " << aligned.first_tilt_error_deg << " ("
            << prior.first_tilt_error_deg << ") deg; distance ratio after 8 s " << aligned.distance_ratio << " ("
            << prior.distance_ratio << ")\n";
}

// Map reuse on laps of a circle (23.6 s a lap): the second lap sees the first lap's seabed again
// through new track ids. Without the local map those are new landmarks and the drift of the lap
// stays; with it they are re-found by descriptor and bring the first lap's estimate back.
// Removing the re-finding (refindLandmark) leaves both runs equal and fails the test.
TEST(VioEstimator, MapReuseRefindsLandmarksOnARevisitAndCutsTheDrift) {
  Scenario sc;
  sc.circle_radius_m = 1.5;
  sc.duration_s = 30.0;
  sc.pixel_noise_px = 1.0;
  sc.descriptors = true;
  hvio::backend::EstimatorOptions opt = testOptions();
  const RunResult off = run(sc, opt);
  opt.map_reuse = true;
  const RunResult on = run(sc, opt);
  std::cout << "revisit, final position error: " << off.final_pos_err_m << " m without map reuse, "
            << on.final_pos_err_m << " m with it (max " << off.max_pos_err_m << " / " << on.max_pos_err_m
            << " m); map: " << on.map.archived << " archived, " << on.map.refound << " re-found, " << on.map.rejoined
            << " rejoined, " << on.map.refused << " refused, " << on.map.entries << " entries\n";
  EXPECT_EQ(on.reinits, 0);
  EXPECT_EQ(off.map.refound, 0);
  EXPECT_GT(on.map.refound, 50);
  EXPECT_LT(on.final_pos_err_m, 0.7 * off.final_pos_err_m);
}
