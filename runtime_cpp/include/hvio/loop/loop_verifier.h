// Geometric verification of a loop candidate (docs/loop_closure.md): the query's corners
// matched to the candidate's stereo points, PnP RANSAC with a minimum inlier count, then the
// gates against odometry: the loop's roll and pitch must agree with gravity (both poses' tilt is
// held by the IMU), its yaw and translation with the drift odometry can have accumulated over
// the path flown between the two keyframes. Repetitive texture gives PnP solutions that are
// consistent in themselves but put the vehicle a tile or a lane off: the gates refuse those.
#pragma once

#include <string>

#include <gtsam/geometry/Pose3.h>

#include "hvio/loop/keyframe_features.h"
#include "hvio/loop/loop_options.h"

namespace hvio::loop {

struct LoopCheck {
  bool ok = false;
  std::string reason;  ///< why not, when !ok: "matches", "inliers", "tilt", "yaw", "translation"
  std::string detail;  ///< the figures behind the reason
  int matches = 0, inliers = 0;
  gtsam::Pose3 T_query_match;  ///< the match's body in the query's body frame, measured
};

/// PnP RANSAC (ransac_px on the left camera) of the query's corners on the match's points;
/// `pairs` from matchToPoints(query, match).
LoopCheck verifyGeometry(const KeyframeFeatures& query, const KeyframeFeatures& match,
                         const std::vector<std::pair<int, int>>& pairs, const gtsam::Pose3& T_b_c0, double fx_px,
                         const LoopOptions& options);

/// What a measured loop says odometry got wrong, in the world frame at the query.
struct LoopDisagreement {
  double tilt_deg = 0, yaw_deg = 0, translation_m = 0;
};
LoopDisagreement disagreement(const gtsam::Pose3& T_w_query, const gtsam::Pose3& T_w_match,
                              const gtsam::Pose3& T_query_match);

/// The inertial and odometry gates on `check` (geometrically verified): path_m is the odometry
/// path between the two keyframes. Sets ok = false with the reason when a gate fails.
void gateAgainstOdometry(const gtsam::Pose3& T_w_query, const gtsam::Pose3& T_w_match, double path_m,
                         const LoopOptions& options, LoopCheck* check);

}  // namespace hvio::loop
