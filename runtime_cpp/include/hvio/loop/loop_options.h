// Options of loop closure (docs/loop_closure.md): the keyframe database, the candidate search,
// the geometric verification and its gates, the pose graph. Section `loop` of a runtime config;
// each key is a row of table() (loop_options.cpp).
#pragma once

#include <string>

#include "hvio/core/option_table.h"

namespace hvio::loop {

/// How loop candidates are found: near the query's odometry position (within the drift radius),
/// or by appearance anywhere in the database (bag of words, vocabulary.h).
enum class PlaceRecognition { Radius, Bow };

struct LoopOptions {
  bool enabled = false;  ///< off by default: it needs a stereo rig, and a revisit to help
  // Keyframe database.
  int orb_features = 600;               ///< ORB corners per image of a database keyframe
  double min_node_spacing_m = 0.15;     ///< a pose-graph node each time odometry moved this far
  double min_node_interval_s = 1.0;     ///< ... or this long after the last one
  double max_depth_m = 8.0;             ///< stereo points farther than this are not kept
  double stereo_max_residual_px = 1.5;  ///< left-right reprojection residual of a stereo point
  // Candidate search.
  PlaceRecognition place_recognition = PlaceRecognition::Radius;
  std::string vocabulary;               ///< bow: the vocabulary file; empty: the shipped one
  double bow_min_ratio = 0.3;           ///< bow: score / the score against the previous node
  double min_age_s = 15.0;              ///< a candidate is at least this much older than the query
  double search_radius_m = 1.0;         ///< candidates within this + search_drift_fraction x path
  double search_drift_fraction = 0.03;  ///< ... of the path flown between them (odometry drift)
  int max_candidates = 3;               ///< best-scored candidates verified per query
  double min_score = 0.08;              ///< fraction of query corners matched by the ratio test
  // Geometric verification.
  int min_inliers = 30;                     ///< PnP RANSAC inliers
  double ransac_px = 2.0;                   ///< PnP inlier threshold, px
  double gate_translation_m = 0.15;         ///< loop vs odometry: translation within this
  double gate_translation_fraction = 0.02;  ///< ... + this x path between the keyframes
  double gate_yaw_deg = 3.0;                ///< yaw within this + gate_yaw_deg_per_m x path
  double gate_yaw_deg_per_m = 0.05;
  double gate_tilt_deg = 2.0;     ///< roll/pitch of the loop vs gravity (held by the IMU)
  int consistent_detections = 2;  ///< consecutive mutually consistent loops before accepting
  double consistency_m = 0.05;    ///< their drift corrections agree within this
  // Pose graph.
  double odometry_sigma_fraction = 0.01;  ///< odometry edge translation sigma per metre
  double odometry_sigma_deg_per_m = 0.2;  ///< odometry edge rotation sigma per metre
  double tilt_sigma_deg = 0.5;            ///< roll/pitch prior per node (the inertial estimate)
  double loop_sigma_m = 0.02;             ///< loop edge translation sigma
  double loop_sigma_deg = 0.5;            ///< loop edge rotation sigma
  double loop_huber_k = 0.0;              ///< Huber kernel of loop edges, in sigmas; 0: none
  int queue_capacity = 16;                ///< keyframes waiting with images; beyond: pose only

  static const options::Table<LoopOptions>& table();
};

}  // namespace hvio::loop
