#include "hvio/loop/loop_options.h"

namespace hvio::loop {

const options::Table<LoopOptions>& LoopOptions::table() {
  using namespace options;
  using L = LoopOptions;
  // clang-format off
  static const Table<L> rows = {
      flag("enabled", &L::enabled, "loop closure in its own thread (stereo rigs; mono: not run)"),
      number("orb_features", &L::orb_features, Bounds::atLeast(50), "ORB corners per image of a database keyframe"),
      number("min_node_spacing_m", &L::min_node_spacing_m, Bounds::positive(), "a pose-graph node each time odometry moved this far, m"),
      number("min_node_interval_s", &L::min_node_interval_s, Bounds::positive(), "... or this long after the last node, s"),
      number("max_depth_m", &L::max_depth_m, Bounds::positive(), "stereo points farther than this are not kept, m"),
      number("stereo_max_residual_px", &L::stereo_max_residual_px, Bounds::positive(), "left-right reprojection residual of a kept stereo point, px"),
      choice("place_recognition", &L::place_recognition, {{PlaceRecognition::Radius, "radius"}, {PlaceRecognition::Bow, "bow"}}, "loop candidates: near the odometry position (radius) or by appearance anywhere (bow: bag of words)"),
      text("vocabulary", &L::vocabulary, "bow: vocabulary file (hvio train vocabulary); empty: models/vocabulary/orb_k10_l4.bow of the source tree"),
      number("bow_min_ratio", &L::bow_min_ratio, Bounds::closed(0, 10), "bow: a candidate's score at least this x the query's score against the previous node"),
      number("min_age_s", &L::min_age_s, Bounds::positive(), "a loop candidate is at least this much older than the query, s"),
      number("search_radius_m", &L::search_radius_m, Bounds::positive(), "candidates within this of the query's odometry position, m, ..."),
      number("search_drift_fraction", &L::search_drift_fraction, Bounds::atLeast(0), "... + this x the path flown between them"),
      number("max_candidates", &L::max_candidates, Bounds::atLeast(1), "best-scored candidates verified per query"),
      number("min_score", &L::min_score, Bounds::closed(0, 1), "candidate score (fraction of query corners matched) to verify it"),
      number("min_inliers", &L::min_inliers, Bounds::atLeast(6), "PnP RANSAC inliers of a verified loop"),
      number("ransac_px", &L::ransac_px, Bounds::positive(), "PnP inlier threshold, px"),
      number("gate_translation_m", &L::gate_translation_m, Bounds::positive(), "loop vs odometry: translation within this, m, ..."),
      number("gate_translation_fraction", &L::gate_translation_fraction, Bounds::atLeast(0), "... + this x the path between the keyframes"),
      number("gate_yaw_deg", &L::gate_yaw_deg, Bounds::positive(), "loop vs odometry: yaw within this, deg, ..."),
      number("gate_yaw_deg_per_m", &L::gate_yaw_deg_per_m, Bounds::atLeast(0), "... + this x the path between the keyframes, deg/m"),
      number("gate_tilt_deg", &L::gate_tilt_deg, Bounds::positive(), "loop vs odometry: roll/pitch (gravity) within this, deg"),
      number("consistent_detections", &L::consistent_detections, Bounds::atLeast(1), "consecutive mutually consistent loops before they are accepted"),
      number("consistency_m", &L::consistency_m, Bounds::positive(), "their drift corrections agree within this, m"),
      number("odometry_sigma_fraction", &L::odometry_sigma_fraction, Bounds::positive(), "pose graph: odometry translation sigma per metre flown"),
      number("odometry_sigma_deg_per_m", &L::odometry_sigma_deg_per_m, Bounds::positive(), "pose graph: odometry rotation sigma per metre flown, deg"),
      number("tilt_sigma_deg", &L::tilt_sigma_deg, Bounds::positive(), "pose graph: roll/pitch prior per node from the inertial estimate, deg"),
      number("loop_sigma_m", &L::loop_sigma_m, Bounds::positive(), "pose graph: loop edge translation sigma, m"),
      number("loop_sigma_deg", &L::loop_sigma_deg, Bounds::positive(), "pose graph: loop edge rotation sigma, deg"),
      number("loop_huber_k", &L::loop_huber_k, Bounds::atLeast(0), "pose graph: Huber threshold of loop edges, in sigmas; 0: none (the gates refuse outliers)"),
      number("queue_capacity", &L::queue_capacity, Bounds::atLeast(1), "keyframes waiting for the loop thread with images; beyond, pose only"),
  };
  // clang-format on
  return rows;
}

}  // namespace hvio::loop
