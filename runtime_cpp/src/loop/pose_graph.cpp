#include "hvio/loop/pose_graph.h"

#include <gtsam/inference/Symbol.h>
#include <gtsam/navigation/AttitudeFactor.h>
#include <gtsam/nonlinear/LevenbergMarquardtOptimizer.h>
#include <gtsam/slam/BetweenFactor.h>
#include <gtsam/slam/PriorFactor.h>

#include <algorithm>
#include <cmath>

namespace hvio::loop {

namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr double kMinSigmaM = 1e-3, kMinSigmaRad = 1e-4;  // odometry is never exact
constexpr int kMaxIterations = 30;

gtsam::Key node(int i) { return gtsam::Symbol('x', static_cast<std::uint64_t>(i)); }

}  // namespace

PoseGraph::PoseGraph(const LoopOptions& options) : o_(options) {}

int PoseGraph::addNode(TimeNs t_ns, const gtsam::Pose3& T_w_b, double path_m) {
  const int i = size();
  t_ns_.push_back(t_ns);
  odom_.push_back(T_w_b);
  if (i == 0) {
    // The first node is the gauge: the map frame is the odometry's world frame there.
    graph_.emplace_shared<gtsam::PriorFactor<gtsam::Pose3>>(node(0), T_w_b,
                                                            gtsam::noiseModel::Isotropic::Sigma(6, 1e-6));
    estimate_.insert(node(0), T_w_b);
  } else {
    const double d = std::max(0.0, path_m);
    const double s_t = std::max(kMinSigmaM, o_.odometry_sigma_fraction * d);
    const double s_r = std::max(kMinSigmaRad, o_.odometry_sigma_deg_per_m * kDegToRad * d);
    gtsam::Vector6 sigmas;
    sigmas << s_r, s_r, s_r, s_t, s_t, s_t;  // Pose3 tangent: rotation first
    graph_.emplace_shared<gtsam::BetweenFactor<gtsam::Pose3>>(node(i - 1), node(i), odom_[i - 1].between(T_w_b),
                                                              gtsam::noiseModel::Diagonal::Sigmas(sigmas));
    estimate_.insert(node(i), correction(i - 1) * T_w_b);
  }
  // Roll and pitch as the inertial estimate has them: the body's up direction in the world.
  const gtsam::Unit3 up_b(T_w_b.rotation().transpose() * gtsam::Vector3(0, 0, 1));
  graph_.emplace_shared<gtsam::Pose3AttitudeFactor>(
      node(i), gtsam::Unit3(0, 0, 1), gtsam::noiseModel::Isotropic::Sigma(2, o_.tilt_sigma_deg * kDegToRad), up_b);
  return i;
}

void PoseGraph::addLoop(int query, int match, const gtsam::Pose3& T_query_match) {
  gtsam::Vector6 sigmas;
  const double s_r = o_.loop_sigma_deg * kDegToRad;
  sigmas << s_r, s_r, s_r, o_.loop_sigma_m, o_.loop_sigma_m, o_.loop_sigma_m;
  // A kernel on the loop's own sigma also shortens true loops after a long drift (their residual is
  // many loop sigmas, though within odometry's): off by default, the gates refuse outliers before.
  gtsam::SharedNoiseModel model = gtsam::noiseModel::Diagonal::Sigmas(sigmas);
  if (o_.loop_huber_k > 0) {
    model = gtsam::noiseModel::Robust::Create(gtsam::noiseModel::mEstimator::Huber::Create(o_.loop_huber_k), model);
  }
  graph_.emplace_shared<gtsam::BetweenFactor<gtsam::Pose3>>(node(query), node(match), T_query_match, model);
  ++n_loops_;
}

bool PoseGraph::optimise() {
  if (n_loops_ == 0) return true;  // odometry alone: the estimate is the odometry
  try {
    gtsam::LevenbergMarquardtParams params;
    params.maxIterations = kMaxIterations;
    estimate_ = gtsam::LevenbergMarquardtOptimizer(graph_, estimate_, params).optimize();
    return true;
  } catch (const std::exception&) {
    return false;  // an indeterminate system: keep the last estimate
  }
}

gtsam::Pose3 PoseGraph::estimate(int i) const { return estimate_.at<gtsam::Pose3>(node(i)); }

}  // namespace hvio::loop
