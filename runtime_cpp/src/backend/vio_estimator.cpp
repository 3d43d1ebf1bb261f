#include "hvio/backend/vio_estimator.h"

#include <gtsam/geometry/Cal3_S2.h>
#include <gtsam/nonlinear/NonlinearFactorGraph.h>
#include <gtsam/slam/PriorFactor.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "hvio/backend/depth_factor.h"
#include "hvio/backend/extrinsic_projection_factor.h"
#include "hvio/backend/gtsam_compat.h"
#include "hvio/backend/mono_alignment.h"
#include "hvio/backend/start_priors.h"
#include "hvio/backend/triangulation.h"
#include "hvio/core/errors.h"

namespace hvio::backend {

namespace {

// Seconds after a start or re-initialisation during which min_keyframe_interval_s is not applied.
constexpr double kSettleAfterStartS = 1.0;

bool finite(const gtsam::Vector& v) { return v.allFinite(); }

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(4);
  os << v;
  return os.str();
}

}  // namespace

struct VioEstimator::Impl {
  EstimatorOptions opt;
  ImuNoiseOptions imu_noise;
  RigGeometry rig;
  std::vector<gtsam::Cal3_S2::shared_ptr> K;
  // Body-to-camera extrinsics: camera i is T_b_c0 * T_c0_ci. T_b_c0 is the variable E(0) when
  // estimate_extrinsic is on (its latest estimate here), else the calibration; the rig's
  // internal T_c0_ci (the stereo baseline) stays as calibrated.
  gtsam::Pose3 T_b_c0;
  std::vector<gtsam::Pose3> T_c0_ci;
  std::vector<EstimatorEvent>* events = nullptr;
  int* reinit_count = nullptr;

  std::vector<ImuSample> imu;            // buffer since the last keyframe (plus one before)
  std::deque<PressureSample> pressure;   // recent depth readings
  std::unique_ptr<gtsam::IncrementalFixedLagSmoother> smoother;

  bool initialised = false;
  int kf = -1;                           // index of the latest keyframe
  TimeNs kf_t_ns = 0;
  TimeNs anchor_t_ns = 0;                // latest start or re-initialisation
  gtsam::NavState kf_state;              // latest estimate of keyframe kf
  gtsam::imuBias::ConstantBias kf_bias;
  double z_ref_w = 0.0;                  // surface height for the depth factor
  bool have_z_ref = false;
  bool in_visual_gap = false;

  // track_id -> landmark key index (a new index each time a track re-enters the graph)
  std::map<std::int64_t, std::uint64_t> landmark_of_track;
  std::map<std::uint64_t, std::int64_t> track_of_landmark;
  std::map<std::uint64_t, int> landmark_observations;
  std::uint64_t next_landmark = 0;
  // mono tracks waiting for parallax: track -> (keyframe index, measurement px, weight)
  struct PendingObs { int kf; gtsam::Point2 px; float w; };
  std::map<std::int64_t, std::vector<PendingObs>> pending;

  // A weak prior at the first triangulation (estimator.landmark_prior_sigma_m). It sits at the
  // triangulated world position, which in mono carries the scale of that moment, so mono keeps it
  // weak. With Cholesky, 5 m left the along-ray direction of low-parallax mono landmarks
  // IndeterminantLinearSystem failures (harbor_turbid: 2 re-inits in 20 s; 1 m: none); QR takes
  // 10 m without one.
  gtsam::SharedNoiseModel landmark_prior;
  std::map<int, TimeNs> kf_stamps;
  std::map<int, gtsam::Pose3> kf_poses;  // latest known estimate of every keyframe

  // Mono start-up alignment (mono_init_window_s): the frames of the window, the start it found
  // (used by the first frame of the replay), and the states of the replayed frames before the
  // one addFrame returns (takeDelayedStates).
  std::vector<FrameFeatures> init_window;
  std::optional<MonoAlignmentResult> aligned_start;
  bool replaying = false;
  std::vector<EstimatorState> delayed;

  Impl(const EstimatorOptions& o, const ImuNoiseOptions& n, const RigGeometry& r) : opt(o), imu_noise(n), rig(r) {
    if (rig.cameras.empty() || rig.cameras.size() > 2) {
      throw ConfigError("estimator: the rig needs 1 (mono) or 2 (stereo) cameras, got " +
                        std::to_string(rig.cameras.size()));
    }
    for (const auto& c : rig.cameras) K.emplace_back(new gtsam::Cal3_S2(c.fx, c.fy, 0.0, c.cx, c.cy));
    T_b_c0 = rig.cameras[0].T_b_c;
    for (const auto& c : rig.cameras) T_c0_ci.push_back(T_b_c0.between(c.T_b_c));
    landmark_prior = gtsam::noiseModel::Isotropic::Sigma(3, opt.landmark_prior_sigma_m);
    resetSmoother();
  }

