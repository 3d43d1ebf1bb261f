#include "hvio/backend/mono_alignment.h"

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
// where the heave's looming, the pressure sensor and the IMU put it (the synthetic test starts at
// 0.3 for 0.83 m/s; its output gives the iterations). Starting at the speed whose IMU-predicted
// heave best fits the pressure converged faster there, but on harbor_turbid seed 5 it started at
// a speed at which the window's tracks did not triangulate.
constexpr double kSpeedGuessMps = 0.3;
constexpr int kMaxIterations = 100;
// A loose prior on the start velocity: the window, not the prior, decides it.
constexpr double kVelocityPriorSigmaMps = 2.0;

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(3);
  os << v;
  return os.str();
}

MonoAlignmentResult failed(const std::string& why) {
  MonoAlignmentResult r;
  r.detail = why;
  return r;
}

gtsam::Vector3 ray(const cv::Point2f& xn) { return gtsam::Vector3(xn.x, xn.y, 1.0).normalized(); }

}  // namespace

MonoAlignmentResult alignMonoStart(const MonoAlignmentInputs& in, const EstimatorOptions& opt,
                                   const ImuNoiseOptions& imu_noise, const RigGeometry& rig) {
  const auto& frames = *in.frames;
  const CameraGeometry& cam = rig.cameras.at(0);
  const gtsam::Pose3 T_b_c = cam.T_b_c;
  const gtsam::Cal3_S2::shared_ptr K(new gtsam::Cal3_S2(cam.fx, cam.fy, 0.0, cam.cx, cam.cy));

  // 1. Keyframes of the window: its first frame (where the fit's start state holds, and the
  // smoother starts), then frames with features kKeyframeSpacingS apart.
  std::vector<const FrameFeatures*> kfs{&frames.front()};
  for (const auto& f : frames) {
    if (static_cast<int>(f.obs.size()) < opt.min_features) continue;
    if (nsToSeconds(f.t_ns - kfs.back()->t_ns) >= kKeyframeSpacingS - 1e-6) kfs.push_back(&f);
  }
  if (static_cast<int>(kfs.size()) < kMinKeyframes) {
    return failed("only " + std::to_string(kfs.size()) + " frames with " + std::to_string(opt.min_features) +
                  "+ features in the window");
  }
  const int n = static_cast<int>(kfs.size());

  // 2. IMU between keyframes (zero bias: the fit estimates it) and the gyro's rotations.
  std::vector<PreintegrationResult> pims;
  try {
    for (int k = 1; k < n; ++k) {
      pims.push_back(preintegrate(*in.imu, kfs[k - 1]->t_ns, kfs[k]->t_ns, imu_noise, gtsam::imuBias::ConstantBias(),
                                  secondsToNs(opt.max_imu_gap_s)));
    }
  } catch (const InputError& e) {
    return failed(std::string("IMU in the window: ") + e.what());
  }
  std::vector<gtsam::Rot3> R_w_b(n);
  R_w_b[0] = in.R_w_b0;
  for (int k = 1; k < n; ++k) R_w_b[k] = R_w_b[k - 1] * pims[k - 1].delta_R;

  // Tracks: id -> (keyframe, observation).
  std::map<std::int64_t, std::vector<std::pair<int, const FeatureObs*>>> tracks;
  for (int k = 0; k < n; ++k) {
    for (const auto& o : kfs[k]->obs) {
      if (o.track_id >= 0) tracks[o.track_id].push_back({k, &o});
    }
  }

  // 3. Direction of travel of the camera between the first and the last keyframe sharing
  // enough tracks: with the rotations known, each common track gives (r_a x r_b) . t = 0.
  const gtsam::Rot3 R_b_c = T_b_c.rotation();
  int k_last = -1;
  std::vector<std::pair<gtsam::Vector3, gtsam::Vector3>> pairs;  // world rays in k=0 and k_last
  for (int k = n - 1; k > 0 && k_last < 0; --k) {
    pairs.clear();
    for (const auto& [id, obs] : tracks) {
      if (obs.front().first != 0) continue;
      for (const auto& [kk, o] : obs) {
        if (kk != k) continue;
        pairs.push_back({(R_w_b[0] * R_b_c).matrix() * ray(obs.front().second->xn0),
                         (R_w_b[k] * R_b_c).matrix() * ray(o->xn0)});
      }
    }
    if (static_cast<int>(pairs.size()) >= kMinTracks) k_last = k;
  }
  if (k_last < 0) return failed("fewer than " + std::to_string(kMinTracks) + " tracks span the window");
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
    return failed("median parallax " + fmt(median_parallax * 180.0 / M_PI) + " deg over " +
                  fmt(nsToSeconds(kfs[k_last]->t_ns - kfs[0]->t_ns)) + " s (at rest?)");
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(N, Eigen::ComputeFullV);
  gtsam::Vector3 dir_w = svd.matrixV().col(2);
  // Sign: the rays must meet in front of both cameras (s r_a - u r_b = t with s, u > 0).
  int in_front = 0;
  for (const auto& [ra, rb] : pairs) {
    Eigen::Matrix<double, 3, 2> A;
    A << ra, -rb;
    const Eigen::Vector2d su = A.colPivHouseholderQr().solve(dir_w);
    in_front += (su(0) > 0 && su(1) > 0) ? 1 : ((su(0) < 0 && su(1) < 0) ? -1 : 0);
  }
  if (in_front < 0) dir_w = -dir_w;

  // 4. Start of the fit: states from the IMU with the start velocity chosen so that the
  // displacement to k_last points along the tracks' direction.
  const double T_s = nsToSeconds(kfs[k_last]->t_ns - kfs[0]->t_ns);
  auto integrate = [&](const gtsam::Vector3& v0, std::vector<gtsam::NavState>* states) {
    states->assign(1, gtsam::NavState(R_w_b[0], gtsam::Point3(0, 0, 0), v0));
    for (int k = 1; k < n; ++k) states->push_back(pims[k - 1].pim.predict(states->back(), gtsam::imuBias::ConstantBias()));
  };
  std::vector<gtsam::NavState> states;
  integrate(gtsam::Vector3::Zero(), &states);
  // Camera-centre displacement from the IMU alone (v0 = 0), lever arm included.
  const gtsam::Vector3 c_imu = states[k_last].pose().compose(T_b_c).translation() - states[0].pose().compose(T_b_c).translation();
  integrate((kSpeedGuessMps * T_s * dir_w - c_imu) / T_s, &states);
  // Measured depths at the keyframes (the surface's height is where the first one puts it).
  std::vector<std::optional<double>> depth(n);
  std::optional<double> z_ref;
  if (opt.use_depth && in.depth_at) {
    for (int k = 0; k < n; ++k) {
      depth[k] = in.depth_at(kfs[k]->t_ns);
      if (depth[k] && !z_ref) z_ref = states[k].pose().transformFrom(rig.pressure_lever_arm_b).z() + *depth[k];
    }
  }

  // 5. What does not depend on the landmarks: gauge (position, yaw), tilt as the accelerometer
  // gave it, a loose velocity, the estimator's bias priors; IMU between keyframes; depth at each.
  // With depth, the surface height z_ref (from the first reading, noise and all) sets the vertical
  // gauge and the first pose's height is left to all the readings: pinned, that one reading's
  // noise offsets every vertical displacement of the window (synthetic test: start speed 4.5 %
  // low pinned, 2 % high free).
  gtsam::NonlinearFactorGraph inertial;
  inertial.addPrior(X(0), states[0].pose(),
                    worldFramePosePrior(R_w_b[0], gtsam::Vector3(0.05 * 0.05, 0.05 * 0.05, 1e-8),
                                        gtsam::Vector3(1e-8, 1e-8, z_ref ? 1.0 : 1e-8)));
  inertial.addPrior(V(0), gtsam::Vector3(states[0].velocity()),
                    gtsam::noiseModel::Isotropic::Sigma(3, kVelocityPriorSigmaMps));
  inertial.addPrior(B(0), gtsam::imuBias::ConstantBias(), startBiasPrior(opt));
  for (int k = 1; k < n; ++k) {
    inertial.emplace_shared<gtsam::CombinedImuFactor>(X(k - 1), V(k - 1), X(k), V(k), B(k - 1), B(k), pims[k - 1].pim);
  }
  int n_depth = 0;
  for (int k = 0; k < n; ++k) {
    if (!depth[k]) continue;
    inertial.emplace_shared<DepthFactor>(X(k), *depth[k], *z_ref, rig.pressure_lever_arm_b,
                                         gtsam::noiseModel::Isotropic::Sigma(1, opt.depth_sigma_m));
    ++n_depth;
  }

  // 6. Landmarks (tracks with min_track_observations views and parallax) triangulated at the
  // start's poses, and Levenberg-Marquardt. Twice: the first start's rotations carry the gyro
  // bias, so some tracks fail the gates and only triangulate at the first fit's poses (synthetic
  // test, 5.4 mrad/s: 47 landmarks at the start, 179 at the fit).
  struct Fit {
    gtsam::NonlinearFactorGraph graph;
    gtsam::Values result;
    std::vector<ProjectionFactor::shared_ptr> projections;
    int n_landmarks = 0;
    size_t iterations = 0;
  };
  std::optional<Fit> fit;
  gtsam::Values start;
  for (int k = 0; k < n; ++k) {
    start.insert(X(k), states[k].pose());
    start.insert(V(k), gtsam::Vector3(states[k].velocity()));
    start.insert(B(k), gtsam::imuBias::ConstantBias());
  }
  for (int pass = 0; pass < 2; ++pass) {
    Fit f;
    gtsam::Values values = start;
    for (const auto& [id, obs] : tracks) {
      if (static_cast<int>(obs.size()) < std::max(3, opt.min_track_observations)) continue;
      MonoCameraSet cams;
      gtsam::Point2Vector px;
      for (const auto& [k, o] : obs) {
        cams.emplace_back(start.at<gtsam::Pose3>(X(k)).compose(T_b_c), *K);
        px.emplace_back(cam.fx * o->xn0.x + cam.cx, cam.fy * o->xn0.y + cam.cy);
      }
      const auto p_w = triangulateTrack(cams, px, opt.min_depth_m, opt.max_depth_m, opt.max_reprojection_px);
      if (!p_w) continue;
      values.insert(L(f.n_landmarks), *p_w);
      for (size_t i = 0; i < obs.size(); ++i) {
        f.projections.emplace_back(new ProjectionFactor(px[i], in.pixel_noise(obs[i].second->weight), X(obs[i].first),
                                                        L(f.n_landmarks), K, T_b_c));
        f.graph.push_back(f.projections.back());
      }
      ++f.n_landmarks;
    }
    if (f.n_landmarks < kMinTracks) {
      if (fit) break;  // keep the first fit
      return failed("only " + std::to_string(f.n_landmarks) + " landmarks triangulate in the window");
    }
    f.graph.push_back(inertial);  // after the projections: the order the README figures were measured with
    try {
      gtsam::LevenbergMarquardtParams lm;
      lm.setMaxIterations(kMaxIterations);
      lm.setRelativeErrorTol(1e-6);
      gtsam::LevenbergMarquardtOptimizer solver(f.graph, values, lm);
      f.result = solver.optimize();
      f.iterations = solver.iterations() + (fit ? fit->iterations : 0);
    } catch (const std::exception& e) {
      std::string why = e.what();
      std::replace(why.begin(), why.end(), '\n', ' ');
      return failed("solver: " + why.substr(0, 160));
    }
    // The next pass starts from this fit's keyframe states (its landmarks are triangulated anew).
    for (int k = 0; k < n; ++k) {
      start.update(X(k), f.result.at<gtsam::Pose3>(X(k)));
      start.update(V(k), f.result.at<gtsam::Vector3>(V(k)));
      start.update(B(k), f.result.at<gtsam::imuBias::ConstantBias>(B(k)));
    }
    fit = std::move(f);
  }

  // 7. The start state and a summary for run.json (the speed's 1-sigma from the fit's marginal).
  gtsam::Matrix3 velocity_cov;
  try {
    velocity_cov = gtsam::Marginals(fit->graph, fit->result).marginalCovariance(V(0));
  } catch (const std::exception& e) {
    return failed(std::string("no marginal of the start velocity: ") + e.what());
  }
  std::vector<double> residuals;
  for (const auto& p : fit->projections) residuals.push_back(p->unwhitenedError(fit->result).norm());
  std::nth_element(residuals.begin(), residuals.begin() + residuals.size() / 2, residuals.end());
  const double median_reprojection_px = residuals[residuals.size() / 2];

  MonoAlignmentResult r;
  r.state0 = gtsam::NavState(fit->result.at<gtsam::Pose3>(X(0)), fit->result.at<gtsam::Vector3>(V(0)));
  r.bias = fit->result.at<gtsam::imuBias::ConstantBias>(B(0));
  r.detail = "speed " + fmt(r.state0.velocity().norm()) + " +- " + fmt(std::sqrt(velocity_cov.trace())) +
             " m/s, |b_a| " + fmt(r.bias.accelerometer().norm()) + " m/s^2, |b_g| " + fmt(r.bias.gyroscope().norm()) +
             " rad/s from " + std::to_string(n) + " keyframes over " +
             fmt(nsToSeconds(kfs.back()->t_ns - kfs[0]->t_ns)) + " s, " + std::to_string(fit->n_landmarks) +
             " landmarks (" + std::to_string(fit->projections.size()) + " views), " + std::to_string(n_depth) +
             " depths, median reprojection " + fmt(median_reprojection_px) + " px, " +
             std::to_string(fit->iterations) + " iterations";
  if (median_reprojection_px > 2.0 * opt.pixel_sigma_px) return failed("poor fit: " + r.detail);
  r.ok = true;
  return r;
}

}  // namespace hvio::backend
