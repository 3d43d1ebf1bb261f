#include "hvio/backend/vio_estimator.h"
#include "hvio/core/format.h"

#include <gtsam/geometry/Cal3_S2.h>
#include <gtsam/inference/Symbol.h>
#include <gtsam/linear/JacobianFactor.h>
#include <gtsam/nonlinear/NonlinearFactorGraph.h>
#include <gtsam/slam/BetweenFactor.h>
#include <gtsam/slam/PriorFactor.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "hvio/backend/depth_factor.h"
#include "hvio/backend/extrinsic_projection_factor.h"
#include "hvio/backend/gtsam_compat.h"
#include "hvio/backend/inverse_depth_factor.h"
#include "hvio/backend/landmark_book.h"
#include "hvio/backend/local_map.h"
#include "hvio/backend/mono_alignment.h"
#include "hvio/backend/start_priors.h"
#include "hvio/backend/triangulation.h"
#include "hvio/core/errors.h"

namespace hvio::backend {

namespace {

// Seconds after a start or re-initialisation during which min_keyframe_interval_s is not applied.
constexpr double kSettleAfterStartS = 1.0;
// A depth reading belongs to a keyframe within this much time (the sensor runs at ~15 Hz; further
// off, the heave in between makes it another pose's depth).
constexpr TimeNs kDepthMatchWindowNs = 200000000LL;
// Depth readings kept behind the latest keyframe: plenty for the match window above.
constexpr double kPressureHistoryS = 1.0;
// The bookkeeping of marginalised landmarks is swept every this many keyframes (a sweep walks
// every booked landmark; the smoother drops a few per keyframe).
constexpr int kLandmarkSweepEveryKeyframes = 16;
// After each update the stored poses of this many newest keyframes are refreshed from the
// smoother: a window's worth at the usual spacings; older ones have left it or barely move.
constexpr int kRefreshedKeyframes = 64;
// A re-initialisation carries yaw and tilt from the state it restarts from, good to about a degree.
constexpr double kRestartYawSigmaRad = 0.01;
constexpr double kRestartTiltSigmaRad = 0.02;
// Position prior of a restart: the IMU prediction from the last sane keyframe is good to a few cm;
// across an IMU gap, this plus init_velocity_sigma_mps per second bridged.
constexpr double kDivergenceRestartPosSigmaM = 0.05;
constexpr double kGapRestartPosSigmaM = 0.1;
// A constant-velocity guess bridges an IMU gap for at most this long, then the position is held:
// a vehicle keeps its speed for a few seconds, but over a clock jump of an hour the guess would be
// kilometres off.
constexpr double kMaxBridgeS = 3.0;
// Random walk of the surface height (depth zero) between keyframes, m/sqrt(s): 1e-4 allows 6 mm an
// hour (a pressure sensor's drift, or 0.6 hPa of weather) and 0.2 mm over a 3-s window, so the
// readings average the sensor noise out of the reference; 1e-3 let the stereo scenes' vertical
// wander (docs/estimator.md).
constexpr double kSurfaceRandomWalkMPerSqrtS = 1e-4;
// The estimated mount may move by a few sigma of its prior, not become a different mount.
constexpr double kMaxExtrinsicRotationDeg = 10.0;
constexpr double kMaxExtrinsicTranslationM = 0.2;
// Points closer than this in front of a camera are taken as behind it (their pixel is meaningless).
constexpr double kMinPointDepthM = 1e-3;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Map reuse: a landmark seen in fewer keyframes than this when it leaves is not kept (its
// position is one stereo triangulation, as good as a new one).
constexpr int kMinViewsToMap = 3;
// Map reuse: a stereo feature's own triangulation must lie within this fraction of its depth
// (plus 3 sigma of the map's covariance) of the map landmark it matched.
constexpr double kMapStereoGateFractionOfDepth = 0.05;
// Map reuse: floor of a stored covariance's variance, m^2 ((1 mm)^2), so no prior is exact.
constexpr double kMapMinVarianceM2 = 1e-6;

using gtsam::symbol_shorthand::I;  // I(j): inverse depth of mono landmark j (mono_landmarks: inverse_depth)
using gtsam::symbol_shorthand::Z;  // Z(k): the surface height (world z of depth zero) at keyframe k

// One smoother update: new factors, initial values and timestamps of the new variables.
struct GraphUpdate {
  gtsam::NonlinearFactorGraph graph;
  gtsam::Values values;
  gtsam::FixedLagSmoother::KeyTimestampMap stamps;
};

}  // namespace

struct VioEstimator::Impl {
  EstimatorOptions opt;
  ImuNoiseOptions imu_noise;
  RigGeometry rig;
  PlausibilityBounds bounds;
  std::vector<gtsam::Cal3_S2::shared_ptr> K;
  // Body-to-camera extrinsics: camera i is T_b_c0 * T_c0_ci. T_b_c0 is the variable E(0) when
  // estimate_extrinsic is on (its latest estimate here), else the calibration; the rig's
  // internal T_c0_ci (the stereo baseline) stays as calibrated.
  gtsam::Pose3 T_b_c0;
  std::vector<gtsam::Pose3> T_c0_ci;
  std::vector<EstimatorEvent>* events = nullptr;
  int* reinit_count = nullptr;

  std::vector<ImuSample> imu;           // buffer since the last keyframe (plus one before)
  std::deque<PressureSample> pressure;  // recent depth readings
  std::unique_ptr<gtsam::IncrementalFixedLagSmoother> smoother;

  bool initialised = false;
  int kf = -1;  // index of the latest keyframe
  TimeNs kf_t_ns = 0;
  TimeNs anchor_t_ns = 0;    // latest start or re-initialisation
  gtsam::NavState kf_state;  // latest estimate of keyframe kf
  gtsam::imuBias::ConstantBias kf_bias;
  // The latest keyframe that passed every check (restarts after a divergence fall back to it),
  // and how many divergences came since.
  gtsam::NavState sane_state;
  gtsam::imuBias::ConstantBias sane_bias;
  TimeNs sane_t_ns = 0;
  int divergences_in_a_row = 0;

  // Surface height: its latest estimate (kept across restarts) and the keyframe whose Z key holds
  // it in the current smoother (-1: none yet).
  std::optional<double> z_surface_w;
  int surface_kf = -1;
  TimeNs surface_t_ns = 0;

  // Gaps and bursts, each reported once: the IMU's last sample before a gap still open, the start
  // of a visual gap, the event of the current burst of refused IMU samples.
  std::optional<TimeNs> imu_gap_from_ns;
  std::optional<TimeNs> visual_gap_from_ns;
  std::optional<size_t> bad_imu_event;
  TimeNs last_frame_t_ns = 0;
  std::optional<TimeNs> first_start_try_ns;  // the first frame a stereo start could have used

  LandmarkBook book;
  // A weak prior at the first triangulation (estimator.landmark_prior_sigma_m): it sits at the
  // triangulated world position, which in mono carries the scale of that moment, so mono keeps it
  // weak (docs/estimator.md: what Cholesky and QR take).
  gtsam::SharedNoiseModel landmark_prior;
  std::map<int, TimeNs> kf_stamps;
  std::map<int, gtsam::Pose3> kf_poses;  // latest known estimate of every keyframe

  // Map reuse (estimator.map_reuse): landmarks that left the window; the descriptors of the
  // smoother's landmarks that have one; the map entries of the re-found ones; counts.
  LocalMap local_map;
  std::map<std::uint64_t, FeatureDescriptor> landmark_descriptor;
  std::map<std::uint64_t, std::uint64_t> map_entry_of_landmark;
  MapReuseStats map_stats;

