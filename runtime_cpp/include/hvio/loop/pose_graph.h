// The loop thread's pose graph (docs/loop_closure.md): one Pose3 node per database keyframe,
// odometry between consecutive nodes (sigmas growing with the path flown between them), a
// roll/pitch prior per node from the inertial estimate (Pose3AttitudeFactor: gravity is
// observable, so a loop may not tilt the trajectory; VINS-Fusion's 4-DoF idea), loop edges under
// an optional Huber kernel, solved by Levenberg-Marquardt from the current estimate. The smoother's
// window is never edited: the graph's answer is a correction T_map_odom.
#pragma once

#include <gtsam/geometry/Pose3.h>
#include <gtsam/nonlinear/NonlinearFactorGraph.h>
#include <gtsam/nonlinear/Values.h>

#include <vector>

#include "hvio/core/conventions.h"
#include "hvio/loop/loop_options.h"

namespace hvio::loop {

class PoseGraph {
 public:
  explicit PoseGraph(const LoopOptions& options);

  /// A node at odometry pose T_w_b, path_m metres of odometry path after the previous node.
  /// Returns its index. Its estimate is the latest correction applied to the odometry.
  int addNode(TimeNs t_ns, const gtsam::Pose3& T_w_b_odom, double path_m);
  /// A loop edge: T_query_match, the match's body in the query's body frame.
  void addLoop(int query, int match, const gtsam::Pose3& T_query_match);
  /// LM from the current estimate; false (estimate kept) if it failed.
  bool optimise();

  int size() const { return static_cast<int>(t_ns_.size()); }
  int loops() const { return n_loops_; }
  TimeNs stamp(int i) const { return t_ns_[i]; }
  const gtsam::Pose3& odometry(int i) const { return odom_[i]; }
  gtsam::Pose3 estimate(int i) const;
  /// T_map_odom at node i: estimate(i) * odometry(i)^-1.
  gtsam::Pose3 correction(int i) const { return estimate(i) * odom_[i].inverse(); }

 private:
  LoopOptions o_;
  std::vector<TimeNs> t_ns_;
  std::vector<gtsam::Pose3> odom_;
  gtsam::NonlinearFactorGraph graph_;
  gtsam::Values estimate_;
  int n_loops_ = 0;
};

}  // namespace hvio::loop
