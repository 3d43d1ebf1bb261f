#include "hvio/backend/landmark_book.h"

namespace hvio::backend {

std::optional<std::uint64_t> LandmarkBook::landmarkOf(std::int64_t track) const {
  const auto it = landmark_of_track_.find(track);
  if (it == landmark_of_track_.end()) return std::nullopt;
  return it->second;
}

void LandmarkBook::forgetTrack(std::int64_t track) {
  const auto it = landmark_of_track_.find(track);
  if (it == landmark_of_track_.end()) return;
  track_of_landmark_.erase(it->second);
  views_.erase(it->second);
  anchors_.erase(it->second);
  landmark_of_track_.erase(it);
}

std::uint64_t LandmarkBook::addLandmark(std::int64_t track, int n_views) {
  const std::uint64_t id = next_landmark_++;
  landmark_of_track_[track] = id;
  track_of_landmark_[id] = track;
  views_[id] = n_views;
  return id;
}

void LandmarkBook::linkTrack(std::int64_t track, std::uint64_t id) {
  const auto old = track_of_landmark_.find(id);
  if (old != track_of_landmark_.end()) landmark_of_track_.erase(old->second);
  landmark_of_track_[track] = id;
  track_of_landmark_[id] = track;
}

void LandmarkBook::prunePending(int current_kf, const std::function<bool(int kf)>& in_window) {
  for (auto it = pending_.begin(); it != pending_.end();) {
    const bool gone = it->second.empty() || (it->second.back().kf != current_kf && !in_window(it->second.back().kf));
    it = gone ? pending_.erase(it) : std::next(it);
  }
}

void LandmarkBook::pruneMarginalised(const std::function<bool(std::uint64_t id)>& in_graph) {
  for (auto it = track_of_landmark_.begin(); it != track_of_landmark_.end();) {
    if (in_graph(it->first)) {
      ++it;
      continue;
    }
    const auto t = landmark_of_track_.find(it->second);
    if (t != landmark_of_track_.end() && t->second == it->first) landmark_of_track_.erase(t);
    views_.erase(it->first);
    anchors_.erase(it->first);
    it = track_of_landmark_.erase(it);
  }
}

void LandmarkBook::clear() {
  landmark_of_track_.clear();
  track_of_landmark_.clear();
  views_.clear();
  anchors_.clear();
  pending_.clear();
}

const LandmarkBook::Anchor* LandmarkBook::anchor(std::uint64_t id) const {
  const auto it = anchors_.find(id);
  return it == anchors_.end() ? nullptr : &it->second;
}

int LandmarkBook::views(std::uint64_t id) const {
  const auto it = views_.find(id);
  return it == views_.end() ? 0 : it->second;
}

}  // namespace hvio::backend