  void event(TimeNs t, EventKind kind, const std::string& detail,
             double size = std::numeric_limits<double>::quiet_NaN()) {
    events->push_back({t, kind, detail, size});
  }

  void resetSmoother() {
    gtsam::ISAM2Params p;
    p.relinearizeThreshold = opt.relinearize_threshold;
    p.relinearizeSkip = std::max(1, opt.relinearize_skip);
    p.findUnusedFactorSlots = true;
    p.factorization = opt.factorization == Factorization::Qr ? gtsam::ISAM2Params::QR : gtsam::ISAM2Params::CHOLESKY;
    smoother = std::make_unique<gtsam::IncrementalFixedLagSmoother>(opt.lag_s, p);
    landmark_of_track.clear();
    track_of_landmark.clear();
    landmark_observations.clear();
    pending.clear();
  }

  bool stereo() const { return rig.cameras.size() == 2; }

  gtsam::Pose3 T_b_c(int cam) const { return T_b_c0.compose(T_c0_ci[cam]); }

  // One reprojection factor of camera `cam`: with the extrinsic fixed (GTSAM's projection
  // factor with body_P_sensor) or as the variable E(0).
  void addProjection(int cam, const gtsam::Point2& px, float weight, gtsam::Key pose_key, gtsam::Key point_key,
                     gtsam::NonlinearFactorGraph& graph) const {
    if (opt.estimate_extrinsic) {
      graph.emplace_shared<ExtrinsicProjectionFactor>(px, pixelNoise(weight), pose_key, E(0), point_key, K[cam],
                                                      T_c0_ci[cam]);
    } else {
      graph.emplace_shared<ProjectionFactor>(px, pixelNoise(weight), pose_key, point_key, K[cam], T_b_c(cam));
    }
  }

  gtsam::SharedNoiseModel pixelNoise(float weight) const {
    const double w = opt.weight_mode == WeightMode::Uniform ? 1.0 : std::max<double>(opt.min_weight, std::min<double>(1.0, weight));
    auto base = gtsam::noiseModel::Isotropic::Sigma(2, opt.pixel_sigma_px / std::sqrt(w));
    if (!opt.use_huber) return base;
    return gtsam::noiseModel::Robust::Create(gtsam::noiseModel::mEstimator::Huber::Create(opt.huber_k), base);
  }

  gtsam::Point2 pixelOf(int cam, const cv::Point2f& xn) const {
    const auto& c = rig.cameras[cam];
    return {c.fx * xn.x + c.cx, c.fy * xn.y + c.cy};
  }

  std::optional<double> depthAt(TimeNs t) const {
    if (pressure.empty()) return std::nullopt;
    const PressureSample* best = nullptr;
    for (const auto& p : pressure) {
      if (!best || std::llabs(p.t_ns - t) < std::llabs(best->t_ns - t)) best = &p;
    }
    if (std::llabs(best->t_ns - t) > 200000000LL || !std::isfinite(best->depth_m)) return std::nullopt;
    return best->depth_m;
  }

  // Gravity direction from the mean specific force over the first window (vehicle near rest
  // or moving slowly: an AUV's accelerations of a few cm/s^2 tilt it by under 0.3 deg).
  gtsam::Rot3 gravityAlignedAttitude(TimeNs t) const {
    gtsam::Vector3 f = gtsam::Vector3::Zero();
    int n = 0;
    const TimeNs window = secondsToNs(opt.init_imu_window_s);
    for (const auto& s : imu) {
      if (s.t_ns <= t && s.t_ns >= t - window) {
        f += s.accel_b_mps2;
        ++n;
      }
    }
    if (n == 0 || f.norm() < 1e-6) return gtsam::Rot3();
    const gtsam::Vector3 up_b = f.normalized();  // at rest the accelerometer measures +g up
    // Rotation taking up_b onto world z, with no yaw (the world's heading is the start's).
    const gtsam::Vector3 z_w(0, 0, 1);
    const gtsam::Vector3 axis = up_b.cross(z_w);
    const double s = axis.norm(), c = up_b.dot(z_w);
    if (s < 1e-9) return c > 0 ? gtsam::Rot3() : gtsam::Rot3::Rx(M_PI);
    return gtsam::Rot3::AxisAngle(gtsam::Unit3(axis / s).point3(), std::atan2(s, c));
  }

