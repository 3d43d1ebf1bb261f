#include "hvio/backend/smart_landmarks.h"

namespace hvio::backend {

SmartLandmarks::SmartLandmarks(const gtsam::Cal3_S2::shared_ptr& K, const gtsam::Pose3& T_b_c, double max_depth_m,
                               double max_reprojection_px)
    : K_(K), T_b_c_(T_b_c) {
  // A degenerate or outlying track contributes nothing rather than a rank-deficient block.
  params_.setLinearizationMode(gtsam::HESSIAN);
  params_.setDegeneracyMode(gtsam::ZERO_ON_DEGENERACY);
  params_.setLandmarkDistanceThreshold(max_depth_m);
  params_.setDynamicOutlierRejectionThreshold(max_reprojection_px);
}

SmartLandmarks::FactorPtr SmartLandmarks::inSmoother(std::int64_t track,
                                                     const gtsam::NonlinearFactorGraph& smoother_factors) const {
  const auto it = tracks_.find(track);
  if (it == tracks_.end() || !it->second.slot || *it->second.slot >= smoother_factors.size()) return nullptr;
  // iSAM2 keeps the pointer it was given; a marginalised factor's slot is empty or reused.
  return smoother_factors[*it->second.slot] == it->second.factor ? it->second.factor : nullptr;
}

SmartLandmarks::FactorPtr SmartLandmarks::start(std::int64_t track,
                                                const std::vector<std::pair<gtsam::Key, gtsam::Point2>>& views,
                                                double sigma_px) {
  auto f = boost::make_shared<Factor>(gtsam::noiseModel::Isotropic::Sigma(2, sigma_px), K_, T_b_c_, params_);
  for (const auto& [key, px] : views) f->add(px, key);
  tracks_[track] = {f, std::nullopt};
  return f;
}

SmartLandmarks::FactorPtr SmartLandmarks::extend(std::int64_t track, gtsam::Key pose_key, const gtsam::Point2& px,
                                                 std::size_t* replaced_slot) {
  Track& t = tracks_.at(track);
  *replaced_slot = t.slot.value();
  auto f = boost::make_shared<Factor>(*t.factor);
  f->add(px, pose_key);
  t = {f, std::nullopt};
  return f;
}

void SmartLandmarks::noteSlots(const std::vector<std::pair<std::size_t, std::int64_t>>& added,
                               const gtsam::FactorIndices& new_indices) {
  for (const auto& [pos, track] : added) {
    const auto it = tracks_.find(track);
    if (it != tracks_.end() && pos < new_indices.size()) it->second.slot = new_indices[pos];
  }
}

void SmartLandmarks::prune(const gtsam::NonlinearFactorGraph& smoother_factors) {
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    it = inSmoother(it->first, smoother_factors) ? std::next(it) : tracks_.erase(it);
  }
}

std::vector<std::pair<std::int64_t, gtsam::Point3>> SmartLandmarks::points(
    const gtsam::NonlinearFactorGraph& smoother_factors) const {
  std::vector<std::pair<std::int64_t, gtsam::Point3>> out;
  for (const auto& [track, t] : tracks_) {
    if (!inSmoother(track, smoother_factors)) continue;
    const gtsam::TriangulationResult p = t.factor->point();
    if (p.valid()) out.emplace_back(track, *p);
  }
  return out;
}

std::size_t SmartLandmarks::views(std::int64_t track) const {
  const auto it = tracks_.find(track);
  return it == tracks_.end() ? 0 : it->second.factor->keys().size();
}

}  // namespace hvio::backend