  // Mono start-up alignment (mono_init_window_s): the frames of the window, the start it found
  // (used by the first frame of the replay), and the states of the replayed frames before the
  // one addFrame returns (takeDelayedStates).
  std::vector<FrameFeatures> init_window;
  std::optional<MonoAlignmentResult> aligned_start;
  bool replaying = false;
  std::vector<EstimatorState> delayed;

  Impl(const EstimatorOptions& o, const ImuNoiseOptions& n, const RigGeometry& r, const PlausibilityBounds& b)
      : opt(o), imu_noise(n), rig(r), bounds(b), local_map(o.map_capacity) {
    if (rig.cameras.empty() || rig.cameras.size() > 2) {
      throw ConfigError("estimator: the rig needs 1 (mono) or 2 (stereo) cameras, got " +
                        std::to_string(rig.cameras.size()));
    }
    for (const auto& c : rig.cameras) K.emplace_back(new gtsam::Cal3_S2(c.fx, c.fy, 0.0, c.cx, c.cy));
    T_b_c0 = rig.cameras[0].T_b_c;
    for (const auto& c : rig.cameras) T_c0_ci.push_back(T_b_c0.between(c.T_b_c));
    if (inverseDepth() && opt.estimate_extrinsic) {
      throw ConfigError(
          "estimator.mono_landmarks: inverse_depth takes the calibrated extrinsic; set estimate_extrinsic: false or "
          "mono_landmarks: point");
    }
    landmark_prior = gtsam::noiseModel::Isotropic::Sigma(3, opt.landmark_prior_sigma_m);
    resetSmoother();
  }

  void event(TimeNs t, EventKind kind, const std::string& detail, double size = kNaN) {
    events->push_back({t, kind, detail, size});
  }

  void resetSmoother() {
    gtsam::ISAM2Params p;
    p.relinearizeThreshold = opt.relinearize_threshold;
    p.relinearizeSkip = std::max(1, opt.relinearize_skip);
    p.findUnusedFactorSlots = true;
    p.factorization = opt.factorization == Factorization::Qr ? gtsam::ISAM2Params::QR : gtsam::ISAM2Params::CHOLESKY;
    smoother = std::make_unique<gtsam::IncrementalFixedLagSmoother>(opt.lag_s, p);
    book.clear();
    surface_kf = -1;
    local_map.releaseAll();
    landmark_descriptor.clear();
    map_entry_of_landmark.clear();
  }

  bool stereo() const { return rig.cameras.size() == 2; }
  // Mono landmarks as inverse depths in their anchor keyframe (stereo ones are always points).
  bool inverseDepth() const { return !stereo() && opt.mono_landmarks == MonoLandmarks::InverseDepth; }
  gtsam::Key landmarkKey(std::uint64_t id) const { return inverseDepth() ? I(id) : L(id); }
  // Map reuse works on point landmarks (an inverse depth has no world position of its own).
  bool mapReuse() const { return opt.map_reuse && !inverseDepth(); }

  gtsam::Pose3 T_b_c(int cam) const { return T_b_c0.compose(T_c0_ci[cam]); }

  // ------------------------------------------------------------------ measurements in

  void addImu(const ImuSample& s) {
    std::string why;
    if (!imuSampleSane(s, imu_noise, &why)) {
      refuseImu(s, why);
      return;
    }
    bad_imu_event.reset();
    if (!imu.empty() && s.t_ns <= imu.back().t_ns) {
      event(s.t_ns, EventKind::kTimeJump,
            "IMU stamp " + std::to_string(s.t_ns) + " ns is not after " + std::to_string(imu.back().t_ns) +
                " ns; dropped",
            nsToSeconds(imu.back().t_ns - s.t_ns));
      return;
    }
    imu.push_back(s);
  }

  // A non-finite or physically impossible sample: dropped, one event per burst of them.
  void refuseImu(const ImuSample& s, const std::string& why) {
    const EventKind kind = s.accel_b_mps2.allFinite() && s.gyro_b_radps.allFinite() ? EventKind::kImuOutOfRange
                                                                                    : EventKind::kNanMeasurement;
    if (bad_imu_event && (*events)[*bad_imu_event].kind == kind) {
      EstimatorEvent& e = (*events)[*bad_imu_event];
      e.size += 1;
      const std::string head = e.detail.substr(0, e.detail.find(';'));
      e.detail = head + "; " + significant(e.size, 4) + " samples in a row dropped, the last at " +
                 std::to_string(s.t_ns) + " ns";
      return;
    }
    event(s.t_ns, kind, "IMU sample at " + std::to_string(s.t_ns) + " ns is " + why + "; dropped", 1.0);
    bad_imu_event = events->size() - 1;
  }

  std::optional<double> depthAt(TimeNs t) const {
    if (pressure.empty()) return std::nullopt;
    const PressureSample* best = nullptr;
    for (const auto& p : pressure) {
      if (!best || std::llabs(p.t_ns - t) < std::llabs(best->t_ns - t)) best = &p;
    }
    if (std::llabs(best->t_ns - t) > kDepthMatchWindowNs || !std::isfinite(best->depth_m)) return std::nullopt;
    return best->depth_m;
  }

  void pruneImu(TimeNs keep_from) {
    // Keep the last sample at or before keep_from: it holds over the start of the next interval.
    auto it =
        std::upper_bound(imu.begin(), imu.end(), keep_from, [](TimeNs t, const ImuSample& s) { return t < s.t_ns; });
    if (it != imu.begin()) --it;
    imu.erase(imu.begin(), it);
    while (!pressure.empty() && pressure.front().t_ns < keep_from - secondsToNs(kPressureHistoryS)) {
      pressure.pop_front();
    }
  }

  // ------------------------------------------------------------------ factors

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

  double clampedWeight(float weight) const {
    return opt.weight_mode == WeightMode::Uniform ? 1.0
                                                  : std::max<double>(opt.min_weight, std::min<double>(1.0, weight));
  }

  gtsam::SharedNoiseModel pixelNoise(float weight) const {
    auto base = gtsam::noiseModel::Isotropic::Sigma(2, opt.pixel_sigma_px / std::sqrt(clampedWeight(weight)));
    if (!opt.use_huber) return base;
    return gtsam::noiseModel::Robust::Create(gtsam::noiseModel::mEstimator::Huber::Create(opt.huber_k), base);
  }

  gtsam::Point2 pixelOf(int cam, const cv::Point2f& xn) const {
    const auto& c = rig.cameras[cam];
    return {c.fx * xn.x + c.cx, c.fy * xn.y + c.cy};
  }

