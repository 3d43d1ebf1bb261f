#include "hvio/loop/loop_consistency.h"

namespace hvio::loop {

std::vector<LoopConsistency::Decision> LoopConsistency::offer(size_t record, int query_node, int match_node,
                                                              const Eigen::Vector3d& offset_w) {
  const bool fits = !streak_.empty() && query_node - streak_.back().query_node <= kStreakGapNodes &&
                    (offset_w - streak_.back().offset_w).norm() <= consistency_m_;
  std::vector<Decision> out = fits ? std::vector<Decision>{} : breakStreak();
  streak_.push_back({record, query_node, match_node, offset_w, false});
  if (static_cast<int>(streak_.size()) < needed_) return out;
  for (Pending& p : streak_) {
    if (p.decided) continue;
    p.decided = true;
    out.push_back({p.record, p.query_node, p.match_node, true});
  }
  return out;
}

std::vector<LoopConsistency::Decision> LoopConsistency::noLoopAt(int node) {
  if (streak_.empty() || node - streak_.back().query_node <= kStreakGapNodes) return {};
  return breakStreak();
}

std::vector<LoopConsistency::Decision> LoopConsistency::breakStreak() {
  std::vector<Decision> out;
  for (const Pending& p : streak_)
    if (!p.decided) out.push_back({p.record, p.query_node, p.match_node, false});
  streak_.clear();
  return out;
}

}  // namespace hvio::loop
