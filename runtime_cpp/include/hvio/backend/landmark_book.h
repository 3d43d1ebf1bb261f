// The estimator's landmark bookkeeping: which front-end track is which landmark variable L(id),
// how many keyframe views each landmark has, and the left-camera views of tracks that wait for
// parallax before they can be triangulated (mono, or stereo tracks the right camera lost).
#pragma once

#include <gtsam/geometry/Point2.h>
#include <gtsam/geometry/Point3.h>

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <vector>

namespace hvio::backend {

class LandmarkBook {
 public:
  /// One left-camera view of a track not yet in the graph: keyframe index, pixel, weight.
  struct PendingView {
    int kf;
    gtsam::Point2 px;
    float weight;
  };

  /// An inverse-depth landmark's anchor: its first keyframe and the ray seen there (camera
  /// frame, z = 1).
  struct Anchor {
    int kf;
    gtsam::Point3 bearing_c;
  };

  /// The landmark index of a track, if it has one.
  std::optional<std::uint64_t> landmarkOf(std::int64_t track) const;
  /// Unlinks a track from its landmark (the landmark left the smoother: the track starts afresh).
  void forgetTrack(std::int64_t track);
  /// A new landmark for `track` seen in `n_views` keyframes; returns its index (never reused).
  std::uint64_t addLandmark(std::int64_t track, int n_views);
  /// Links `track` to the existing landmark `id` (a re-detected feature re-found it); the
  /// landmark's earlier track (lost) no longer names it.
  void linkTrack(std::int64_t track, std::uint64_t id);
  /// One more keyframe view of landmark `id`.
  void addView(std::uint64_t id) { ++views_[id]; }
  void setAnchor(std::uint64_t id, const Anchor& a) { anchors_[id] = a; }
  /// The anchor of an inverse-depth landmark (nullptr for a point landmark or an unknown id).
  const Anchor* anchor(std::uint64_t id) const;

  /// The views a track has collected while it waits (created empty on first use).
  std::vector<PendingView>& pending(std::int64_t track) { return pending_[track]; }
  void erasePending(std::int64_t track) { pending_.erase(track); }
  /// Forgets waiting tracks whose last view is not `current_kf` and has left the window
  /// (`in_window(kf)` false): the front-end lost them before they could be triangulated.
  void prunePending(int current_kf, const std::function<bool(int kf)>& in_window);
  /// Forgets landmarks the smoother has marginalised (`in_graph(id)` false).
  void pruneMarginalised(const std::function<bool(std::uint64_t id)>& in_graph);
  /// Forgets everything but the index counter (a new smoother: keys stay unique per run).
  void clear();

  /// landmark index -> track id, for every landmark still booked.
  const std::map<std::uint64_t, std::int64_t>& tracks() const { return track_of_landmark_; }
  int views(std::uint64_t id) const;

 private:
  std::map<std::int64_t, std::uint64_t> landmark_of_track_;
  std::map<std::uint64_t, std::int64_t> track_of_landmark_;
  std::map<std::uint64_t, int> views_;
  std::map<std::uint64_t, Anchor> anchors_;
  std::map<std::int64_t, std::vector<PendingView>> pending_;
  std::uint64_t next_landmark_ = 0;
};

}  // namespace hvio::backend