  // The depth factor of keyframe kf (at the pose guess T_w_b) and its surface variable Z(kf): a
  // random walk from the previous one in the smoother, or, the first in this smoother, a prior at
  // the surface carried from before (a restart) or at the one this reading puts it (a start: the
  // reading is the prior, so it gets no factor besides).
  void addDepth(TimeNs t, const gtsam::Pose3& T_w_b, GraphUpdate& g) {
    const std::optional<double> d = opt.use_depth ? depthAt(t) : std::nullopt;
    if (!d) return;
    const gtsam::Key z = Z(kf);
    const double dt = nsToSeconds(t - surface_t_ns);
    const double walk_var = kSurfaceRandomWalkMPerSqrtS * kSurfaceRandomWalkMPerSqrtS * std::max(dt, 1e-3);
    const bool linked = surface_kf >= 0 && smoother->getLinearizationPoint().exists(Z(surface_kf));
    bool factor = true;
    if (linked) {
      g.graph.emplace_shared<gtsam::BetweenFactor<double>>(Z(surface_kf), z, 0.0,
                                                           gtsam::noiseModel::Isotropic::Variance(1, walk_var));
    } else {
      factor = z_surface_w.has_value();
      if (!z_surface_w) z_surface_w = T_w_b.transformFrom(rig.pressure_lever_arm_b).z() + *d;
      const double var = opt.depth_sigma_m * opt.depth_sigma_m + (factor ? walk_var : 0.0);
      g.graph.addPrior(z, *z_surface_w, gtsam::noiseModel::Isotropic::Variance(1, var));
    }
    g.values.insert(z, *z_surface_w);
    g.stamps[z] = nsToSeconds(t);
    if (factor) {
      g.graph.emplace_shared<DepthFactor>(X(kf), z, *d, rig.pressure_lever_arm_b,
                                          gtsam::noiseModel::Isotropic::Sigma(1, opt.depth_sigma_m));
    }
    surface_kf = kf;
    surface_t_ns = t;
  }

  // Inserts keyframe k at t with priors around `state` (first start and re-initialisation).
  // Roll and pitch get `tilt_sigma` (gravity makes them observable once the vehicle moves);
  // yaw and position are the gauge and get the tight `rot_sigma` / `pos_sigma`. Velocity and
  // biases get the start's priors (init_*), whatever the state they restart from.
  void anchor(TimeNs t, const gtsam::NavState& state, const gtsam::imuBias::ConstantBias& bias, double pos_sigma,
              double rot_sigma, double tilt_sigma, GraphUpdate& g) {
    ++kf;
    const double ts = nsToSeconds(t);
    g.values.insert(X(kf), state.pose());
    g.values.insert(V(kf), gtsam::Vector3(state.velocity()));
    g.values.insert(B(kf), bias);
    g.stamps[X(kf)] = g.stamps[V(kf)] = g.stamps[B(kf)] = ts;
    g.graph.addPrior(
        X(kf), state.pose(),
        worldFramePosePrior(state.pose().rotation(),
                            gtsam::Vector3(tilt_sigma * tilt_sigma, tilt_sigma * tilt_sigma, rot_sigma * rot_sigma),
                            gtsam::Vector3::Constant(pos_sigma * pos_sigma)));
    g.graph.addPrior(V(kf), gtsam::Vector3(state.velocity()),
                     gtsam::noiseModel::Isotropic::Sigma(3, opt.init_velocity_sigma_mps));
    g.graph.addPrior(B(kf), bias, startBiasPrior(opt));
    if (opt.estimate_extrinsic) {
      // Around the latest estimate (the calibration at the start); a re-initialisation starts
      // a new smoother, so what was learnt before survives only as this mean.
      g.values.insert(E(0), T_b_c0);
      g.stamps[E(0)] = ts;
      gtsam::Vector6 sigmas;
      sigmas << gtsam::Vector3::Constant(opt.extrinsic_rotation_sigma_rad),
          gtsam::Vector3::Constant(opt.extrinsic_translation_sigma_m);
      g.graph.addPrior(E(0), T_b_c0, gtsam::noiseModel::Diagonal::Sigmas(sigmas));
    }
    addDepth(t, state.pose(), g);
    kf_t_ns = t;
    anchor_t_ns = t;
    kf_stamps[kf] = t;
  }

  // ------------------------------------------------------------------ landmarks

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

  // Camera `cam`'s (undistorted, pinhole) pixel of a point in its frame, in front of it.
  gtsam::Point2 pinholePx(int cam, const gtsam::Point3& p_c) const {
    const auto& c = rig.cameras[cam];
    return {c.fx * p_c.x() / p_c.z() + c.cx, c.fy * p_c.y() / p_c.z() + c.cy};
  }

  double reprojectionErrorPx(int cam, const gtsam::Pose3& T_w_b, const gtsam::Point3& p_w,
                             const gtsam::Point2& measured) const {
    const gtsam::Point3 p_c = T_w_b.compose(T_b_c(cam)).transformTo(p_w);
    if (p_c.z() <= kMinPointDepthM) return std::numeric_limits<double>::infinity();
    return (pinholePx(cam, p_c) - measured).norm();
  }

  // Multi-view triangulation of a left-camera track: the current view (last in `views`, at the
  // predicted pose) and earlier keyframes at their linearisation points. Requires 1.5 deg of
  // parallax between the first and last rays, positive depth in the configured range and
  // every view within max_reprojection_px; otherwise the track waits for more views.
  std::optional<gtsam::Point3> triangulateViews(const std::vector<LandmarkBook::PendingView>& views,
                                                const gtsam::Pose3& T_w_b_pred, const gtsam::Values& lin) const {
    MonoCameraSet cams;
    gtsam::Point2Vector meas;
    for (const auto& q : views) {
      const gtsam::Pose3 T = q.kf == kf ? T_w_b_pred : lin.at<gtsam::Pose3>(X(q.kf));
      cams.emplace_back(T.compose(T_b_c0), *K[0]);
      meas.push_back(q.px);
    }
    return triangulateTrack(cams, meas, opt.min_depth_m, opt.max_depth_m, opt.max_reprojection_px);
  }

  // The world position of landmark `id` at the values of this update or the linearisation point.
  gtsam::Point3 landmarkPositionW(std::uint64_t id, const gtsam::Values& fresh, const gtsam::Values& lin) const {
    const gtsam::Key key = landmarkKey(id);
    const gtsam::Values& v = fresh.exists(key) ? fresh : lin;
    if (!inverseDepth()) return v.at<gtsam::Point3>(key);
    const LandmarkBook::Anchor& a = *book.anchor(id);
    const gtsam::Values& va = fresh.exists(X(a.kf)) ? fresh : lin;
    return InverseDepthFactor::pointInWorld(va.at<gtsam::Pose3>(X(a.kf)), T_b_c(0), a.bearing_c, v.at<double>(key));
  }

  // One left-camera view of landmark `id` from keyframe k: a projection factor on the point, or
  // an inverse-depth factor from its anchor.
  void addLandmarkView(std::uint64_t id, int k, const gtsam::Point2& px, float weight, GraphUpdate& g) const {
    if (!inverseDepth()) {
      addProjection(0, px, weight, X(k), L(id), g.graph);
      return;
    }
    const LandmarkBook::Anchor& a = *book.anchor(id);
    g.graph.emplace_shared<InverseDepthFactor>(px, pixelNoise(weight), X(a.kf), X(k), I(id), a.bearing_c, K[0],
                                               T_b_c(0));
  }

  // An observation of a landmark already in the graph; returns the factors added. Outliers
  // against the IMU prediction (a moving animal, a wrong match, KLT slipping on noise in weak
  // texture) do not enter; Huber handles the rest. Over one keyframe interval the prediction is
  // good to a few millimetres, so max_reprojection_px is a safe gate (docs/estimator.md).
  int observeLandmark(const FeatureObs& o, std::uint64_t id, const gtsam::Point3& p_w, const gtsam::Pose3& T_w_b_pred,
                      GraphUpdate& g) {
    const gtsam::Point2 px0 = pixelOf(0, o.xn0);
    if (reprojectionErrorPx(0, T_w_b_pred, p_w, px0) > opt.max_reprojection_px) return 0;
    addLandmarkView(id, kf, px0, o.weight, g);
    int n = 1;
    if (stereo() && o.has_right) {
      addProjection(1, pixelOf(1, o.xn1), o.weight, X(kf), L(id), g.graph);
      ++n;
    }
    // A point stays while it is seen; an inverse depth leaves with its anchor (same stamp), as
    // its factors need the anchor's pose.
    if (!inverseDepth()) g.stamps[L(id)] = nsToSeconds(kf_t_ns);
    book.addView(id);
    return n;
  }

