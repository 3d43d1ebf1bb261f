// The estimator's local map (estimator.map_reuse; docs/estimator.md, "Map reuse"): landmarks
// that left the fixed-lag window keep their world position, its covariance when they left (the
// information of the landmark's own factors, the window held) and their descriptor. A feature that sees one again (a
// track that outlived the window, a track lost and re-detected, an overlapping lane) is matched to it by descriptor
// near where the predicted pose projects it, and the landmark re-enters the smoother with that covariance as its prior,
// as ORB-SLAM's local map re-finds points a sliding window would have forgotten.
#pragma once

#include <gtsam/geometry/Point2.h>
#include <gtsam/geometry/Point3.h>

#include <algorithm>
#include <cstdint>
#include <functional>
#include <optional>
#include <set>
#include <unordered_map>
#include <utility>
#include <vector>

#include "hvio/core/conventions.h"
#include "hvio/core/features.h"

namespace hvio::backend {

struct MapLandmark {
  gtsam::Point3 p_w{0, 0, 0};
  gtsam::Matrix3 cov_w = gtsam::Matrix3::Identity();  ///< covariance of p_w when it left, m^2
  FeatureDescriptor descriptor{};
  TimeNs t_left_ns = 0;    ///< when it (last) left the window
  int n_views = 0;         ///< keyframe views it had then
  bool in_window = false;  ///< re-found: a smoother landmark again, not matched a second time
};

/// What a feature must satisfy to be taken as a map landmark.
struct MapMatchGates {
  double radius_px = 10;      ///< from the map landmark's projection at the predicted pose
  int max_hamming_bits = 50;  ///< of 256
  double ratio = 0.8;         ///< best distance < ratio x the second best's (another point)
};

/// A landmark a feature may be matched to: a map entry (in_window false) or a smoother landmark
/// no track sees in this frame (in_window true: a track lost and re-detected within the window).
struct MapCandidate {
  std::uint64_t id = 0;  ///< map entry id, or the smoother's landmark index
  bool in_window = false;
  gtsam::Point2 px{0, 0};  ///< projection at the predicted pose, left camera
  gtsam::Point3 p_w{0, 0, 0};
  FeatureDescriptor descriptor{};
  bool taken = false;  ///< matched by an earlier feature of this frame
};

/// The candidates of one frame, bucketed by pixel cells of the search radius.
class CandidateView {
 public:
  explicit CandidateView(double radius_px) : cell_px_(std::max(1.0, radius_px)) {}
  void add(const MapCandidate& c);
  /// The candidate within gates.radius_px of `px_measured` with the nearest descriptor, if within
  /// max_hamming_bits and clearly nearer than the best candidate more than a few cm from it (two
  /// candidates of one point do not refuse each other); taken ones are skipped.
  std::optional<size_t> match(const FeatureDescriptor& d, const gtsam::Point2& px_measured,
                              const MapMatchGates& gates) const;
  MapCandidate& at(size_t i) { return candidates_[i]; }
  bool empty() const { return candidates_.empty(); }

 private:
  std::int64_t cellOf(const gtsam::Point2& px, int du, int dv) const;
  double cell_px_;
  std::vector<MapCandidate> candidates_;
  std::unordered_map<std::int64_t, std::vector<size_t>> cells_;
};

class LocalMap {
 public:
  /// At most `capacity` entries not in the window: beyond it, the one that left longest ago goes.
  explicit LocalMap(int capacity) : capacity_(static_cast<size_t>(capacity)) {}

  /// A landmark that left the window; returns its entry id.
  std::uint64_t add(const MapLandmark& m);
  /// Entry `id` (a re-found landmark) left the window again: its new estimate, released.
  void update(std::uint64_t id, const MapLandmark& m);
  /// Entry `id` is in the window again (re-found).
  void take(std::uint64_t id);
  /// Entry `id` is free again without a new estimate (its landmark left unseen, or the smoother
  /// restarted).
  void release(std::uint64_t id);
  void releaseAll();
  const MapLandmark& at(std::uint64_t id) const { return entries_.at(id); }
  size_t size() const { return entries_.size(); }

  using Projection = std::function<std::optional<gtsam::Point2>(const gtsam::Point3& p_w)>;
  /// Adds the entries not in the window that `project` puts in the image to `view`.
  void addInView(const Projection& project, CandidateView* view) const;

 private:
  void evict();
  std::unordered_map<std::uint64_t, MapLandmark> entries_;
  std::set<std::pair<TimeNs, std::uint64_t>> free_by_age_;  // entries not in the window, oldest first
  std::uint64_t next_id_ = 0;
  size_t capacity_;
};

}  // namespace hvio::backend
