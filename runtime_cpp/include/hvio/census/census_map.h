// The census's map of animals (docs/census.md, method.md §2 and M6), without threads: each
// box of a census frame is back-projected to a 3D point with a covariance (stereo points inside
// the box, else map landmarks inside the box, else the local seabed plane fitted to the map's
// landmarks; the method is kept per observation), continued as a short-term 2D track (the
// track's point projected by the VIO pose predicts its box; greedy assignment on IoU and a
// Mahalanobis gate), and at the end each track is moved with the keyframes that saw it (M6)
// and tracks are merged in 3D by class, position and uncertainty.
#pragma once

#include <gtsam/geometry/Pose3.h>

#include <array>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hvio/census/census_options.h"
#include "hvio/core/messages.h"
#include "hvio/frontend/camera_model.h"

namespace hvio::census {

enum class DepthMethod { kStereo = 0, kLandmarks = 1, kPlane = 2 };
const char* toString(DepthMethod method);

/// A box of a census frame, from the detector or the simulator's annotations.
struct CensusBox {
  int class_id = 0;
  float score = 1.f;
  std::array<float, 4> box_px{};  ///< x0, y0, x1, y1 in the original image's pixels
};

/// A stereo point of the frame: its left pixel and its position in the left camera frame.
struct StereoPoint {
  cv::Point2f uv0;
  Eigen::Vector3d p_c;
};

/// What the census knows of one keyframe when it looks at it.
struct CensusFrame {
  TimeNs t_ns = 0;
  gtsam::Pose3 T_w_b;                        ///< live (odometry) pose
  std::vector<StereoPoint> stereo;           ///< this frame's stereo matches
  std::vector<Eigen::Vector3d> landmarks_w;  ///< the map's landmarks at the time
};

struct Observation {
  TimeNs t_ns = 0;
  int frame = 0;  ///< index into the census frames
  Eigen::Vector3d p_w;
  Eigen::Matrix3d cov_w;
  double length_m = 0;
  DepthMethod method = DepthMethod::kPlane;
};

struct Track {
  int id = 0;
  int class_id = 0;
  std::vector<Observation> obs;
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();  ///< information-weighted mean of obs
  Eigen::Matrix3d cov_w = Eigen::Matrix3d::Identity();
  std::array<float, 4> last_box{};
};

/// One counted animal.
struct Animal {
  int id = 0;
  int class_id = 0;
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov_w = Eigen::Matrix3d::Identity();
  double length_m = 0;
  int observations = 0;
  TimeNs first_seen_ns = 0, last_seen_ns = 0;
  DepthMethod depth_method = DepthMethod::kPlane;  ///< the method of most of its observations
  std::vector<int> frames;                         ///< the census frames (keyframes) that saw it
};

/// Keyframe corrections after loop closure: T_map_odom of the latest node at or before t (the
/// same rule as trajectory_optimised.tum).
struct Corrections {
  std::vector<std::pair<TimeNs, gtsam::Pose3>> nodes;  ///< sorted by time
  gtsam::Pose3 at(TimeNs t_ns) const;
};

struct CensusCounts {
  int frames = 0, boxes = 0, boxes_used = 0, tracks = 0;
  int skipped_small = 0, skipped_border = 0, skipped_no_depth = 0, skipped_score = 0;
  std::map<std::string, int> depth_methods;
};

class CensusMap {
 public:
  CensusMap(const CensusOptions& options, const frontend::CameraModel& left);

  /// Back-projects and tracks the boxes of one census frame (in time order).
  void addFrame(const CensusFrame& frame, const std::vector<CensusBox>& boxes);
  /// The animals: every track moved by M6 with `corrections` (when deform_on_loop), then
  /// merged in 3D; animals seen fewer than min_observations times are left out.
  std::vector<Animal> animals(const Corrections& corrections) const;

  const std::vector<Track>& tracks() const { return tracks_; }
  const std::vector<CensusFrame>& frames() const { return frames_; }
  const CensusCounts& counts() const { return counts_; }
  /// Each census frame's footprint on the seabed (odometry frame, xy), for the coverage area.
  const std::vector<std::vector<Eigen::Vector2d>>& footprints() const { return footprints_w_; }

  /// Exposed for tests: a box back-projected from `frame` (false: no depth).
  bool backProject(const CensusFrame& frame, const CensusBox& box, Observation* out) const;
  /// Exposed for tests: M6 for one point seen from `frames`.
  Eigen::Vector3d deform(const Eigen::Vector3d& p_w, const std::vector<int>& frames,
                         const Corrections& corrections) const;

 private:
  bool depthFromStereo(const CensusFrame& f, const CensusBox& b, double* z, double* spread) const;
  bool depthFromLandmarks(const CensusFrame& f, const CensusBox& b, double* z, double* spread) const;
  bool depthFromPlane(const CensusFrame& f, const Eigen::Vector3d& ray_c, double* z, double* spread) const;
  std::array<float, 4> predictBox(const Track& t, const gtsam::Pose3& T_w_c) const;
  void associate(int frame, const gtsam::Pose3& T_w_c, std::vector<std::pair<CensusBox, Observation>>& dets);
  void addObservation(Track& t, const Observation& o, const CensusBox& b);
  std::vector<Eigen::Vector2d> footprint(const gtsam::Pose3& T_w_c, double floor_z) const;

  CensusOptions o_;
  frontend::CameraModel cam_;
  gtsam::Pose3 T_b_c_;
  std::vector<CensusFrame> frames_;  // landmarks_w and stereo are dropped once used (memory)
  std::vector<std::vector<Eigen::Vector2d>> footprints_w_;
  double floor_z_ = 0;  // the last floor height found (a view without landmarks keeps it)
  std::vector<Track> tracks_;
  std::vector<int> active_;  // indices of tracks still followed in 2D
  CensusCounts counts_;
};

}  // namespace hvio::census