  // Whether keyframe k leaves the window within a keyframe interval: an inverse depth anchored
  // there would be created and marginalised in the same update, which the smoother refuses.
  bool anchorLeaving(int k) const {
    return nsToSeconds(kf_t_ns - kf_stamps.at(k)) > opt.lag_s - opt.keyframe_interval_s;
  }

  // A new landmark's variable at the triangulated p_w: a point with the weak world prior, or the
  // inverse depth along the ray of its oldest view in the window (its anchor). Returns its index.
  std::uint64_t insertLandmark(std::int64_t track, const gtsam::Point3& p_w,
                               const std::vector<LandmarkBook::PendingView>& views, const gtsam::Values& lin,
                               GraphUpdate& g) {
    const std::uint64_t id = book.addLandmark(track, 1);
    if (!inverseDepth()) {
      g.values.insert(L(id), p_w);
      g.stamps[L(id)] = nsToSeconds(kf_t_ns);
      // A weak prior keeps a landmark its views barely constrain (nearly parallel rays, views
      // Huber has all but switched off) from making the system singular (see landmark_prior).
      g.graph.addPrior(L(id), p_w, landmark_prior);
      return id;
    }
    const LandmarkBook::PendingView& first = views.front();
    const auto& c = rig.cameras[0];
    const LandmarkBook::Anchor a{first.kf,
                                 gtsam::Point3((first.px.x() - c.cx) / c.fx, (first.px.y() - c.cy) / c.fy, 1)};
    const gtsam::Point3 p_ca = lin.at<gtsam::Pose3>(X(a.kf)).compose(T_b_c(0)).transformTo(p_w);
    book.setAnchor(id, a);
    const double rho = 1.0 / p_ca.z();  // triangulateTrack checked the depth in every view
    g.values.insert(I(id), rho);
    g.stamps[I(id)] = nsToSeconds(kf_stamps.at(a.kf));
    // landmark_prior_sigma_m along the ray only (sigma_rho = sigma_depth * rho^2): a landmark
    // whose views lost their grip on it (no translation since its anchor, a view behind a
    // camera) would leave Cholesky a zero pivot; across the ray the anchor's view holds it.
    g.graph.addPrior(I(id), rho, gtsam::noiseModel::Isotropic::Sigma(1, opt.landmark_prior_sigma_m * rho * rho));
    book.addView(id);
    return id;
  }

  // A track not in the graph: a new landmark from the stereo pair where the right view matched,
  // else (mono, or a stereo track the right camera lost: dim water, low texture) from two or more
  // keyframes of the left camera once the rays have parallax. Earlier left views still in the
  // window join the landmark as factors. Returns the factors added.
  int startLandmark(const FeatureObs& o, const gtsam::Pose3& T_w_b_pred, const gtsam::Values& lin, GraphUpdate& g) {
    const gtsam::Point2 px0 = pixelOf(0, o.xn0);
    auto& views = book.pending(o.track_id);
    views.erase(std::remove_if(views.begin(), views.end(),
                               [&](const LandmarkBook::PendingView& q) {
                                 return q.kf == kf || !lin.exists(X(q.kf)) || (inverseDepth() && anchorLeaving(q.kf));
                               }),
                views.end());
    const bool stereo_view = stereo() && o.has_right;
    std::optional<gtsam::Point3> p_w = stereo_view ? triangulateStereo(o, T_w_b_pred) : std::nullopt;
    if (!p_w) {
      views.push_back({kf, px0, o.weight});
      if (static_cast<int>(views.size()) < std::max(2, opt.min_track_observations)) return 0;
      p_w = triangulateViews(views, T_w_b_pred, lin);
      if (!p_w) return 0;
      views.pop_back();  // the current view is added below with the others
    }
    const std::uint64_t id = insertLandmark(o.track_id, *p_w, views, lin, g);
    if (mapReuse() && o.has_descriptor) landmark_descriptor[id] = o.descriptor;
    const gtsam::Point3 p_est_w = landmarkPositionW(id, g.values, lin);
    addLandmarkView(id, kf, px0, o.weight, g);
    int n = 1;
    if (stereo_view) {
      addProjection(1, pixelOf(1, o.xn1), o.weight, X(kf), L(id), g.graph);
      ++n;
    }
    const LandmarkBook::Anchor* anchor = book.anchor(id);
    for (const auto& q : views) {
      if (anchor && q.kf == anchor->kf) continue;  // its ray is the landmark's
      if (reprojectionErrorPx(0, lin.at<gtsam::Pose3>(X(q.kf)), p_est_w, q.px) > opt.max_reprojection_px) continue;
      addLandmarkView(id, q.kf, q.px, q.weight, g);
      ++n;
      book.addView(id);
    }
    book.erasePending(o.track_id);
    return n;
  }

  // The frame's observations as factors on keyframe kf; returns how many.
  int addVisualFactors(const FrameFeatures& ff, const gtsam::Pose3& T_w_b_pred, GraphUpdate& g) {
    const gtsam::Values& lin = smoother->getLinearizationPoint();
    auto in_graph = [&](std::uint64_t id) {
      const gtsam::Key key = landmarkKey(id);
      if (!lin.exists(key) && !g.values.exists(key)) return false;
      const LandmarkBook::Anchor* a = book.anchor(id);
      return !a || lin.exists(X(a->kf));  // an inverse depth needs its anchor (they leave together)
    };
    int n = 0;
    std::optional<CandidateView> candidates;  // map reuse: built at the first feature that asks
    for (const FeatureObs& o : ff.obs) {
      if (o.track_id < 0) continue;
      const std::optional<std::uint64_t> id = book.landmarkOf(o.track_id);
      if (id && in_graph(*id)) {
        n += observeLandmark(o, *id, landmarkPositionW(*id, g.values, lin), T_w_b_pred, g);
        continue;
      }
      if (id) book.forgetTrack(o.track_id);  // its landmark was marginalised: start afresh
      const int refound = refindLandmark(o, T_w_b_pred, ff, candidates, g);
      n += refound > 0 ? refound : startLandmark(o, T_w_b_pred, lin, g);
    }
    // Tracks the front-end lost before they could be triangulated, and landmarks the smoother
    // has marginalised, leave the book (memory stays flat over long dives).
    book.prunePending(kf, [&](int k) { return lin.exists(X(k)); });
    if (kf % kLandmarkSweepEveryKeyframes == 0) book.pruneMarginalised(in_graph);
    return n;
  }

  // ------------------------------------------------------------------ map reuse

  // The left camera's pixel of a world point at the predicted pose: in front of it, nearer than
  // max_depth_m, within the image the principal point implies plus the search radius.
  LocalMap::Projection leftProjection(const gtsam::Pose3& T_w_b_pred) const {
    const gtsam::Pose3 T_w_c = T_w_b_pred.compose(T_b_c(0));
    const CameraGeometry& c = rig.cameras[0];
    const double margin_px = opt.map_search_radius_px, max_depth_m = opt.max_depth_m, min_depth_m = opt.min_depth_m;
    return [=, &c](const gtsam::Point3& p_w) -> std::optional<gtsam::Point2> {
      if ((p_w - T_w_c.translation()).norm() > max_depth_m) return std::nullopt;
      const gtsam::Point3 p_c = T_w_c.transformTo(p_w);
      if (p_c.z() < min_depth_m) return std::nullopt;
      const gtsam::Point2 uv = pinholePx(0, p_c);
      if (uv.x() < -margin_px || uv.y() < -margin_px || uv.x() > 2 * c.cx + margin_px || uv.y() > 2 * c.cy + margin_px)
        return std::nullopt;
      return uv;
    };
  }

