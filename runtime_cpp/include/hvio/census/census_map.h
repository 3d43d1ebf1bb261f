// The census's map of animals (docs/census.md, method.md §2 and M6), without threads: each
// box of a census frame is back-projected to a 3D point with a covariance (stereo points inside
// the box, else map landmarks inside the box, else the local seabed plane fitted to the map's
// landmarks; the method is kept per observation), continued as a short-term 2D track (the
// track's point projected by the VIO pose predicts its box; greedy assignment on IoU and a
// Mahalanobis gate); ended tracks are compacted and merged in 3D by class, position and
// uncertainty every merge_interval_s, and again, after moving with the keyframes that saw them
// (M6), whenever loop closure corrects the keyframes and at the end. Storage is bounded: per
// track a fused point and thinned samples, per animal at most max_cluster_members tracks.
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
  int frame = 0;  ///< index of the census frame
  Eigen::Vector3d p_w;
  Eigen::Matrix3d cov_w;
  double length_m = 0;
  DepthMethod method = DepthMethod::kPlane;
};

/// A uniform sample of at most `cap` of the values pushed: when full, every other one goes and
/// from then on only every stride-th value is kept (bounded storage, the same spread).
template <class T>
class ThinnedSample {
 public:
  void push(const T& v, size_t cap) {
    if (seen_++ % stride_ != 0) return;
    values_.push_back(v);
    if (values_.size() <= cap) return;
    size_t w = 0;
    for (size_t r = 0; r < values_.size(); r += 2) values_[w++] = values_[r];
    values_.resize(w);
    stride_ *= 2;
  }
  const std::vector<T>& values() const { return values_; }
  size_t seen() const { return seen_; }

 private:
  std::vector<T> values_;
  size_t seen_ = 0, stride_ = 1;
};

/// A census frame that saw an animal, kept for M6: its time (which pose-graph node corrects it)
/// and its weight, Gaussian in the camera-animal distance (deform_sigma_m).
struct Anchor {
  TimeNs t_ns = 0;
  double weight = 1;
};

/// Census frames (indices) as sorted runs [first, last]: which frames saw an animal, exactly, in
/// a few numbers (tracks are seen in consecutive frames).
using FrameRuns = std::vector<std::pair<int, int>>;

/// A track followed in 2D now. Bounded: the point is fused as it goes, lengths and anchors are
/// thinned samples (max_track_samples), the frames are runs.
struct Track {
  int id = 0;
  int class_id = 0;
  int observations = 0;
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();  ///< information-weighted mean of the observations
  Eigen::Matrix3d cov_w = Eigen::Matrix3d::Identity();
  std::array<float, 4> last_box{};
  TimeNs first_seen_ns = 0, last_seen_ns = 0;
  std::array<int, 3> methods{};  ///< observations by DepthMethod
  ThinnedSample<float> lengths_m;
  ThinnedSample<std::pair<TimeNs, Eigen::Vector3d>> cameras_w;  ///< (time, camera position) of anchor frames
  FrameRuns frames;
};

/// An ended track, compacted to what merging and M6 need (no per-observation storage).
struct TrackSummary {
  int class_id = 0;
  Eigen::Vector3d p_odom = Eigen::Vector3d::Zero();  ///< information-weighted point, odometry frame
  Eigen::Matrix3d cov = Eigen::Matrix3d::Identity();
  double length_m = 0;  ///< median of its observations' lengths
  int observations = 0;
  TimeNs first_seen_ns = 0, last_seen_ns = 0;
  std::array<int, 3> methods{};
  std::vector<Anchor> anchors;  ///< at most max_track_samples
};

/// An animal being mapped: ended tracks merged; its point in the map frame (M6 of its members
/// with the latest corrections, fused). At most max_cluster_members members: beyond, the two
/// closest in time (nearly the same correction) are folded into one.
struct Cluster {
  int class_id = 0;
  std::vector<TrackSummary> members;
  FrameRuns frames;
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov_w = Eigen::Matrix3d::Identity();
  double length_m = 0;
  int observations = 0;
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
  int merges = 0, placements = 0;  ///< merge passes run, M6 re-placements (one per loop correction)
  int animals_live_at_end = 0;     ///< the live count at the end, before the final solve's corrections
  std::map<std::string, int> depth_methods;
};