  // Inserts keyframe k at t with priors around `state` (first start and re-initialisation).
  // Roll and pitch get `tilt_sigma` (gravity makes them observable once the vehicle moves);
  // yaw and position are the gauge and get the tight `rot_sigma` / `pos_sigma`.
  void anchor(TimeNs t, const gtsam::NavState& state, const gtsam::imuBias::ConstantBias& bias,
              double pos_sigma, double rot_sigma, double tilt_sigma, gtsam::NonlinearFactorGraph& graph,
              gtsam::Values& values, gtsam::FixedLagSmoother::KeyTimestampMap& stamps) {
    ++kf;
    const double ts = nsToSeconds(t);
    values.insert(X(kf), state.pose());
    values.insert(V(kf), gtsam::Vector3(state.velocity()));
    values.insert(B(kf), bias);
    stamps[X(kf)] = stamps[V(kf)] = stamps[B(kf)] = ts;
    graph.addPrior(X(kf), state.pose(),
                   worldFramePosePrior(state.pose().rotation(),
                                       gtsam::Vector3(tilt_sigma * tilt_sigma, tilt_sigma * tilt_sigma, rot_sigma * rot_sigma),
                                       gtsam::Vector3::Constant(pos_sigma * pos_sigma)));
    graph.addPrior(V(kf), gtsam::Vector3(state.velocity()),
                   gtsam::noiseModel::Isotropic::Sigma(3, opt.init_velocity_sigma_mps));
    graph.addPrior(B(kf), bias, startBiasPrior(opt));
    if (opt.estimate_extrinsic) {
      // Around the latest estimate (the calibration at the start); a re-initialisation starts
      // a new smoother, so what was learnt before survives only as this mean.
      values.insert(E(0), T_b_c0);
      stamps[E(0)] = ts;
      gtsam::Vector6 sigmas;
      sigmas << gtsam::Vector3::Constant(opt.extrinsic_rotation_sigma_rad),
          gtsam::Vector3::Constant(opt.extrinsic_translation_sigma_m);
      graph.addPrior(E(0), T_b_c0, gtsam::noiseModel::Diagonal::Sigmas(sigmas));
    }
    kf_t_ns = t;
    anchor_t_ns = t;
    kf_stamps[kf] = t;
  }

  // Stereo triangulation from normalised coordinates of both cameras (midpoint of the two
  // rays in camera 0), checked against the configured depth range.
  std::optional<gtsam::Point3> triangulateStereo(const FeatureObs& o, const gtsam::Pose3& T_w_b) const {
    const gtsam::Pose3& T_c0_c1 = T_c0_ci[1];
    const gtsam::Vector3 d0(o.xn0.x, o.xn0.y, 1.0);
    const gtsam::Vector3 d1 = T_c0_c1.rotation().matrix() * gtsam::Vector3(o.xn1.x, o.xn1.y, 1.0);
    const gtsam::Vector3 b = T_c0_c1.translation();
    // Solve s*d0 - u*d1 = b in least squares.
    Eigen::Matrix<double, 3, 2> A;
    A << d0, -d1;
    const Eigen::Vector2d su = A.colPivHouseholderQr().solve(b);
    const double depth0 = su(0);
    if (!(depth0 > opt.min_depth_m && depth0 < opt.max_depth_m) || su(1) <= 0) return std::nullopt;
    const gtsam::Point3 p_c0 = 0.5 * (su(0) * d0 + (b + su(1) * d1));
    return T_w_b.compose(T_b_c0).transformFrom(p_c0);
  }

  double reprojectionErrorPx(int cam, const gtsam::Pose3& T_w_b, const gtsam::Point3& p_w,
                             const gtsam::Point2& measured) const {
    const gtsam::Point3 p_c = T_w_b.compose(T_b_c(cam)).transformTo(p_w);
    if (p_c.z() <= 1e-3) return 1e9;
    const auto& c = rig.cameras[cam];
    const gtsam::Point2 uv(c.fx * p_c.x() / p_c.z() + c.cx, c.fy * p_c.y() / p_c.z() + c.cy);
    return (uv - measured).norm();
  }

  // Multi-view triangulation of a left-camera track: the current view (last in `obs`, at the
  // predicted pose) and earlier keyframes at their linearisation points. Requires 1.5 deg of
  // parallax between the first and last rays, positive depth in the configured range and
  // every view within max_reprojection_px; otherwise the track waits for more views.
  std::optional<gtsam::Point3> triangulateViews(const std::vector<PendingObs>& obs, const gtsam::Pose3& T_w_b_pred,
                                                const gtsam::Values& lin) const {
    MonoCameraSet cams;
    gtsam::Point2Vector meas;
    for (const auto& q : obs) {
      const gtsam::Pose3 T = q.kf == kf ? T_w_b_pred : lin.at<gtsam::Pose3>(X(q.kf));
      cams.emplace_back(T.compose(T_b_c0), *K[0]);
      meas.push_back(q.px);
    }
    return triangulateTrack(cams, meas, opt.min_depth_m, opt.max_depth_m, opt.max_reprojection_px);
  }