  // What a feature of this frame may be matched to: the map's free entries and the smoother's
  // landmarks with a descriptor that no track of the frame sees, where the predicted pose sees them.
  CandidateView candidatesInView(const FrameFeatures& ff, const gtsam::Pose3& T_w_b_pred,
                                 const gtsam::Values& lin) const {
    CandidateView view(opt.map_search_radius_px);
    const LocalMap::Projection project = leftProjection(T_w_b_pred);
    local_map.addInView(project, &view);
    std::set<std::uint64_t> seen;
    for (const FeatureObs& o : ff.obs) {
      if (const auto id = book.landmarkOf(o.track_id)) seen.insert(*id);
    }
    for (const auto& [id, d] : landmark_descriptor) {
      if (seen.count(id) || !lin.exists(L(id))) continue;
      const gtsam::Point3 p_w = lin.at<gtsam::Point3>(L(id));
      if (const auto px = project(p_w)) view.add({id, true, *px, p_w, d});
    }
    return view;
  }

  // A re-found landmark's prior: its stored covariance (sigmas x map_prior_sigma_scale, a 1-mm
  // floor), under Huber so that a wrong match that passed the gates cannot pull hard.
  gtsam::SharedNoiseModel mapPriorNoise(const gtsam::Matrix3& cov_w) const {
    gtsam::Matrix3 cov = 0.5 * (cov_w + cov_w.transpose()) * opt.map_prior_sigma_scale * opt.map_prior_sigma_scale;
    cov += gtsam::Matrix3::Identity() * kMapMinVarianceM2;
    auto base = gtsam::noiseModel::Gaussian::Covariance(cov);
    return gtsam::noiseModel::Robust::Create(gtsam::noiseModel::mEstimator::Huber::Create(opt.huber_k), base);
  }

  // Whether feature `o` at the predicted pose is consistent with a candidate at p_w (its position
  // sigma_m) beyond the descriptor: both views within max_reprojection_px, and a stereo
  // feature's own triangulation near p_w.
  bool matchAgrees(const FeatureObs& o, const gtsam::Point3& p_w, double sigma_m,
                   const gtsam::Pose3& T_w_b_pred) const {
    if (reprojectionErrorPx(0, T_w_b_pred, p_w, pixelOf(0, o.xn0)) > opt.max_reprojection_px) return false;
    if (!stereo() || !o.has_right) return true;
    if (reprojectionErrorPx(1, T_w_b_pred, p_w, pixelOf(1, o.xn1)) > opt.max_reprojection_px) return false;
    const std::optional<gtsam::Point3> p_tri_w = triangulateStereo(o, T_w_b_pred);
    if (!p_tri_w) return true;
    const double depth_m = T_w_b_pred.compose(T_b_c0).transformTo(*p_tri_w).z();
    return (*p_tri_w - p_w).norm() <= kMapStereoGateFractionOfDepth * depth_m + 3.0 * sigma_m;
  }

  // A map entry re-enters the smoother for feature `o`: a new landmark at the stored position with
  // the stored covariance as its prior, observed by the feature's track. Returns the factors added.
  int reenterMapLandmark(const FeatureObs& o, std::uint64_t entry, GraphUpdate& g) {
    const MapLandmark& m = local_map.at(entry);
    const std::uint64_t id = book.addLandmark(o.track_id, 1);
    g.values.insert(L(id), m.p_w);
    g.stamps[L(id)] = nsToSeconds(kf_t_ns);
    g.graph.addPrior(L(id), m.p_w, mapPriorNoise(m.cov_w));
    landmark_descriptor[id] = m.descriptor;
    map_entry_of_landmark[id] = entry;
    local_map.take(entry);
    ++map_stats.refound;
    addLandmarkView(id, kf, pixelOf(0, o.xn0), o.weight, g);
    if (!stereo() || !o.has_right) return 1;
    addProjection(1, pixelOf(1, o.xn1), o.weight, X(kf), L(id), g.graph);
    return 2;
  }

  // A feature without a landmark matched (descriptor near the predicted pixel, matchAgrees) to a
  // map entry, which re-enters the smoother, or to a smoother landmark no track sees, which the
  // feature's track observes from now on. Returns the factors added (0: no match; the feature
  // starts a new landmark).
  int refindLandmark(const FeatureObs& o, const gtsam::Pose3& T_w_b_pred, const FrameFeatures& ff,
                     std::optional<CandidateView>& view, GraphUpdate& g) {
    if (!mapReuse() || !o.has_descriptor) return 0;
    const gtsam::Values& lin = smoother->getLinearizationPoint();
    if (!view) view = candidatesInView(ff, T_w_b_pred, lin);
    if (view->empty()) return 0;
    const MapMatchGates gates{opt.map_search_radius_px, opt.map_max_hamming_bits};
    const std::optional<size_t> i = view->match(o.descriptor, pixelOf(0, o.xn0), gates);
    if (!i) return 0;
    MapCandidate& c = view->at(*i);
    const double sigma_m = c.in_window ? 0.0 : std::sqrt(local_map.at(c.id).cov_w.trace());
    if (!matchAgrees(o, c.p_w, sigma_m, T_w_b_pred)) {
      ++map_stats.refused;
      return 0;
    }
    c.taken = true;
    book.erasePending(o.track_id);  // the track has its landmark: no triangulation to wait for
    if (!c.in_window) return reenterMapLandmark(o, c.id, g);
    book.linkTrack(o.track_id, c.id);
    ++map_stats.rejoined;
    return observeLandmark(o, c.id, c.p_w, T_w_b_pred, g);
  }

  // The information on each of `keys` from the smoother's factors at the linearisation point,
  // the other variables held (its conditional, one pass over the factors): iSAM2's marginal
  // costs far more per keyframe (docs/estimator.md, "Map reuse").
  std::map<gtsam::Key, gtsam::Matrix3> heldInformation(const std::set<gtsam::Key>& keys) const {
    std::map<gtsam::Key, gtsam::Matrix3> info;
    const gtsam::Values& lin = smoother->getLinearizationPoint();
    for (const auto& f : smoother->getFactors()) {
      if (!f) continue;
      for (const gtsam::Key k : f->keys()) {
        if (!keys.count(k)) continue;
        boost::shared_ptr<gtsam::JacobianFactor> jf;
        try {
          jf = boost::dynamic_pointer_cast<gtsam::JacobianFactor>(f->linearize(lin));
        } catch (const std::exception&) {  // e.g. a point behind a camera: no information from it
          continue;
        }
        if (!jf) continue;
        const gtsam::Matrix A = jf->getA(jf->find(k));  // whitened (and Huber-weighted)
        info.emplace(k, gtsam::Matrix3::Zero()).first->second += A.transpose() * A;
      }
    }
    return info;
  }

