#include "hvio/backend/local_map.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hvio::backend {

namespace {

// Two entries nearer than this are taken as one point seen twice (a track that outlived the
// window and a later one), not as the ambiguity the ratio test guards against.
constexpr double kSamePointM = 0.05;

}  // namespace

std::uint64_t LocalMap::add(const MapLandmark& m) {
  const std::uint64_t id = next_id_++;
  MapLandmark& e = entries_[id] = m;
  e.in_window = false;
  free_by_age_.emplace(e.t_left_ns, id);
  evict();
  return id;
}

void LocalMap::update(std::uint64_t id, const MapLandmark& m) {
  const auto it = entries_.find(id);
  if (it == entries_.end()) return;
  if (!it->second.in_window) free_by_age_.erase({it->second.t_left_ns, id});
  it->second = m;
  it->second.in_window = false;
  free_by_age_.emplace(m.t_left_ns, id);
  evict();
}

void LocalMap::take(std::uint64_t id) {
  const auto it = entries_.find(id);
  if (it == entries_.end() || it->second.in_window) return;
  free_by_age_.erase({it->second.t_left_ns, id});
  it->second.in_window = true;
}

void LocalMap::release(std::uint64_t id) {
  const auto it = entries_.find(id);
  if (it == entries_.end() || !it->second.in_window) return;
  it->second.in_window = false;
  free_by_age_.emplace(it->second.t_left_ns, id);
  evict();
}

void LocalMap::releaseAll() {
  for (auto& [id, e] : entries_) {
    if (!e.in_window) continue;
    e.in_window = false;
    free_by_age_.emplace(e.t_left_ns, id);
  }
  evict();
}

void LocalMap::evict() {
  while (free_by_age_.size() > capacity_) {
    entries_.erase(free_by_age_.begin()->second);
    free_by_age_.erase(free_by_age_.begin());
  }
}

void LocalMap::addInView(const Projection& project, CandidateView* view) const {
  for (const auto& [id, e] : entries_) {
    if (e.in_window) continue;
    const std::optional<gtsam::Point2> px = project(e.p_w);
    if (px) view->add({id, false, *px, e.p_w, e.descriptor});
  }
}

std::int64_t CandidateView::cellOf(const gtsam::Point2& px, int du, int dv) const {
  const auto cu = static_cast<std::int64_t>(std::floor(px.x() / cell_px_)) + du;
  const auto cv = static_cast<std::int64_t>(std::floor(px.y() / cell_px_)) + dv;
  // Unsigned: shifting a negative cell index is undefined before C++20.
  return static_cast<std::int64_t>((static_cast<std::uint64_t>(cu) << 32) ^
                                   (static_cast<std::uint64_t>(cv) & 0xffffffffULL));
}

void CandidateView::add(const MapCandidate& c) {
  cells_[cellOf(c.px, 0, 0)].push_back(candidates_.size());
  candidates_.push_back(c);
}

std::optional<size_t> CandidateView::match(const FeatureDescriptor& d, const gtsam::Point2& px_measured,
                                           const MapMatchGates& gates) const {
  std::vector<std::pair<size_t, int>> near;  // candidate, bits
  for (int du = -1; du <= 1; ++du) {
    for (int dv = -1; dv <= 1; ++dv) {
      const auto c = cells_.find(cellOf(px_measured, du, dv));
      if (c == cells_.end()) continue;
      for (const size_t i : c->second) {
        const MapCandidate& m = candidates_[i];
        if (m.taken || (m.px - px_measured).norm() > gates.radius_px) continue;
        near.emplace_back(i, hammingBits(d.data(), m.descriptor.data()));
      }
    }
  }
  const auto best =
      std::min_element(near.begin(), near.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  if (best == near.end() || best->second > gates.max_hamming_bits) return std::nullopt;
  const gtsam::Point3& p_best = candidates_[best->first].p_w;
  int second = std::numeric_limits<int>::max();
  for (const auto& [i, bits] : near) {
    if (i != best->first && (candidates_[i].p_w - p_best).norm() > kSamePointM) second = std::min(second, bits);
  }
  if (second != std::numeric_limits<int>::max() && best->second >= gates.ratio * second) return std::nullopt;
  return best->first;
}

}  // namespace hvio::backend