  int addVisualFactors(const FrameFeatures& ff, const gtsam::Pose3& T_w_b_pred, gtsam::NonlinearFactorGraph& graph,
                       gtsam::Values& values, gtsam::FixedLagSmoother::KeyTimestampMap& stamps) {
    const double ts = nsToSeconds(ff.t_ns);
    const gtsam::Values& lin = smoother->getLinearizationPoint();
    int n = 0;
    for (const FeatureObs& o : ff.obs) {
      if (o.track_id < 0) continue;
      const gtsam::Point2 px0 = pixelOf(0, o.xn0);
      auto it = landmark_of_track.find(o.track_id);
      bool known = it != landmark_of_track.end() && (lin.exists(L(it->second)) || values.exists(L(it->second)));
      if (known) {
        const gtsam::Key key = L(it->second);
        const gtsam::Point3 p_w = values.exists(key) ? values.at<gtsam::Point3>(key) : lin.at<gtsam::Point3>(key);
        // Outliers against the IMU prediction (a moving animal, a wrong match, KLT slipping on
        // noise in weak texture) do not enter; Huber handles the rest. Over one keyframe interval
        // the prediction is good to a few millimetres, so max_reprojection_px is a safe gate
        // (measured: 4x looser gave tank_survey 0.40 % instead of 0.14 %).
        if (reprojectionErrorPx(0, T_w_b_pred, p_w, px0) > opt.max_reprojection_px) continue;
        addProjection(0, px0, o.weight, X(kf), key, graph);
        ++n;
        if (stereo() && o.has_right) {
          addProjection(1, pixelOf(1, o.xn1), o.weight, X(kf), key, graph);
          ++n;
        }
        stamps[key] = ts;
        ++landmark_observations[it->second];
        continue;
      }
      if (it != landmark_of_track.end()) {  // its landmark was marginalised: start afresh
        track_of_landmark.erase(it->second);
        landmark_of_track.erase(it);
      }
      // A new landmark: from the stereo pair where the right view matched, else (mono, or a
      // stereo track the right camera lost: dim water, low texture) from two or more keyframes
      // of the left camera once the rays have parallax. Earlier left views still in the window
      // join the landmark as factors.
      auto& obs = pending[o.track_id];
      obs.erase(std::remove_if(obs.begin(), obs.end(), [&](const PendingObs& q) {
                  return q.kf == kf || !lin.exists(X(q.kf));
                }), obs.end());
      std::optional<gtsam::Point3> p_w;
      const bool stereo_view = stereo() && o.has_right;
      if (stereo_view) {
        p_w = triangulateStereo(o, T_w_b_pred);
      }
      if (!p_w) {
        obs.push_back({kf, px0, o.weight});
        if (static_cast<int>(obs.size()) < std::max(2, opt.min_track_observations)) continue;
        p_w = triangulateViews(obs, T_w_b_pred, lin);
        if (!p_w) continue;
        obs.pop_back();  // the current view is added below with the others
      }
      const std::uint64_t id = next_landmark++;
      const gtsam::Key key = L(id);
      landmark_of_track[o.track_id] = id;
      track_of_landmark[id] = o.track_id;
      values.insert(key, *p_w);
      stamps[key] = ts;
      // A weak prior keeps a landmark its views barely constrain (nearly parallel rays, views
      // Huber has all but switched off) from making the system singular (see landmark_prior).
      graph.addPrior(key, *p_w, landmark_prior);
      addProjection(0, px0, o.weight, X(kf), key, graph);
      ++n;
      int n_views = 1;
      if (stereo_view) {
        addProjection(1, pixelOf(1, o.xn1), o.weight, X(kf), key, graph);
        ++n;
      }
      for (const auto& q : obs) {
        if (reprojectionErrorPx(0, lin.at<gtsam::Pose3>(X(q.kf)), *p_w, q.px) > opt.max_reprojection_px) continue;
        addProjection(0, q.px, q.w, X(q.kf), key, graph);
        ++n;
        ++n_views;
      }
      landmark_observations[id] = n_views;
      pending.erase(o.track_id);
    }
    // Tracks the front-end lost before they could be triangulated: forget them once their
    // last view has left the window (memory stays flat over long dives).
    for (auto it = pending.begin(); it != pending.end();) {
      if (it->second.empty() || (it->second.back().kf != kf && !lin.exists(X(it->second.back().kf)))) {
        it = pending.erase(it);
      } else {
        ++it;
      }
    }
    // Likewise the bookkeeping of landmarks the smoother has marginalised.
    if (kf % 16 == 0) {
      for (auto it = track_of_landmark.begin(); it != track_of_landmark.end();) {
        if (lin.exists(L(it->first)) || values.exists(L(it->first))) {
          ++it;
          continue;
        }
        auto t = landmark_of_track.find(it->second);
        if (t != landmark_of_track.end() && t->second == it->first) landmark_of_track.erase(t);
        landmark_observations.erase(it->first);
        it = track_of_landmark.erase(it);
      }
    }
    return n;
  }