  // Landmark `id` leaves the window in this update: its estimate and the covariance of
  // `info_w` go to the map (a re-found one updates its entry; an indeterminate one keeps the
  // entry's stored estimate).
  void archiveLandmark(std::uint64_t id, const FeatureDescriptor& d, const gtsam::Matrix3& info_w) {
    const auto entry = map_entry_of_landmark.find(id);
    const bool refound = entry != map_entry_of_landmark.end();
    MapLandmark m;
    m.p_w = smoother->calculateEstimate<gtsam::Point3>(L(id));
    const Eigen::LDLT<gtsam::Matrix3> ldlt(info_w);
    const bool ok =
        m.p_w.allFinite() && ldlt.info() == Eigen::Success && ldlt.isPositive() && ldlt.vectorD().minCoeff() > 0;
    if (!ok) {
      if (refound) local_map.release(entry->second);
      return;
    }
    m.cov_w = ldlt.solve(gtsam::Matrix3::Identity());
    m.descriptor = d;
    m.t_left_ns = kf_t_ns;
    m.n_views = book.views(id);
    if (refound) {
      local_map.update(entry->second, m);
    } else {
      local_map.add(m);
    }
    ++map_stats.archived;
  }

  // Before the update that marginalises them: the smoother's landmarks older than the window
  // that this keyframe did not see again go to the map where seen in kMinViewsToMap keyframes
  // (or re-found); those already gone leave the books.
  void archiveLeavingLandmarks(const GraphUpdate& g) {
    if (!mapReuse()) return;
    const double cutoff_s = nsToSeconds(kf_t_ns) - opt.lag_s;
    const auto& stamps = smoother->timestamps();
    std::set<gtsam::Key> leaving;
    for (auto it = landmark_descriptor.begin(); it != landmark_descriptor.end();) {
      const gtsam::Key key = L(it->first);
      const auto s = stamps.find(key);
      const bool in_smoother = s != stamps.end();
      if (g.values.exists(key) || (in_smoother && (s->second >= cutoff_s || g.stamps.count(key)))) {
        ++it;
        continue;
      }
      const auto e = map_entry_of_landmark.find(it->first);
      if (in_smoother && (e != map_entry_of_landmark.end() || book.views(it->first) >= kMinViewsToMap)) {
        leaving.insert(key);  // archived below, then dropped from the books
        ++it;
        continue;
      }
      if (e != map_entry_of_landmark.end()) local_map.release(e->second);
      map_entry_of_landmark.erase(it->first);
      it = landmark_descriptor.erase(it);
    }
    if (!leaving.empty()) {
      const std::map<gtsam::Key, gtsam::Matrix3> info = heldInformation(leaving);
      for (const gtsam::Key key : leaving) {
        const std::uint64_t id = gtsam::Symbol(key).index();
        const auto i = info.find(key);
        archiveLandmark(id, landmark_descriptor.at(id), i == info.end() ? gtsam::Matrix3::Zero() : i->second);
        map_entry_of_landmark.erase(id);
        landmark_descriptor.erase(id);
      }
    }
    map_stats.entries = static_cast<int>(local_map.size());
  }

  // ------------------------------------------------------------------ checks

  // The estimated mount against its calibration.
  ExtrinsicEstimate extrinsicAgainstCalibration(const gtsam::Pose3& T) const {
    ExtrinsicEstimate e{rig.cameras[0].T_b_c, T};
    const gtsam::Pose3 d = e.calibrated.between(T);
    e.rotation_change_deg = gtsam::Rot3::Logmap(d.rotation()).norm() * 180.0 / M_PI;
    e.translation_change_m = d.translation().norm();
    return e;
  }

  bool extrinsicSane(const gtsam::Pose3& T, std::string* why) const {
    const ExtrinsicEstimate e = extrinsicAgainstCalibration(T);
    if (!T.matrix().allFinite() || e.rotation_change_deg > kMaxExtrinsicRotationDeg ||
        e.translation_change_m > kMaxExtrinsicTranslationM) {
      *why = "camera-IMU extrinsic moved " + significant(e.rotation_change_deg, 4) + " deg, " +
             significant(e.translation_change_m, 4) + " m from the calibration";
      return false;
    }
    return true;
  }

  bool sane(const gtsam::NavState& s, const gtsam::imuBias::ConstantBias& b, std::string* why) const {
    return stateSane(s, b, opt.max_speed_mps, bounds, why);
  }

  // ------------------------------------------------------------------ start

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

  // The first state: the accelerometer's attitude at rest (v = 0, zero biases), or, for the first
  // frame of a mono replay, the alignment's attitude, velocity and biases with the configured
  // priors around them, not the fit's own confidence: the replayed frames bring that evidence a
  // second time (docs/estimator.md).
  std::pair<gtsam::NavState, gtsam::imuBias::ConstantBias> startState(TimeNs t) {
    gtsam::NavState s0(gravityAlignedAttitude(t), gtsam::Point3(0, 0, 0), gtsam::Vector3::Zero());
    gtsam::imuBias::ConstantBias b0;
    if (aligned_start) {
      s0 = gtsam::NavState(aligned_start->state0.pose().rotation(), gtsam::Point3(0, 0, 0),
                           aligned_start->state0.velocity());
      b0 = aligned_start->bias;
    }
    aligned_start.reset();
    return {s0, b0};
  }

  EstimatorState stateOut(TimeNs t, const gtsam::NavState& s, const gtsam::imuBias::ConstantBias& b,
                          bool keyframe) const {
    EstimatorState out;
    out.t_ns = t;
    out.T_w_b = s.pose();
    out.v_w = s.velocity();
    out.bias = b;
    out.is_keyframe = keyframe;
    out.initialised = true;
    return out;
  }

  // Keyframe kf's estimate is taken: the state later frames predict from and restarts fall back to.
  void acceptKeyframe(TimeNs t, const gtsam::NavState& s, const gtsam::imuBias::ConstantBias& b) {
    kf_t_ns = t;
    kf_state = s;
    kf_bias = b;
    sane_state = s;
    sane_bias = b;
    sane_t_ns = t;
    divergences_in_a_row = 0;
    kf_poses[kf] = s.pose();
    if (surface_kf == kf) z_surface_w = smoother->calculateEstimate<double>(Z(kf));
    pruneImu(t);
  }

  // A stereo start needs features: with none, the velocity is only its prior and the IMU's dead
  // reckoning from it runs away (a recording that begins in a blackout, or a restart after a clock
  // jump inside one). The wait is reported once, when the start comes.
  bool enoughVisionToStart(const FrameFeatures& ff) {
    if (!stereo()) return true;
    const auto n = std::count_if(ff.obs.begin(), ff.obs.end(), [](const FeatureObs& o) { return o.has_right; });
    if (!first_start_try_ns) first_start_try_ns = ff.t_ns;
    if (n < opt.init_min_stereo_features) return false;
    const double waited_s = nsToSeconds(ff.t_ns - *first_start_try_ns);
    if (waited_s > 0) {
      event(ff.t_ns, EventKind::kDelayedStart,
            "the start waited " + significant(waited_s, 3) + " s for a frame with " +
                std::to_string(opt.init_min_stereo_features) + " stereo features (this one has " + std::to_string(n) +
                ")",
            waited_s);
    }
    return true;
  }

