// Step 5 of loop closure (docs/loop_closure.md): a verified loop is accepted only when
// consistent_detections loops in a row (no more than kStreakGapNodes nodes apart) agree on the
// drift they correct (the match's position by the loop minus by odometry) within consistency_m.
// A single false loop that passed the gates finds no consistent follower and is refused.
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>

namespace hvio::loop {

class LoopConsistency {
 public:
  /// What became of a waiting loop, by the caller's record index.
  struct Decision {
    size_t record;
    int query_node, match_node;
    bool accepted;
  };
  static constexpr int kStreakGapNodes = 4;  ///< a streak breaks after this many nodes without a loop

  LoopConsistency(int consistent_detections, double consistency_m)
      : needed_(consistent_detections), consistency_m_(consistency_m) {}
  /// A verified loop at query_node; offset_w: where it puts the match minus where odometry has it.
  std::vector<Decision> offer(size_t record, int query_node, int match_node, const Eigen::Vector3d& offset_w);
  /// A node with no verified loop: the streak breaks once it is kStreakGapNodes behind.
  std::vector<Decision> noLoopAt(int node);
  /// The end of the run: loops still waiting were never confirmed.
  std::vector<Decision> finish() { return breakStreak(); }

 private:
  struct Pending {
    size_t record;
    int query_node, match_node;
    Eigen::Vector3d offset_w;
    bool decided;
  };
  std::vector<Decision> breakStreak();

  int needed_;
  double consistency_m_;
  std::vector<Pending> streak_;
};

}  // namespace hvio::loop