  bool stateSane(const gtsam::NavState& s, const gtsam::imuBias::ConstantBias& b, std::string* why) const {
    if (!finite(s.pose().translation()) || !finite(s.velocity()) || !s.pose().rotation().matrix().allFinite() ||
        !finite(b.vector())) {
      *why = "non-finite state";
      return false;
    }
    if (s.velocity().norm() > opt.max_speed_mps) {
      *why = "speed " + fmt(s.velocity().norm()) + " m/s above max_speed_mps " + fmt(opt.max_speed_mps);
      return false;
    }
    if (b.accelerometer().norm() > 2.0 || b.gyroscope().norm() > 0.5) {
      *why = "IMU bias out of range (|b_a| " + fmt(b.accelerometer().norm()) + " m/s^2, |b_g| " +
             fmt(b.gyroscope().norm()) + " rad/s)";
      return false;
    }
    return true;
  }

  // The estimated mount may move by a few sigma of its prior, not by a different mount: more
  // than 10 deg or 0.2 m from the calibration is a divergence (re-initialised around the last
  // good estimate).
  ExtrinsicEstimate extrinsicAgainstCalibration(const gtsam::Pose3& T) const {
    ExtrinsicEstimate e{rig.cameras[0].T_b_c, T};
    const gtsam::Pose3 d = e.calibrated.between(T);
    e.rotation_change_deg = gtsam::Rot3::Logmap(d.rotation()).norm() * 180.0 / M_PI;
    e.translation_change_m = d.translation().norm();
    return e;
  }

  bool extrinsicSane(const gtsam::Pose3& T, std::string* why) const {
    const ExtrinsicEstimate e = extrinsicAgainstCalibration(T);
    if (!T.matrix().allFinite() || e.rotation_change_deg > 10.0 || e.translation_change_m > 0.2) {
      *why = "camera-IMU extrinsic moved " + fmt(e.rotation_change_deg) + " deg, " + fmt(e.translation_change_m) +
             " m from the calibration";
      return false;
    }
    return true;
  }

  void pruneImu(TimeNs keep_from) {
    // Keep the last sample at or before keep_from: it holds over the start of the next interval.
    auto it = std::upper_bound(imu.begin(), imu.end(), keep_from,
                               [](TimeNs t, const ImuSample& s) { return t < s.t_ns; });
    if (it != imu.begin()) --it;
    imu.erase(imu.begin(), it);
    // Depth is looked up within 0.2 s of a keyframe; a second of it is plenty.
    while (!pressure.empty() && pressure.front().t_ns < keep_from - secondsToNs(1.0)) pressure.pop_front();
  }

  // Re-initialises from `state` (the last good one, or a prediction) at time t.
  void reinitialise(TimeNs t, const gtsam::NavState& state, const gtsam::imuBias::ConstantBias& bias,
                    const std::string& why, double pos_sigma) {
    event(t, EventKind::kReinit, why);
    ++*reinit_count;
    resetSmoother();
    gtsam::NonlinearFactorGraph graph;
    gtsam::Values values;
    gtsam::FixedLagSmoother::KeyTimestampMap stamps;
    anchor(t, state, bias, pos_sigma, 0.01, 0.02, graph, values, stamps);
    smoother->update(graph, values, stamps);
    kf_state = state;
    kf_bias = bias;
    kf_poses[kf] = state.pose();
  }

  bool wantsKeyframe(TimeNs t_ns, bool frontend_keyframe) const {
    if (!initialised) return true;
    const double since_kf_s = nsToSeconds(t_ns - kf_t_ns);
    if (since_kf_s >= opt.keyframe_interval_s - 1e-6) return true;
    // Right after a (re-)start the velocity is only a prior: every front-end keyframe goes into
    // the graph for a second so it is observed at once (frames skipped meanwhile are
    // IMU-predicted from that prior: 4 cm off in 0.15 s on the demo's survey start).
    const bool settling = nsToSeconds(t_ns - anchor_t_ns) < kSettleAfterStartS;
    const double min_interval_s = settling ? 0.0 : opt.min_keyframe_interval_s;
    return frontend_keyframe && since_kf_s >= min_interval_s - 1e-6;
  }