  EstimatorState initialise(const FrameFeatures& ff) {
    EstimatorState out;
    out.t_ns = ff.t_ns;
    if (imu.empty() || imu.front().t_ns > ff.t_ns - secondsToNs(opt.init_imu_window_s) / 2) {
      return out;  // not enough IMU history yet to find gravity
    }
    if (!stereo() && opt.mono_init_window_s > 0 && !replaying) return bufferForAlignment(ff);
    if (!enoughVisionToStart(ff)) return out;
    const auto [s0, b0] = startState(ff.t_ns);
    GraphUpdate g;
    anchor(ff.t_ns, s0, b0, kGaugeSigma, kGaugeSigma, kStartTiltSigmaRad, g);
    const int n_visual = addVisualFactors(ff, s0.pose(), g);
    try {
      smoother->update(g.graph, g.values, g.stamps);
    } catch (const std::exception& e) {
      event(ff.t_ns, EventKind::kDivergence, std::string("initialisation failed: ") + e.what());
      resetSmoother();
      z_surface_w.reset();
      kf = -1;
      return out;
    }
    initialised = true;
    acceptKeyframe(ff.t_ns, s0, b0);
    out = stateOut(ff.t_ns, s0, b0, true);
    out.n_visual_factors = n_visual;
    return out;
  }

  // Re-initialises from `state` at time t: a new smoother anchored there (reported).
  void reinitialise(TimeNs t, const gtsam::NavState& state, const gtsam::imuBias::ConstantBias& bias,
                    const std::string& why, double pos_sigma) {
    event(t, EventKind::kReinit, why);
    ++*reinit_count;
    resetSmoother();
    GraphUpdate g;
    anchor(t, state, bias, pos_sigma, kRestartYawSigmaRad, kRestartTiltSigmaRad, g);
    smoother->update(g.graph, g.values, g.stamps);
    kf_state = state;
    kf_bias = bias;
    kf_poses[kf] = state.pose();
    if (surface_kf == kf) z_surface_w = smoother->calculateEstimate<double>(Z(kf));
    pruneImu(t);
  }

  // ------------------------------------------------------------------ IMU gaps

  // No IMU sample within max_imu_gap_s before t: the gap is still open (the IMU may come back).
  bool imuGapOpen(TimeNs t) const { return imu.empty() || imu.back().t_ns + secondsToNs(opt.max_imu_gap_s) < t; }

  // Constant velocity from the latest keyframe, for at most kMaxBridgeS.
  gtsam::NavState constantVelocityGuess(TimeNs t) const {
    const double dt = std::min(nsToSeconds(t - kf_t_ns), kMaxBridgeS);
    return gtsam::NavState(kf_state.pose().rotation(), kf_state.pose().translation() + kf_state.velocity() * dt,
                           kf_state.velocity());
  }

  // A frame while the IMU is missing: the constant-velocity guess, not a keyframe. The gap is
  // reported once, when the IMU is back (restartAfterImuGap) or at the end (finish).
  EstimatorState bridgeOpenImuGap(TimeNs t) {
    if (!imu_gap_from_ns) imu_gap_from_ns = imu.empty() ? kf_t_ns : imu.back().t_ns;
    return stateOut(t, constantVelocityGuess(t), kf_bias, false);
  }

  // The longest stretch without IMU between the latest keyframe and t: [from, to] ns.
  std::pair<TimeNs, TimeNs> longestImuHole(TimeNs t) const {
    TimeNs from = kf_t_ns, to = kf_t_ns;
    if (imu.empty() || imu.front().t_ns > kf_t_ns) to = imu.empty() ? t : std::min(imu.front().t_ns, t);
    for (size_t i = 1; i < imu.size() && imu[i - 1].t_ns < t; ++i) {
      if (imu[i].t_ns - imu[i - 1].t_ns > to - from) {
        from = imu[i - 1].t_ns;
        to = imu[i].t_ns;
      }
    }
    return {from, to};
  }

  // The IMU is back after a gap: one event with the gap's length and one restart, from the
  // constant-velocity guess (the position held beyond kMaxBridgeS) with the start's priors.
  EstimatorState restartAfterImuGap(TimeNs t) {
    const auto [from, to] = longestImuHole(t);
    const double gap_s = nsToSeconds(to - from);
    event(t, EventKind::kImuGap,
          "no IMU for " + significant(gap_s, 4) + " s (" + std::to_string(from) + " to " + std::to_string(to) + " ns)",
          gap_s);
    imu_gap_from_ns.reset();
    const double since_kf_s = nsToSeconds(t - kf_t_ns);
    const gtsam::NavState guess = constantVelocityGuess(t);
    std::string why = "IMU gap of " + significant(gap_s, 4) + " s";
    if (since_kf_s > kMaxBridgeS)
      why += "; constant velocity for " + significant(kMaxBridgeS, 4) + " s, then the position held";
    reinitialise(t, guess, kf_bias, why,
                 kGapRestartPosSigmaM + opt.init_velocity_sigma_mps * std::min(since_kf_s, kMaxBridgeS));
    return stateOut(t, guess, kf_bias, true);
  }

  // The end of the run with the IMU still missing: the gap is reported up to the last frame.
  void reportUnclosedImuGap() {
    if (!imu_gap_from_ns) return;
    const double gap_s = nsToSeconds(last_frame_t_ns - *imu_gap_from_ns);
    event(last_frame_t_ns, EventKind::kImuGap,
          "no IMU from " + std::to_string(*imu_gap_from_ns) + " ns to the last frame (" + significant(gap_s, 4) + " s)",
          gap_s);
    imu_gap_from_ns.reset();
  }

  // ------------------------------------------------------------------ keyframes

  void noteVisualGap(const FrameFeatures& ff, bool enough) {
    if (!enough && !visual_gap_from_ns) {
      event(ff.t_ns, EventKind::kVisualGap,
            "only " + std::to_string(ff.obs.size()) + " features (min_features " + std::to_string(opt.min_features) +
                "): IMU-only");
      visual_gap_from_ns = ff.t_ns;
    } else if (enough && visual_gap_from_ns) {
      const double gap_s = nsToSeconds(ff.t_ns - *visual_gap_from_ns);
      event(ff.t_ns, EventKind::kVisualRecovered,
            std::to_string(ff.obs.size()) + " features after " + significant(gap_s, 4) + " s IMU-only", gap_s);
      visual_gap_from_ns.reset();
    }
  }

  // Keyframe kf+1 at the frame: its variables at the IMU prediction, the IMU factor from the last
  // keyframe, depth and (with enough features) the visual factors. Returns the visual factors added.
  int buildKeyframeGraph(const FrameFeatures& ff, const gtsam::NavState& predicted, const PreintegrationResult& pim,
                         bool enough, GraphUpdate& g) {
    const int prev = kf;
    ++kf;
    const double ts = nsToSeconds(ff.t_ns);
    g.values.insert(X(kf), predicted.pose());
    g.values.insert(V(kf), gtsam::Vector3(predicted.velocity()));
    g.values.insert(B(kf), kf_bias);
    g.stamps[X(kf)] = g.stamps[V(kf)] = g.stamps[B(kf)] = ts;
    if (opt.estimate_extrinsic) g.stamps[E(0)] = ts;  // never marginalised: it is seen by every keyframe
    g.graph.emplace_shared<gtsam::CombinedImuFactor>(X(prev), V(prev), X(kf), V(kf), B(prev), B(kf), pim.pim);
    addDepth(ff.t_ns, predicted.pose(), g);
    kf_stamps[kf] = ff.t_ns;
    kf_t_ns = ff.t_ns;  // the stamps of the landmarks seen now
    return enough ? addVisualFactors(ff, predicted.pose(), g) : 0;
  }