/// What the map holds now (the bounded-memory test reads it).
struct CensusStorage {
  size_t active_tracks = 0, clusters = 0, members = 0, anchors = 0, samples = 0, footprints = 0;
};

/// A census frame's seabed footprint (odometry frame, xy) and its time (which correction moves it).
struct Footprint {
  TimeNs t_ns = 0;
  float z_m = 0;  ///< the body's height, the plane the correction moves the polygon on
  std::vector<Eigen::Vector2f> xy_m;
};

class CensusMap {
 public:
  CensusMap(const CensusOptions& options, const frontend::CameraModel& left);

  /// Back-projects and tracks the boxes of one census frame (in time order). Tracks unseen for
  /// track_max_gap_s end and are compacted; every merge_interval_s they are merged.
  void addFrame(const CensusFrame& frame, const std::vector<CensusBox>& boxes);
  /// A loop was accepted: every stored animal moves with its keyframes' new corrections (M6,
  /// when deform_on_loop), then merging is redone.
  void setCorrections(const Corrections& corrections);
  /// The end: all tracks end, M6 with the final corrections, merging; the counted animals.
  std::vector<Animal> finish(const Corrections& corrections);
  /// The animals counted so far (tracks that ended, merged), in the map frame.
  std::vector<Animal> animals() const;

  const CensusCounts& counts() const { return counts_; }
  CensusStorage storage() const;
  /// Each census frame's footprint on the seabed, for the coverage area.
  const std::vector<Footprint>& footprints() const { return footprints_; }
  const Corrections& corrections() const { return corrections_; }

  /// Exposed for tests: a box back-projected from `frame` (false: no depth).
  bool backProject(const CensusFrame& frame, const CensusBox& box, Observation* out) const;
  /// M6 (method.md): p' = sum_k w_k T_w_k' T_w_k^-1 p over the anchors, w_k normalised.
  static Eigen::Vector3d deform(const Eigen::Vector3d& p_w, const std::vector<Anchor>& anchors,
                                const Corrections& corrections);

 private:
  // Back-projection (census_backprojection.cpp).
  bool depthFromStereo(const CensusFrame& f, const CensusBox& b, double* z, double* spread) const;
  bool depthFromLandmarks(const CensusFrame& f, const CensusBox& b, double* z, double* spread) const;
  bool depthFromPlane(const CensusFrame& f, const Eigen::Vector3d& ray_c, double* z, double* spread) const;
  double lengthOnSeabed(const std::array<float, 4>& box, const Eigen::Vector3d& p_c,
                        const Eigen::Matrix3d& R_w_c) const;
  std::vector<Eigen::Vector2f> footprint(const gtsam::Pose3& T_w_c, double floor_z) const;
  void addFootprint(const CensusFrame& frame);
  // Tracking (census_tracking.cpp).
  bool usable(const CensusBox& b);
  std::array<float, 4> predictBox(const Track& t, const gtsam::Pose3& T_w_c) const;
  void associate(const gtsam::Pose3& T_w_c, std::vector<std::pair<CensusBox, Observation>>& dets);
  void addObservation(Track& t, const Observation& o, const CensusBox& b, const Eigen::Vector3d& camera_w);
  void endTracks(TimeNs t_now_ns, bool all);
  TrackSummary summarise(const Track& t) const;
  // Merging and M6 (census_merge.cpp).
  void place(Cluster& c) const;
  void addCluster(TrackSummary s, FrameRuns frames);
  void merge();
  void foldMembers(Cluster& c) const;

  CensusOptions o_;
  frontend::CameraModel cam_;
  gtsam::Pose3 T_b_c_;
  int n_frames_ = 0;
  TimeNs last_merge_ns_ = 0;
  std::vector<Footprint> footprints_;
  double floor_z_ = 0;         // the last floor height found (a view without landmarks keeps it)
  std::vector<Track> active_;  // tracks still followed in 2D
  std::vector<Cluster> clusters_;
  bool unmerged_ = false;  // clusters added or moved since the last merge
  Corrections corrections_;
  CensusCounts counts_;
};

}  // namespace hvio::census