  // The latest frame taken: the keyframe, or the last one the mono start-up window holds.
  std::optional<TimeNs> lastTakenFrameNs() const {
    if (initialised) return kf_t_ns;
    if (!init_window.empty()) return init_window.back().t_ns;
    return std::nullopt;
  }

  // Mono start: keeps frames until the window is full, then aligns and runs them all through
  // process() from the window's first frame (its start, if the alignment failed, is the prior one).
  EstimatorState bufferForAlignment(const FrameFeatures& ff) {
    EstimatorState waiting;
    waiting.t_ns = ff.t_ns;
    init_window.push_back(ff);
    if (nsToSeconds(ff.t_ns - init_window.front().t_ns) < opt.mono_init_window_s - 1e-6) return waiting;
    return alignAndReplay();
  }

  // Aligns on the buffered window and runs its frames through process(); returns the last one's
  // state, the others go to `delayed`. Also at the end of a sequence shorter than the window.
  EstimatorState alignAndReplay() {
    MonoAlignmentInputs in;
    in.frames = &init_window;
    in.imu = &imu;
    in.depth_at = [this](TimeNs t) { return depthAt(t); };
    in.pixel_noise = [this](float w) { return pixelNoise(w); };
    in.R_w_b0 = gravityAlignedAttitude(init_window.front().t_ns);
    MonoAlignmentResult a = alignMonoStart(in, opt, imu_noise, rig);
    std::string why;
    if (a.ok && !stateSane(a.state0, a.bias, &why)) {
      a.ok = false;
      a.detail = why + " (" + a.detail + ")";
    }
    event(init_window.front().t_ns, a.ok ? EventKind::kMonoAlignment : EventKind::kMonoAlignmentFailed,
          a.ok ? a.detail : a.detail + "; starting from the priors (v = 0)");
    if (a.ok) aligned_start = a;
    std::vector<FrameFeatures> frames;
    frames.swap(init_window);
    replaying = true;
    EstimatorState last;
    for (size_t i = 0; i < frames.size(); ++i) {
      EstimatorState s = process(frames[i]);
      if (i + 1 < frames.size()) {
        delayed.push_back(s);
      } else {
        last = s;
      }
    }
    replaying = false;
    return last;
  }

