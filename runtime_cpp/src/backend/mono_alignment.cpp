#include "hvio/backend/mono_alignment.h"
#include "hvio/core/format.h"

#include <gtsam/geometry/Cal3_S2.h>
#include <gtsam/nonlinear/LevenbergMarquardtOptimizer.h>
#include <gtsam/nonlinear/Marginals.h>
#include <gtsam/nonlinear/NonlinearFactorGraph.h>
#include <gtsam/slam/PriorFactor.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "hvio/backend/depth_factor.h"
#include "hvio/backend/start_priors.h"
#include "hvio/backend/triangulation.h"
#include "hvio/core/errors.h"

namespace hvio::backend {

namespace {

// Keyframes of the window at least this far apart: 20 Hz frames of a slow AUV move a few mm,
// so every other frame adds cost, not parallax.
constexpr double kKeyframeSpacingS = 0.1;
constexpr int kMinKeyframes = 5;
constexpr int kMinTracks = 20;
// The window's median parallax (rotation removed) over the tracks common to its first and last
// keyframes must reach what a single track needs to be triangulated, else the vehicle is taken
// to be at rest.
constexpr double kMinParallaxRad = kMinTriangulationParallaxRad;
// The start of the fit: the tracks' direction of travel at a typical AUV survey speed. Along the
// direction the reprojections are nearly scale-free, so Levenberg-Marquardt moves the speed to
// where the heave's looming, the pressure sensor and the IMU put it (docs/estimator.md: why not
// the speed whose IMU-predicted heave best fits the pressure).
constexpr double kSpeedGuessMps = 0.3;
constexpr int kMaxIterations = 100;
constexpr double kRelativeErrorTol = 1e-6;
// A loose prior on the start velocity: the window, not the prior, decides it.
constexpr double kVelocityPriorSigmaMps = 2.0;
// The window's gauge is the start's (start_priors.h kGaugeSigma): position, yaw and, with depth,
// the surface height instead of the first height.
// With depth, the first pose's height is left to all the readings (docs/estimator.md).
constexpr double kFreeHeightSigmaM = 1.0;
// A fit whose median reprojection error exceeds this many pixel sigmas is poor.
constexpr double kMaxMedianResidualSigmas = 2.0;

using gtsam::symbol_shorthand::Z;  // Z(0): the surface height (world z of depth zero)

gtsam::Vector3 ray(const cv::Point2f& xn) { return gtsam::Vector3(xn.x, xn.y, 1.0).normalized(); }

using TrackViews = std::map<std::int64_t, std::vector<std::pair<int, const FeatureObs*>>>;  // id -> (keyframe, obs)

// The window's keyframes, the IMU between them and the tracks over them.
struct Window {
  std::vector<const FrameFeatures*> kfs;
  std::vector<PreintegrationResult> pims;  ///< kfs[k-1] -> kfs[k]
  std::vector<gtsam::Rot3> R_w_b;          ///< the gyro's rotations from the accelerometer's start
  TrackViews tracks;
  int n() const { return static_cast<int>(kfs.size()); }
};

// The tracks' direction of travel between the first keyframe and kfs[k_last].
struct Travel {
  int k_last = -1;
  gtsam::Vector3 dir_w = gtsam::Vector3::Zero();
};

struct Fit {
  gtsam::NonlinearFactorGraph graph;
  gtsam::Values result;
  std::vector<ProjectionFactor::shared_ptr> projections;
  int n_landmarks = 0;
  size_t iterations = 0;
};

// Keyframes: the window's first frame (where the fit's start state holds, and the smoother
// starts), then frames with features kKeyframeSpacingS apart. Returns why not, or "".
std::string selectKeyframes(const std::vector<FrameFeatures>& frames, const EstimatorOptions& opt, Window* w) {
  w->kfs = {&frames.front()};
  for (const auto& f : frames) {
    if (static_cast<int>(f.obs.size()) < opt.min_features) continue;
    if (nsToSeconds(f.t_ns - w->kfs.back()->t_ns) >= kKeyframeSpacingS - 1e-6) w->kfs.push_back(&f);
  }
  if (w->n() >= kMinKeyframes) return "";
  return "only " + std::to_string(w->n()) + " frames with " + std::to_string(opt.min_features) +
         "+ features in the window";
}

// IMU between keyframes (zero bias: the fit estimates it), the gyro's rotations, the tracks.
std::string integrateWindow(const MonoAlignmentInputs& in, const EstimatorOptions& opt,
                            const ImuNoiseOptions& imu_noise, Window* w) {
  try {
    for (int k = 1; k < w->n(); ++k) {
      w->pims.push_back(preintegrate(*in.imu, w->kfs[k - 1]->t_ns, w->kfs[k]->t_ns, imu_noise,
                                     gtsam::imuBias::ConstantBias(), secondsToNs(opt.max_imu_gap_s)));
    }
  } catch (const InputError& e) {
    return std::string("IMU in the window: ") + e.what();
  }
  w->R_w_b.assign(1, in.R_w_b0);
  for (int k = 1; k < w->n(); ++k) w->R_w_b.push_back(w->R_w_b[k - 1] * w->pims[k - 1].delta_R);
  for (int k = 0; k < w->n(); ++k) {
    for (const auto& o : w->kfs[k]->obs) {
      if (o.track_id >= 0) w->tracks[o.track_id].push_back({k, &o});
    }
  }
  return "";
}

// World rays of the tracks seen in the first keyframe and in the latest keyframe that shares at
// least kMinTracks of them; that keyframe's index, or -1.
int commonRays(const Window& w, const gtsam::Rot3& R_b_c,
               std::vector<std::pair<gtsam::Vector3, gtsam::Vector3>>* pairs) {
  for (int k = w.n() - 1; k > 0; --k) {
    pairs->clear();
    for (const auto& [id, obs] : w.tracks) {
      if (obs.front().first != 0) continue;
      for (const auto& [kk, o] : obs) {
        if (kk != k) continue;
        pairs->push_back({(w.R_w_b[0] * R_b_c).matrix() * ray(obs.front().second->xn0),
                          (w.R_w_b[k] * R_b_c).matrix() * ray(o->xn0)});
      }
    }
    if (static_cast<int>(pairs->size()) >= kMinTracks) return k;
  }
  return -1;
}

// Direction of travel of the camera between the first and the last keyframe sharing enough
// tracks: with the rotations known, each common track gives (r_a x r_b) . t = 0.
std::string directionOfTravel(const Window& w, const gtsam::Rot3& R_b_c, Travel* travel) {
  std::vector<std::pair<gtsam::Vector3, gtsam::Vector3>> pairs;
  travel->k_last = commonRays(w, R_b_c, &pairs);
  if (travel->k_last < 0) return "fewer than " + std::to_string(kMinTracks) + " tracks span the window";
  std::vector<double> parallax;
  Eigen::MatrixXd N(pairs.size(), 3);
  for (size_t i = 0; i < pairs.size(); ++i) {
    parallax.push_back(std::acos(std::clamp(pairs[i].first.dot(pairs[i].second), -1.0, 1.0)));
    const gtsam::Vector3 c = pairs[i].first.cross(pairs[i].second);
    N.row(i) = c.norm() > 1e-12 ? gtsam::Vector3(c.normalized()) : gtsam::Vector3::Zero();
  }
  std::nth_element(parallax.begin(), parallax.begin() + parallax.size() / 2, parallax.end());
  const double median_parallax = parallax[parallax.size() / 2];
  if (median_parallax < kMinParallaxRad) {
    return "median parallax " + significant(median_parallax * 180.0 / M_PI, 3) + " deg over " +
           significant(nsToSeconds(w.kfs[travel->k_last]->t_ns - w.kfs[0]->t_ns), 3) + " s (at rest?)";
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(N, Eigen::ComputeFullV);
  travel->dir_w = svd.matrixV().col(2);
  // Sign: the rays must meet in front of both cameras (s r_a - u r_b = t with s, u > 0).
  int in_front = 0;
  for (const auto& [ra, rb] : pairs) {
    Eigen::Matrix<double, 3, 2> A;
    A << ra, -rb;
    const Eigen::Vector2d su = A.colPivHouseholderQr().solve(travel->dir_w);
    in_front += (su(0) > 0 && su(1) > 0) ? 1 : ((su(0) < 0 && su(1) < 0) ? -1 : 0);
  }
  if (in_front < 0) travel->dir_w = -travel->dir_w;
  return "";
}

// States from the IMU with the start velocity chosen so that the camera's displacement to k_last
// points along the tracks' direction at kSpeedGuessMps.
std::vector<gtsam::NavState> startStates(const Window& w, const Travel& travel, const gtsam::Pose3& T_b_c) {
  const double T_s = nsToSeconds(w.kfs[travel.k_last]->t_ns - w.kfs[0]->t_ns);
  auto integrate = [&](const gtsam::Vector3& v0) {
    std::vector<gtsam::NavState> states(1, gtsam::NavState(w.R_w_b[0], gtsam::Point3(0, 0, 0), v0));
    for (int k = 1; k < w.n(); ++k) {
      states.push_back(w.pims[k - 1].pim.predict(states.back(), gtsam::imuBias::ConstantBias()));
    }
    return states;
  };
  const std::vector<gtsam::NavState> at_rest = integrate(gtsam::Vector3::Zero());
  // Camera-centre displacement from the IMU alone (v0 = 0), lever arm included.
  const gtsam::Vector3 c_imu =
      at_rest[travel.k_last].pose().compose(T_b_c).translation() - at_rest[0].pose().compose(T_b_c).translation();
  return integrate((kSpeedGuessMps * T_s * travel.dir_w - c_imu) / T_s);
}

// What does not depend on the landmarks: gauge (position, yaw), tilt as the accelerometer gave
// it, a loose velocity, the estimator's bias priors; IMU between keyframes; depth at each. With
// depth the surface height Z(0) (at the first reading) is the vertical gauge and the first pose's
// height is left to all the readings. Adds Z(0) to `values` where used; counts the depths.
gtsam::NonlinearFactorGraph inertialGraph(const MonoAlignmentInputs& in, const EstimatorOptions& opt,
                                          const RigGeometry& rig, const Window& w,
                                          const std::vector<gtsam::NavState>& states, gtsam::Values* values,
                                          int* n_depth) {
  std::vector<std::optional<double>> depth(w.n());
  std::optional<double> z_surface;
  if (opt.use_depth && in.depth_at) {
    for (int k = 0; k < w.n(); ++k) {
      depth[k] = in.depth_at(w.kfs[k]->t_ns);
      if (depth[k] && !z_surface) z_surface = states[k].pose().transformFrom(rig.pressure_lever_arm_b).z() + *depth[k];
    }
  }
  gtsam::NonlinearFactorGraph g;
  const double g2 = kGaugeSigma * kGaugeSigma, tilt2 = kStartTiltSigmaRad * kStartTiltSigmaRad;
  g.addPrior(X(0), states[0].pose(),
             worldFramePosePrior(w.R_w_b[0], gtsam::Vector3(tilt2, tilt2, g2),
                                 gtsam::Vector3(g2, g2, z_surface ? kFreeHeightSigmaM * kFreeHeightSigmaM : g2)));
  g.addPrior(V(0), gtsam::Vector3(states[0].velocity()),
             gtsam::noiseModel::Isotropic::Sigma(3, kVelocityPriorSigmaMps));
  g.addPrior(B(0), gtsam::imuBias::ConstantBias(), startBiasPrior(opt));
  for (int k = 1; k < w.n(); ++k) {
    g.emplace_shared<gtsam::CombinedImuFactor>(X(k - 1), V(k - 1), X(k), V(k), B(k - 1), B(k), w.pims[k - 1].pim);
  }
  *n_depth = 0;
  if (!z_surface) return g;
  values->insert(Z(0), *z_surface);
  g.addPrior(Z(0), *z_surface, gtsam::noiseModel::Isotropic::Sigma(1, kGaugeSigma));
  for (int k = 0; k < w.n(); ++k) {
    if (!depth[k]) continue;
    g.emplace_shared<DepthFactor>(X(k), Z(0), *depth[k], rig.pressure_lever_arm_b,
                                  gtsam::noiseModel::Isotropic::Sigma(1, opt.depth_sigma_m));
    ++*n_depth;
  }
  return g;
}

// Landmarks (tracks with min_track_observations views and parallax) triangulated at the poses of
// `start`, with their reprojection factors; then `inertial` and Levenberg-Marquardt. Returns why
// not, or "" with `fit` filled.
std::string fitOnce(const MonoAlignmentInputs& in, const EstimatorOptions& opt, const CameraGeometry& cam,
                    const Window& w, const gtsam::NonlinearFactorGraph& inertial, const gtsam::Values& start,
                    Fit* fit) {
  const gtsam::Cal3_S2::shared_ptr K(new gtsam::Cal3_S2(cam.fx, cam.fy, 0.0, cam.cx, cam.cy));
  gtsam::Values values = start;
  for (const auto& [id, obs] : w.tracks) {
    if (static_cast<int>(obs.size()) < std::max(3, opt.min_track_observations)) continue;
    MonoCameraSet cams;
    gtsam::Point2Vector px;
    for (const auto& [k, o] : obs) {
      cams.emplace_back(start.at<gtsam::Pose3>(X(k)).compose(cam.T_b_c), *K);
      px.emplace_back(cam.fx * o->xn0.x + cam.cx, cam.fy * o->xn0.y + cam.cy);
    }
    const auto p_w = triangulateTrack(cams, px, opt.min_depth_m, opt.max_depth_m, opt.max_reprojection_px);
    if (!p_w) continue;
    values.insert(L(fit->n_landmarks), *p_w);
    for (size_t i = 0; i < obs.size(); ++i) {
      fit->projections.emplace_back(new ProjectionFactor(px[i], in.pixel_noise(obs[i].second->weight), X(obs[i].first),
                                                         L(fit->n_landmarks), K, cam.T_b_c));
      fit->graph.push_back(fit->projections.back());
    }
    ++fit->n_landmarks;
  }
  if (fit->n_landmarks < kMinTracks) {
    return "only " + std::to_string(fit->n_landmarks) + " landmarks triangulate in the window";
  }
  fit->graph.push_back(inertial);  // after the projections: the order the docs' figures were measured with
  try {
    gtsam::LevenbergMarquardtParams lm;
    lm.setMaxIterations(kMaxIterations);
    lm.setRelativeErrorTol(kRelativeErrorTol);
    gtsam::LevenbergMarquardtOptimizer solver(fit->graph, values, lm);
    fit->result = solver.optimize();
    fit->iterations = solver.iterations();
  } catch (const std::exception& e) {
    return solverMessage(e);
  }
  return "";
}

// Two passes: the first start's rotations carry the gyro bias, so some tracks fail the gates and
// only triangulate at the first fit's poses (docs/estimator.md). The second pass starts from the
// first fit's keyframe states; where it finds too few landmarks, the first fit stands.
std::string fitTwice(const MonoAlignmentInputs& in, const EstimatorOptions& opt, const CameraGeometry& cam,
                     const Window& w, const gtsam::NonlinearFactorGraph& inertial, gtsam::Values start, Fit* best) {
  for (int pass = 0; pass < 2; ++pass) {
    Fit f;
    const std::string why = fitOnce(in, opt, cam, w, inertial, start, &f);
    if (!why.empty()) {
      const bool too_few = why.rfind("only ", 0) == 0;
      if (pass == 1 && too_few) return "";  // keep the first fit
      return why;
    }
    f.iterations += best->iterations;
    for (int k = 0; k < w.n(); ++k) {
      start.update(X(k), f.result.at<gtsam::Pose3>(X(k)));
      start.update(V(k), f.result.at<gtsam::Vector3>(V(k)));
      start.update(B(k), f.result.at<gtsam::imuBias::ConstantBias>(B(k)));
    }
    *best = std::move(f);
  }
  return "";
}

// The start state and a summary for run.json (the speed's 1-sigma from the fit's marginal).
MonoAlignmentResult summarise(const EstimatorOptions& opt, const Window& w, const Fit& fit, int n_depth) {
  MonoAlignmentResult r;
  gtsam::Matrix3 velocity_cov;
  try {
    velocity_cov = gtsam::Marginals(fit.graph, fit.result).marginalCovariance(V(0));
  } catch (const std::exception& e) {
    r.detail = std::string("no marginal of the start velocity: ") + e.what();
    return r;
  }
  std::vector<double> residuals;
  for (const auto& p : fit.projections) residuals.push_back(p->unwhitenedError(fit.result).norm());
  std::nth_element(residuals.begin(), residuals.begin() + residuals.size() / 2, residuals.end());
  const double median_reprojection_px = residuals[residuals.size() / 2];
  r.state0 = gtsam::NavState(fit.result.at<gtsam::Pose3>(X(0)), fit.result.at<gtsam::Vector3>(V(0)));
  r.bias = fit.result.at<gtsam::imuBias::ConstantBias>(B(0));
  r.detail = "speed " + significant(r.state0.velocity().norm(), 3) + " +- " +
             significant(std::sqrt(velocity_cov.trace()), 3) + " m/s, |b_a| " +
             significant(r.bias.accelerometer().norm(), 3) + " m/s^2, |b_g| " +
             significant(r.bias.gyroscope().norm(), 3) + " rad/s from " + std::to_string(w.n()) + " keyframes over " +
             significant(nsToSeconds(w.kfs.back()->t_ns - w.kfs[0]->t_ns), 3) + " s, " +
             std::to_string(fit.n_landmarks) + " landmarks (" + std::to_string(fit.projections.size()) + " views), " +
             std::to_string(n_depth) + " depths, median reprojection " + significant(median_reprojection_px, 3) +
             " px, " + std::to_string(fit.iterations) + " iterations";
  if (median_reprojection_px > kMaxMedianResidualSigmas * opt.pixel_sigma_px) {
    r.detail = "poor fit: " + r.detail;
    return r;
  }
  r.ok = true;
  return r;
}

MonoAlignmentResult failed(const std::string& why) {
  MonoAlignmentResult r;
  r.detail = why;
  return r;
}

}  // namespace

MonoAlignmentResult alignMonoStart(const MonoAlignmentInputs& in, const EstimatorOptions& opt,
                                   const ImuNoiseOptions& imu_noise, const RigGeometry& rig) {
  const CameraGeometry& cam = rig.cameras.at(0);
  Window w;
  Travel travel;
  if (std::string why = selectKeyframes(*in.frames, opt, &w); !why.empty()) return failed(why);
  if (std::string why = integrateWindow(in, opt, imu_noise, &w); !why.empty()) return failed(why);
  if (std::string why = directionOfTravel(w, cam.T_b_c.rotation(), &travel); !why.empty()) return failed(why);
  const std::vector<gtsam::NavState> states = startStates(w, travel, cam.T_b_c);
  gtsam::Values start;
  for (int k = 0; k < w.n(); ++k) {
    start.insert(X(k), states[k].pose());
    start.insert(V(k), gtsam::Vector3(states[k].velocity()));
    start.insert(B(k), gtsam::imuBias::ConstantBias());
  }
  int n_depth = 0;
  const gtsam::NonlinearFactorGraph inertial = inertialGraph(in, opt, rig, w, states, &start, &n_depth);
  Fit fit;
  if (std::string why = fitTwice(in, opt, cam, w, inertial, start, &fit); !why.empty()) return failed(why);
  return summarise(opt, w, fit, n_depth);
}

}  // namespace hvio::backend
