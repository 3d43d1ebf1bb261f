// The census map's animal store (docs/census.md, "How it works" 5): ended tracks become clusters,
// merged closest pair first (same class, never two seen in one frame, within the Mahalanobis gate
// and merge_max_distance_m) every merge_interval_s; each cluster's point is its members moved
// with the keyframes that saw them (method.md M6) by the latest loop corrections, fused; a loop
// correction moves them all and merging is redone.
#include <limits>
#include <numeric>

#include "census_math.h"
#include "hvio/census/census_map.h"

namespace hvio::census {

namespace {

// The median of the members' lengths, each counted by its observations.
double weightedMedianLength(const std::vector<TrackSummary>& members) {
  std::vector<std::pair<double, int>> v;
  int total = 0;
  for (const auto& m : members) {
    v.emplace_back(m.length_m, m.observations);
    total += m.observations;
  }
  std::sort(v.begin(), v.end());
  int seen = 0;
  for (const auto& [length, n] : v) {
    seen += n;
    if (2 * seen >= total) return length;
  }
  return v.empty() ? 0.0 : v.back().first;
}

// Keeps at most `cap` anchors: every other one goes until they fit (the weighted mean barely moves).
void thinAnchors(std::vector<Anchor>& anchors, size_t cap) {
  while (anchors.size() > cap) {
    size_t w = 0;
    for (size_t r = 0; r < anchors.size(); r += 2) anchors[w++] = anchors[r];
    anchors.resize(w);
  }
}

}  // namespace

gtsam::Pose3 Corrections::at(TimeNs t_ns) const {
  if (nodes.empty()) return gtsam::Pose3();
  auto it = std::upper_bound(nodes.begin(), nodes.end(), t_ns,
                             [](TimeNs t, const std::pair<TimeNs, gtsam::Pose3>& n) { return t < n.first; });
  return it == nodes.begin() ? nodes.front().second : std::prev(it)->second;  // the first node's before it
}

Eigen::Vector3d CensusMap::deform(const Eigen::Vector3d& p_w, const std::vector<Anchor>& anchors,
                                  const Corrections& corrections) {
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  double wsum = 0;
  for (const Anchor& a : anchors) {
    out += a.weight * corrections.at(a.t_ns).transformFrom(gtsam::Point3(p_w));
    wsum += a.weight;
  }
  return wsum > 0 ? Eigen::Vector3d(out / wsum) : p_w;
}

// The cluster's point: each member moved by M6 (when deform_on_loop), information-fused.
void CensusMap::place(Cluster& c) const {
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
  Eigen::Vector3d info_p = Eigen::Vector3d::Zero();
  c.observations = 0;
  for (const TrackSummary& m : c.members) {
    const Eigen::Vector3d p = o_.deform_on_loop ? deform(m.p_odom, m.anchors, corrections_) : m.p_odom;
    const Eigen::Matrix3d I = m.cov.inverse();
    info += I;
    info_p += I * p;
    c.observations += m.observations;
  }
  c.cov_w = info.inverse();
  c.p_w = c.cov_w * info_p;
  c.length_m = weightedMedianLength(c.members);
}

void CensusMap::addCluster(TrackSummary s, FrameRuns frames) {
  Cluster c;
  c.class_id = s.class_id;
  c.members.push_back(std::move(s));
  c.frames = std::move(frames);
  place(c);
  clusters_.push_back(std::move(c));
  unmerged_ = true;
}

// Beyond max_cluster_members, the two members closest in time (nearly the same loop correction)
// become one: points fused, anchors joined and thinned.
void CensusMap::foldMembers(Cluster& c) const {
  auto& ms = c.members;
  std::sort(ms.begin(), ms.end(), [](const auto& a, const auto& b) { return a.first_seen_ns < b.first_seen_ns; });
  while (static_cast<int>(ms.size()) > o_.max_cluster_members) {
    size_t best = 0;
    for (size_t i = 1; i + 1 < ms.size(); ++i)
      if (ms[i + 1].first_seen_ns - ms[i].last_seen_ns < ms[best + 1].first_seen_ns - ms[best].last_seen_ns) best = i;
    TrackSummary& a = ms[best];
    const TrackSummary& b = ms[best + 1];
    detail::fuse(a.p_odom, a.cov, b.p_odom, b.cov);
    a.length_m = (a.length_m * a.observations + b.length_m * b.observations) / (a.observations + b.observations);
    a.observations += b.observations;
    a.first_seen_ns = std::min(a.first_seen_ns, b.first_seen_ns);
    a.last_seen_ns = std::max(a.last_seen_ns, b.last_seen_ns);
    for (int m = 0; m < 3; ++m) a.methods[m] += b.methods[m];
    a.anchors.insert(a.anchors.end(), b.anchors.begin(), b.anchors.end());
    thinAnchors(a.anchors, static_cast<size_t>(o_.max_track_samples));
    ms.erase(ms.begin() + static_cast<long>(best) + 1);
  }
}

// Greedy, closest pair first; clusters sorted by x so that only pairs within
// merge_max_distance_m in x are compared.
void CensusMap::merge() {
  ++counts_.merges;
  for (;;) {
    std::vector<int> order(clusters_.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return clusters_[a].p_w.x() < clusters_[b].p_w.x(); });
    double best = o_.merge_chi2;
    int bi = -1, bj = -1;
    for (size_t a = 0; a < order.size(); ++a) {
      const Cluster& ci = clusters_[order[a]];
      for (size_t b = a + 1; b < order.size(); ++b) {
        const Cluster& cj = clusters_[order[b]];
        if (cj.p_w.x() - ci.p_w.x() > o_.merge_max_distance_m) break;
        if (ci.class_id != cj.class_id || (ci.p_w - cj.p_w).norm() > o_.merge_max_distance_m) continue;
        const double extra = std::hypot(o_.map_sigma_m, o_.length_sigma_frac * 0.5 * (ci.length_m + cj.length_m));
        const double d2 = detail::mahalanobis2(ci.p_w, ci.cov_w, cj.p_w, cj.cov_w, extra);
        if (d2 < best && detail::disjoint(ci.frames, cj.frames)) {
          best = d2;
          bi = std::min(order[a], order[b]);
          bj = std::max(order[a], order[b]);
        }
      }
    }
    if (bi < 0) break;
    Cluster& keep = clusters_[bi];
    Cluster& gone = clusters_[bj];
    keep.members.insert(keep.members.end(), std::make_move_iterator(gone.members.begin()),
                        std::make_move_iterator(gone.members.end()));
    keep.frames = detail::unite(keep.frames, gone.frames);
    foldMembers(keep);
    place(keep);
    clusters_.erase(clusters_.begin() + bj);
  }
  unmerged_ = false;
}