  EstimatorState process(const FrameFeatures& ff) {
    EstimatorState out;
    out.t_ns = ff.t_ns;
    const bool enough = static_cast<int>(ff.obs.size()) >= opt.min_features;
    if (!initialised) {
      if (imu.empty() || imu.front().t_ns > ff.t_ns - secondsToNs(opt.init_imu_window_s) / 2) {
        return out;  // not enough IMU history yet to find gravity
      }
      if (!stereo() && opt.mono_init_window_s > 0 && !replaying) return bufferForAlignment(ff);
      gtsam::NonlinearFactorGraph graph;
      gtsam::Values values;
      gtsam::FixedLagSmoother::KeyTimestampMap stamps;
      gtsam::NavState s0(gravityAlignedAttitude(ff.t_ns), gtsam::Point3(0, 0, 0), gtsam::Vector3::Zero());
      gtsam::imuBias::ConstantBias b0;
      if (aligned_start) {  // the replay's first frame, where the fit's state holds
        // The alignment's attitude, velocity and biases with the configured priors around them, not
        // the fit's own confidence: the replayed frames bring that evidence a second time, and a
        // 4-s window's speed is good to about 8 % rms on harbor_turbid (with the fit's marginal as
        // the prior, seed 2's 20-s run went from 1.6 % to 17 %).
        s0 = gtsam::NavState(aligned_start->state0.pose().rotation(), gtsam::Point3(0, 0, 0), aligned_start->state0.velocity());
        b0 = aligned_start->bias;
      }
      aligned_start.reset();
      // Tilt from the accelerometer is off by the vehicle's acceleration over the window
      // (about 1 deg per 0.17 m/s^2): 3 deg of slack, refined by the smoother.
      anchor(ff.t_ns, s0, b0, 1e-4, 1e-4, 0.05, graph, values, stamps);
      if (auto d = depthAt(ff.t_ns); d && opt.use_depth) {
        z_ref_w = s0.pose().transformFrom(rig.pressure_lever_arm_b).z() + *d;
        have_z_ref = true;
      }
      out.n_visual_factors = addVisualFactors(ff, s0.pose(), graph, values, stamps);
      try {
        smoother->update(graph, values, stamps);
      } catch (const std::exception& e) {
        event(ff.t_ns, EventKind::kDivergence, std::string("initialisation failed: ") + e.what());
        resetSmoother();
        kf = -1;
        return out;
      }
      initialised = true;
      kf_state = s0;
      kf_bias = b0;
      kf_poses[kf] = s0.pose();
      pruneImu(ff.t_ns);
      out.T_w_b = s0.pose();
      out.v_w = s0.velocity();
      out.bias = b0;
      out.initialised = out.is_keyframe = true;
      return out;
    }

    // IMU pre-integration from the last keyframe to this frame.
    std::optional<PreintegrationResult> pim;
    try {
      pim = preintegrate(imu, kf_t_ns, ff.t_ns, imu_noise, kf_bias, secondsToNs(opt.max_imu_gap_s));
    } catch (const InputError& e) {
      // An IMU gap: nothing to integrate across. Continue from a constant-velocity guess with
      // a loose position prior and say so.
      const double dt = nsToSeconds(ff.t_ns - kf_t_ns);
      event(ff.t_ns, EventKind::kImuGap, e.what());
      const gtsam::NavState guess(kf_state.pose().rotation(), kf_state.pose().translation() + kf_state.velocity() * dt,
                                  kf_state.velocity());
      reinitialise(ff.t_ns, guess, kf_bias, "IMU gap of " + fmt(dt) + " s", 0.1 + opt.init_velocity_sigma_mps * dt);
      pruneImu(ff.t_ns);
      out.T_w_b = guess.pose();
      out.v_w = guess.velocity();
      out.initialised = out.is_keyframe = true;
      return out;
    }
    const gtsam::NavState predicted = pim->pim.predict(kf_state, kf_bias);

    if (!enough && !in_visual_gap) {
      event(ff.t_ns, EventKind::kVisualGap, "only " + std::to_string(ff.obs.size()) + " features (min_features " +
                                       std::to_string(opt.min_features) + "): IMU-only");
      in_visual_gap = true;
    } else if (enough && in_visual_gap) {
      event(ff.t_ns, EventKind::kVisualRecovered, std::to_string(ff.obs.size()) + " features");
      in_visual_gap = false;
    }
    if (!wantsKeyframe(ff.t_ns, ff.is_keyframe && enough)) {
      out.T_w_b = predicted.pose();
      out.v_w = predicted.velocity();
      out.bias = kf_bias;
      out.initialised = true;
      return out;
    }

    gtsam::NonlinearFactorGraph graph;
    gtsam::Values values;
    gtsam::FixedLagSmoother::KeyTimestampMap stamps;
    const int prev = kf;
    ++kf;
    const double ts = nsToSeconds(ff.t_ns);
    values.insert(X(kf), predicted.pose());
    values.insert(V(kf), gtsam::Vector3(predicted.velocity()));
    values.insert(B(kf), kf_bias);
    stamps[X(kf)] = stamps[V(kf)] = stamps[B(kf)] = ts;
    if (opt.estimate_extrinsic) stamps[E(0)] = ts;  // never marginalised: it is seen by every keyframe
    graph.emplace_shared<gtsam::CombinedImuFactor>(X(prev), V(prev), X(kf), V(kf), B(prev), B(kf), pim->pim);
    if (auto d = depthAt(ff.t_ns); d && opt.use_depth) {
      if (!have_z_ref) {
        z_ref_w = predicted.pose().transformFrom(rig.pressure_lever_arm_b).z() + *d;
        have_z_ref = true;
      }
      graph.emplace_shared<DepthFactor>(X(kf), *d, z_ref_w, rig.pressure_lever_arm_b,
                                        gtsam::noiseModel::Isotropic::Sigma(1, opt.depth_sigma_m));
    }
    if (enough) out.n_visual_factors = addVisualFactors(ff, predicted.pose(), graph, values, stamps);
    kf_stamps[kf] = ff.t_ns;

    std::string why;
    gtsam::NavState est;
    gtsam::imuBias::ConstantBias bias;
    bool ok = true;
    try {
      smoother->update(graph, values, stamps);
      for (int i = 1; i < opt.solver_iterations; ++i) smoother->update();
      est = gtsam::NavState(smoother->calculateEstimate<gtsam::Pose3>(X(kf)),
                            smoother->calculateEstimate<gtsam::Vector3>(V(kf)));
      bias = smoother->calculateEstimate<gtsam::imuBias::ConstantBias>(B(kf));
      ok = stateSane(est, bias, &why);
      if (ok && opt.estimate_extrinsic) {
        const gtsam::Pose3 T = smoother->calculateEstimate<gtsam::Pose3>(E(0));
        ok = extrinsicSane(T, &why);
        if (ok) T_b_c0 = T;
      }
    } catch (const std::exception& e) {
      ok = false;
      why = std::string("solver: ") + e.what();
      std::replace(why.begin(), why.end(), '\n', ' ');
      why = why.substr(0, 160);
    }
    if (!ok) {
      event(ff.t_ns, EventKind::kDivergence, why);
      kf_t_ns = ff.t_ns;
      // The IMU prediction from the last good keyframe is the best continuation we have.
      reinitialise(ff.t_ns, predicted, kf_bias, why, 0.05);
      pruneImu(ff.t_ns);
      out.T_w_b = predicted.pose();
      out.v_w = predicted.velocity();
      out.initialised = out.is_keyframe = true;
      return out;
    }
    kf_t_ns = ff.t_ns;
    kf_state = est;
    kf_bias = bias;
    // Refresh the stored estimates of the keyframes still in the window.
    const gtsam::Values& lin = smoother->getLinearizationPoint();
    for (auto it = kf_poses.lower_bound(std::max(0, kf - 64)); it != kf_poses.end(); ++it) {
      if (lin.exists(X(it->first))) it->second = smoother->calculateEstimate<gtsam::Pose3>(X(it->first));
    }
    kf_poses[kf] = est.pose();
    pruneImu(ff.t_ns);
    out.T_w_b = est.pose();
    out.v_w = est.velocity();
    out.bias = bias;
    out.is_keyframe = true;
    out.initialised = true;
    return out;
  }
};

