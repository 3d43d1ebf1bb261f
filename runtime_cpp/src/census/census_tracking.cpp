// The census map's short-term tracking (docs/census.md, "How it works" 4): boxes of a census frame
// continue the active tracks whose VIO-predicted box they overlap (greedy on IoU, within the 3D
// Mahalanobis gate) or start tracks; a track unseen for track_max_gap_s ends and is compacted to a
// TrackSummary for merging (census_merge.cpp).
#include "census_math.h"
#include "hvio/census/census_map.h"

namespace hvio::census {

namespace {

double iou(const std::array<float, 4>& a, const std::array<float, 4>& b) {
  const double iw = std::max(0.f, std::min(a[2], b[2]) - std::max(a[0], b[0]));
  const double ih = std::max(0.f, std::min(a[3], b[3]) - std::max(a[1], b[1]));
  const double inter = iw * ih;
  const double uni = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
  return uni > 0 ? inter / uni : 0.0;
}

}  // namespace

std::array<float, 4> CensusMap::predictBox(const Track& t, const gtsam::Pose3& T_w_c) const {
  const Eigen::Vector3d p_c = T_w_c.inverse().transformFrom(gtsam::Point3(t.p_w));
  cv::Point2d uv;
  if (p_c.z() <= 0 || !cam_.project(p_c, &uv)) return {0, 0, 0, 0};
  const float hw = 0.5f * (t.last_box[2] - t.last_box[0]), hh = 0.5f * (t.last_box[3] - t.last_box[1]);
  const auto u = static_cast<float>(uv.x), v = static_cast<float>(uv.y);
  return {u - hw, v - hh, u + hw, v + hh};
}

void CensusMap::addObservation(Track& t, const Observation& o, const CensusBox& b, const Eigen::Vector3d& camera_w) {
  if (t.observations == 0) {
    t.p_w = o.p_w;
    t.cov_w = o.cov_w;
    t.first_seen_ns = o.t_ns;
  } else {
    detail::fuse(t.p_w, t.cov_w, o.p_w, o.cov_w);
  }
  ++t.observations;
  t.last_seen_ns = o.t_ns;
  ++t.methods[static_cast<int>(o.method)];
  const auto cap = static_cast<size_t>(o_.max_track_samples);
  t.lengths_m.push(static_cast<float>(o.length_m), cap);
  t.cameras_w.push({o.t_ns, camera_w}, cap);
  detail::addFrame(t.frames, o.frame);
  t.last_box = b.box_px;
}

// Greedy assignment of the frame's detections to the active tracks: best IoU of the box the
// VIO pose predicts first, within the 3D Mahalanobis gate; the rest start tracks.
void CensusMap::associate(const gtsam::Pose3& T_w_c, std::vector<std::pair<CensusBox, Observation>>& dets) {
  struct Pair {
    double iou;
    int track, det;
  };
  std::vector<Pair> pairs;
  for (int k = 0; k < static_cast<int>(active_.size()); ++k) {
    const std::array<float, 4> pred = predictBox(active_[k], T_w_c);
    for (int j = 0; j < static_cast<int>(dets.size()); ++j) {
      if (dets[j].first.class_id != active_[k].class_id) continue;
      const double v = iou(pred, dets[j].first.box_px);
      const double extra = std::hypot(o_.map_sigma_m, o_.length_sigma_frac * dets[j].second.length_m);
      const double d2 =
          detail::mahalanobis2(active_[k].p_w, active_[k].cov_w, dets[j].second.p_w, dets[j].second.cov_w, extra);
      if (v >= o_.track_min_iou && d2 <= o_.merge_chi2) pairs.push_back({v, k, j});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.iou > b.iou; });
  const Eigen::Vector3d camera_w = T_w_c.translation();
  std::vector<bool> track_used(active_.size(), false), det_used(dets.size(), false);
  for (const Pair& p : pairs) {
    if (track_used[p.track] || det_used[p.det]) continue;
    track_used[p.track] = det_used[p.det] = true;
    addObservation(active_[p.track], dets[p.det].second, dets[p.det].first, camera_w);
  }
  for (int j = 0; j < static_cast<int>(dets.size()); ++j) {
    if (det_used[j]) continue;
    Track t;
    t.id = counts_.tracks++;
    t.class_id = dets[j].first.class_id;
    addObservation(t, dets[j].second, dets[j].first, camera_w);
    active_.push_back(std::move(t));
  }
}

// An ended track, compacted: its M6 anchors weighted by the camera-animal distance now (the
// point no longer changes), the median of its lengths.
TrackSummary CensusMap::summarise(const Track& t) const {
  TrackSummary s;
  s.class_id = t.class_id;
  s.p_odom = t.p_w;
  s.cov = t.cov_w;
  std::vector<double> lengths(t.lengths_m.values().begin(), t.lengths_m.values().end());
  s.length_m = detail::median(lengths);
  s.observations = t.observations;
  s.first_seen_ns = t.first_seen_ns;
  s.last_seen_ns = t.last_seen_ns;
  s.methods = t.methods;
  const double s2 = o_.deform_sigma_m * o_.deform_sigma_m;
  for (const auto& [t_ns, camera_w] : t.cameras_w.values()) {
    const double d = (camera_w - t.p_w).norm();
    s.anchors.push_back({t_ns, std::exp(-0.5 * d * d / s2) + 1e-12});
  }
  return s;
}

// Tracks unseen for track_max_gap_s (or all, at the end) leave the 2D tracker for the animal store.
void CensusMap::endTracks(TimeNs t_now_ns, bool all) {
  std::vector<Track> still;
  for (Track& t : active_) {
    if (!all && nsToSeconds(t_now_ns - t.last_seen_ns) <= o_.track_max_gap_s) {
      still.push_back(std::move(t));
      continue;
    }
    addCluster(summarise(t), std::move(t.frames));
  }
  active_ = std::move(still);
}

bool CensusMap::usable(const CensusBox& b) {
  const auto& B = b.box_px;
  const auto& cal = cam_.calibration();
  ++counts_.boxes;
  if (b.score < o_.score_threshold) {
    ++counts_.skipped_score;
    return false;
  }
  if (std::min(B[2] - B[0], B[3] - B[1]) < o_.min_box_px) {
    ++counts_.skipped_small;
    return false;
  }
  // A box cut by the border has a biased centre; the animal is seen whole in another frame.
  if (B[0] < o_.border_px || B[1] < o_.border_px || B[2] > cal.width - o_.border_px ||
      B[3] > cal.height - o_.border_px) {
    ++counts_.skipped_border;
    return false;
  }
  return true;
}

void CensusMap::addFrame(const CensusFrame& frame, const std::vector<CensusBox>& boxes) {
  const int k = n_frames_++;
  ++counts_.frames;
  std::vector<std::pair<CensusBox, Observation>> dets;
  for (const CensusBox& b : boxes) {
    if (!usable(b)) continue;
    Observation ob;
    if (!backProject(frame, b, &ob)) {
      ++counts_.skipped_no_depth;
      continue;
    }
    ob.frame = k;
    ++counts_.boxes_used;
    ++counts_.depth_methods[toString(ob.method)];
    dets.emplace_back(b, ob);
  }
  endTracks(frame.t_ns, false);
  associate(frame.T_w_b * T_b_c_, dets);
  addFootprint(frame);  // the frame's points are not kept: memory stays flat
  if (unmerged_ && nsToSeconds(frame.t_ns - last_merge_ns_) >= o_.merge_interval_s) {
    merge();
    last_merge_ns_ = frame.t_ns;
  }
}

}  // namespace hvio::census