void CensusMap::setCorrections(const Corrections& corrections) {
  corrections_ = corrections;
  ++counts_.placements;
  for (Cluster& c : clusters_) place(c);
  merge();
}

std::vector<Animal> CensusMap::finish(const Corrections& corrections) {
  endTracks(0, true);
  merge();
  counts_.animals_live_at_end = static_cast<int>(animals().size());  // by the loops accepted during the run
  setCorrections(corrections);
  return animals();
}

std::vector<Animal> CensusMap::animals() const {
  std::vector<Animal> out;
  for (const Cluster& c : clusters_) {
    if (c.observations < o_.min_observations) continue;
    Animal a;
    a.id = static_cast<int>(out.size());
    a.class_id = c.class_id;
    a.p_w = c.p_w;
    a.cov_w = c.cov_w;
    a.length_m = c.length_m;
    a.observations = c.observations;
    a.first_seen_ns = std::numeric_limits<TimeNs>::max();
    std::array<int, 3> methods{};
    for (const TrackSummary& m : c.members) {
      a.first_seen_ns = std::min(a.first_seen_ns, m.first_seen_ns);
      a.last_seen_ns = std::max(a.last_seen_ns, m.last_seen_ns);
      for (int k = 0; k < 3; ++k) methods[k] += m.methods[k];
    }
    a.depth_method = static_cast<DepthMethod>(std::max_element(methods.begin(), methods.end()) - methods.begin());
    out.push_back(a);
  }
  return out;
}

CensusStorage CensusMap::storage() const {
  CensusStorage s;
  s.active_tracks = active_.size();
  for (const Track& t : active_) s.samples += t.lengths_m.values().size() + t.cameras_w.values().size();
  s.clusters = clusters_.size();
  for (const Cluster& c : clusters_) {
    s.members += c.members.size();
    for (const TrackSummary& m : c.members) s.anchors += m.anchors.size();
  }
  s.footprints = footprints_.size();
  return s;
}

}  // namespace hvio::census