VioEstimator::VioEstimator(const EstimatorOptions& options, const ImuNoiseOptions& imu, const RigGeometry& rig)
    : impl_(std::make_unique<Impl>(options, imu, rig)) {
  impl_->events = &events_;
  impl_->reinit_count = &reinit_count_;
}

VioEstimator::~VioEstimator() = default;

void VioEstimator::addImu(const ImuSample& s) {
  if (!s.gyro_b_radps.allFinite() || !s.accel_b_mps2.allFinite()) {
    impl_->event(s.t_ns, EventKind::kNanMeasurement, "IMU sample at " + std::to_string(s.t_ns) + " ns is not finite; dropped");
    return;
  }
  if (!impl_->imu.empty() && s.t_ns <= impl_->imu.back().t_ns) {
    impl_->event(s.t_ns, EventKind::kTimeJump, "IMU stamp " + std::to_string(s.t_ns) + " ns is not after " +
                                          std::to_string(impl_->imu.back().t_ns) + " ns; dropped");
    return;
  }
  impl_->imu.push_back(s);
}

void VioEstimator::addPressure(const PressureSample& s) {
  if (!std::isfinite(s.depth_m)) return;
  impl_->pressure.push_back(s);
}

EstimatorState VioEstimator::addFrame(const FrameFeatures& ff) {
  const std::optional<TimeNs> last_t = impl_->lastTakenFrameNs();
  if (last_t && ff.t_ns <= *last_t) {
    impl_->event(ff.t_ns, EventKind::kTimeJump, "frame stamp " + std::to_string(ff.t_ns) + " ns is not after the last frame taken at " +
                                           std::to_string(*last_t) + " ns; frame skipped");
    EstimatorState s;
    s.t_ns = ff.t_ns;
    return s;
  }
  return impl_->process(ff);
}

std::optional<ExtrinsicEstimate> VioEstimator::extrinsicEstimate() const {
  if (!impl_->opt.estimate_extrinsic) return std::nullopt;
  return impl_->extrinsicAgainstCalibration(impl_->T_b_c0);
}

void VioEstimator::finish() {
  if (impl_->init_window.empty()) return;
  impl_->delayed.push_back(impl_->alignAndReplay());
}

std::vector<EstimatorState> VioEstimator::takeDelayedStates() {
  std::vector<EstimatorState> out;
  out.swap(impl_->delayed);
  return out;
}

bool VioEstimator::wantsKeyframe(TimeNs t_ns, bool frontend_keyframe) const {
  return impl_->wantsKeyframe(t_ns, frontend_keyframe);
}

std::vector<std::pair<TimeNs, gtsam::Pose3>> VioEstimator::keyframePoses() const {
  std::vector<std::pair<TimeNs, gtsam::Pose3>> out;
  for (const auto& [k, pose] : impl_->kf_poses) out.emplace_back(impl_->kf_stamps.at(k), pose);
  return out;
}

std::vector<LandmarkEstimate> VioEstimator::landmarks() const {
  std::vector<LandmarkEstimate> out;
  const gtsam::Values est = impl_->smoother->calculateEstimate();
  for (const auto& [id, track] : impl_->track_of_landmark) {
    if (!est.exists(L(id))) continue;
    out.push_back({track, est.at<gtsam::Point3>(L(id)), impl_->landmark_observations[id]});
  }
  return out;
}

}  // namespace hvio::backend