  // Updates the smoother and reads keyframe kf back; nullopt (with the reason) where the solver
  // failed or the estimate is implausible (speed, acceleration since the last keyframe, biases,
  // the mount).
  std::optional<std::pair<gtsam::NavState, gtsam::imuBias::ConstantBias>> solve(const GraphUpdate& g,
                                                                                std::string* why) {
    try {
      smoother->update(g.graph, g.values, g.stamps);
      for (int i = 1; i < opt.solver_iterations; ++i) smoother->update();
      const gtsam::NavState est(smoother->calculateEstimate<gtsam::Pose3>(X(kf)),
                                smoother->calculateEstimate<gtsam::Vector3>(V(kf)));
      const auto bias = smoother->calculateEstimate<gtsam::imuBias::ConstantBias>(B(kf));
      if (!sane(est, bias, why)) return std::nullopt;
      if (smoother->getLinearizationPoint().exists(V(kf - 1)) &&
          !accelerationSane(smoother->calculateEstimate<gtsam::Vector3>(V(kf - 1)), kf_stamps.at(kf - 1),
                            est.velocity(), kf_stamps.at(kf), bounds, why)) {
        return std::nullopt;
      }
      if (opt.estimate_extrinsic) {
        const gtsam::Pose3 T = smoother->calculateEstimate<gtsam::Pose3>(E(0));
        if (!extrinsicSane(T, why)) return std::nullopt;
        T_b_c0 = T;
      }
      return std::make_pair(est, bias);
    } catch (const std::exception& e) {
      *why = solverMessage(e);
      return std::nullopt;
    }
  }

  // After a divergence: never from the diverged estimate. The IMU prediction from the last sane
  // keyframe (its velocity, its biases) where that prediction is itself plausible; otherwise, or
  // after a second divergence in a row, the last sane pose at rest with the start's priors (v = 0
  // +- init_velocity_sigma_mps) and the last sane biases (zero after a second divergence).
  std::pair<gtsam::NavState, gtsam::imuBias::ConstantBias> restartState(TimeNs t, const gtsam::NavState& predicted,
                                                                        std::string* how) {
    ++divergences_in_a_row;
    std::string unused;
    if (divergences_in_a_row == 1 && sane(predicted, kf_bias, &unused) &&
        accelerationSane(sane_state.velocity(), sane_t_ns, predicted.velocity(), t, bounds, &unused)) {
      *how = "from the IMU prediction since the last sane keyframe";
      return {predicted, kf_bias};
    }
    const bool again = divergences_in_a_row > 1;
    *how = std::string("from the last sane pose at rest") +
           (again ? ", zero biases (divergence " + std::to_string(divergences_in_a_row) + " in a row)" : "");
    return {gtsam::NavState(sane_state.pose(), gtsam::Vector3::Zero()),
            again ? gtsam::imuBias::ConstantBias() : sane_bias};
  }

  EstimatorState recoverFromDivergence(TimeNs t, const gtsam::NavState& predicted, const std::string& why) {
    event(t, EventKind::kDivergence, why);
    std::string how;
    const auto [start, bias] = restartState(t, predicted, &how);
    reinitialise(t, start, bias, why + "; restarting " + how, kDivergenceRestartPosSigmaM);
    return stateOut(t, start, bias, true);
  }

  EstimatorState solveAndCheck(TimeNs t, const gtsam::NavState& predicted, const GraphUpdate& g) {
    std::string why;
    const auto solved = solve(g, &why);
    if (!solved) return recoverFromDivergence(t, predicted, why);
    // Refresh the stored estimates of the keyframes still in the window.
    const gtsam::Values& lin = smoother->getLinearizationPoint();
    for (auto it = kf_poses.lower_bound(std::max(0, kf - kRefreshedKeyframes)); it != kf_poses.end(); ++it) {
      if (lin.exists(X(it->first))) it->second = smoother->calculateEstimate<gtsam::Pose3>(X(it->first));
    }
    acceptKeyframe(t, solved->first, solved->second);
    return stateOut(t, solved->first, solved->second, true);
  }

  // ------------------------------------------------------------------ frames

  bool wantsKeyframe(TimeNs t_ns, bool frontend_keyframe) const {
    if (!initialised) return true;
    const double since_kf_s = nsToSeconds(t_ns - kf_t_ns);
    if (since_kf_s >= opt.keyframe_interval_s - 1e-6) return true;
    // Right after a (re-)start the velocity is only a prior: every front-end keyframe goes into
    // the graph for a second so it is observed at once (frames skipped meanwhile would be
    // IMU-predicted from that prior; docs/estimator.md).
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
    if (a.ok && !sane(a.state0, a.bias, &why)) {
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

  // One frame: initialise; bridge or close an IMU gap; predict; a keyframe's graph; solve and check.
  EstimatorState process(const FrameFeatures& ff) {
    last_frame_t_ns = ff.t_ns;
    if (!initialised) return initialise(ff);
    if (imuGapOpen(ff.t_ns)) return bridgeOpenImuGap(ff.t_ns);
    std::optional<PreintegrationResult> pim;
    try {
      pim = preintegrate(imu, kf_t_ns, ff.t_ns, imu_noise, kf_bias, secondsToNs(opt.max_imu_gap_s));
    } catch (const InputError&) {
      return restartAfterImuGap(ff.t_ns);
    }
    const gtsam::NavState predicted = pim->pim.predict(kf_state, kf_bias);
    const bool enough = static_cast<int>(ff.obs.size()) >= opt.min_features;
    noteVisualGap(ff, enough);
    if (!wantsKeyframe(ff.t_ns, ff.is_keyframe && enough)) return stateOut(ff.t_ns, predicted, kf_bias, false);
    GraphUpdate g;
    const int n_visual = buildKeyframeGraph(ff, predicted, *pim, enough, g);
    archiveLeavingLandmarks(g);
    EstimatorState out = solveAndCheck(ff.t_ns, predicted, g);
    out.n_visual_factors = n_visual;
    return out;
  }
};

VioEstimator::VioEstimator(const EstimatorOptions& options, const ImuNoiseOptions& imu, const RigGeometry& rig,
                           const PlausibilityBounds& bounds)
    : impl_(std::make_unique<Impl>(options, imu, rig, bounds)) {
  impl_->events = &events_;
  impl_->reinit_count = &reinit_count_;
}

VioEstimator::~VioEstimator() = default;

void VioEstimator::addImu(const ImuSample& s) { impl_->addImu(s); }

void VioEstimator::addPressure(const PressureSample& s) {
  if (!std::isfinite(s.depth_m)) return;
  impl_->pressure.push_back(s);
}

EstimatorState VioEstimator::addFrame(const FrameFeatures& ff) {
  const std::optional<TimeNs> last_t = impl_->lastTakenFrameNs();
  if (last_t && ff.t_ns <= *last_t) {
    impl_->event(ff.t_ns, EventKind::kTimeJump,
                 "frame stamp " + std::to_string(ff.t_ns) + " ns is not after the last frame taken at " +
                     std::to_string(*last_t) + " ns; frame skipped",
                 nsToSeconds(*last_t - ff.t_ns));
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
  impl_->reportUnclosedImuGap();
  if (impl_->init_window.empty()) return;
  impl_->delayed.push_back(impl_->alignAndReplay());
}

std::vector<EstimatorState> VioEstimator::takeDelayedStates() {
  std::vector<EstimatorState> out;
  out.swap(impl_->delayed);
  return out;
}

bool VioEstimator::wantsDescriptors() const { return impl_->mapReuse(); }

MapReuseStats VioEstimator::mapReuseStats() const { return impl_->map_stats; }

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
  for (const auto& [id, track] : impl_->book.tracks()) {
    if (!est.exists(impl_->landmarkKey(id))) continue;
    out.push_back({track, impl_->landmarkPositionW(id, est, est), impl_->book.views(id)});
  }
  return out;
}

}  // namespace hvio::backend
