// Loop closure beside the pipeline (docs/loop_closure.md). The pipeline thread hands each
// initialised frame's pose (noteFrame) and each keyframe with its stereo images (addKeyframe);
// a keyframe becomes a pose-graph node every min_node_spacing_m of odometry path (or
// min_node_interval_s) and goes to the loop thread through a bounded queue that never blocks:
// when queue_capacity nodes with images are waiting, the next node goes without its images
// (kept in the graph, not searchable) and is counted. The loop thread extracts ORB with stereo
// points, searches the keyframe database for candidates, verifies them (loop_verifier.h), accepts
// loops after consistent_detections consistent ones in a row, and re-solves the pose graph.
// The correction is T_map_odom; the smoother's window is never edited.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <gtsam/geometry/Pose3.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "hvio/core/worker_queue.h"
#include "hvio/loop/keyframe_features.h"
#include "hvio/loop/loop_consistency.h"
#include "hvio/loop/loop_options.h"
#include "hvio/loop/loop_verifier.h"
#include "hvio/loop/pose_graph.h"
#include "hvio/loop/vocabulary.h"

namespace hvio::loop {

/// The vocabulary of options.vocabulary (empty: the shipped one). InputError if it cannot be read.
std::shared_ptr<const Vocabulary> loadVocabulary(const LoopOptions& options);

/// One verified candidate (a row of loops.csv).
struct LoopRecord {
  TimeNs t_query_ns = 0, t_match_ns = 0;
  gtsam::Pose3 T_query_match;
  int inliers = 0;
  double score = 0;
  bool accepted = false;
  std::string reason;  ///< empty when accepted
};

struct LoopCounts {
  int nodes = 0, nodes_without_images = 0, queries = 0, candidates = 0, verified = 0, accepted = 0;
  int optimisations = 0, failed_optimisations = 0;
  size_t max_queue = 0;
  std::map<std::string, int> refused;  ///< by reason
  double thread_cpu_s = 0;
};

struct LoopResult {
  struct Node {
    TimeNs t_ns;
    gtsam::Pose3 T_w_b_odom, T_w_b_optimised;
  };
  std::vector<Node> nodes;
  std::vector<std::pair<TimeNs, gtsam::Pose3>> frames_optimised;  ///< every noted frame, corrected
  std::vector<LoopRecord> loops;
  LoopCounts counts;
  nlohmann::json toJson() const;  ///< run.json's `loop`
};

class LoopCloser {
 public:
  /// `rig.right` is what makes stereo points; T_b_c0 is the left camera's mount. `vocabulary`:
  /// required when options.place_recognition is bow (loadVocabulary), else unused.
  LoopCloser(const LoopOptions& options, const StereoRig& rig, std::shared_ptr<const Vocabulary> vocabulary = nullptr);
  ~LoopCloser();  ///< stops the thread (what is queued is dropped)
  LoopCloser(const LoopCloser&) = delete;
  LoopCloser& operator=(const LoopCloser&) = delete;

  /// Every initialised frame's live pose, in time order (for the path and the optimised trajectory).
  void noteFrame(TimeNs t_ns, const gtsam::Pose3& T_w_b);
  /// A keyframe with its images (shallow copies are enough: the pipeline does not reuse them).
  /// Never blocks. Returns true when it became a node.
  bool addKeyframe(TimeNs t_ns, const gtsam::Pose3& T_w_b, const cv::Mat& left, const cv::Mat& right);
  /// The latest correction T_map_odom (identity until a loop is accepted). Thread-safe.
  gtsam::Pose3 mapFromOdom() const;
  /// Loops accepted so far and, after the latest, each node's (time, T_map_odom). Thread-safe.
  int acceptedLoops() const;
  std::vector<std::pair<TimeNs, gtsam::Pose3>> nodeCorrections() const;
  /// Waits for the queue to drain, solves the graph once more and returns everything.
  LoopResult finish();

 private:
  struct Input {
    TimeNs t_ns;
    gtsam::Pose3 T_w_b;
    double path_m;  // since the previous node
    cv::Mat left, right;
  };
  struct Entry {  // a searchable keyframe of the database
    int node;
    double path_total_m;
    KeyframeFeatures features;
  };
  using Candidates = std::vector<std::pair<double, const Entry*>>;  // (rank key, entry), best first
  void process(Input& in);
  std::optional<LoopRecord> query(int node, const KeyframeFeatures& q, const BowVector& bow);
  Candidates nearInOdometry(int node, const KeyframeFeatures& q) const;
  Candidates similarInAppearance(const KeyframeFeatures& q, const BowVector& bow) const;
  void consider(const LoopRecord& candidate, int node, int match_node);
  void apply(const std::vector<LoopConsistency::Decision>& decisions);
  void acceptLoop(int query_node, int match_node, const gtsam::Pose3& T_query_match);

  LoopOptions o_;
  StereoRig rig_;
  // Caller (pipeline thread) side.
  std::vector<std::pair<TimeNs, gtsam::Pose3>> frames_;
  double path_since_node_m_ = 0;
  std::optional<TimeNs> last_node_t_;
  bool finished_ = false;
  int nodes_without_images_ = 0;
  // Shared.
  mutable std::mutex mutex_;
  gtsam::Pose3 map_from_odom_;
  int accepted_loops_ = 0;
  std::vector<std::pair<TimeNs, gtsam::Pose3>> node_corrections_;
  // Loop thread side.
  LoopCounts counts_;
  PoseGraph graph_;
  std::vector<Entry> database_;
  std::shared_ptr<const Vocabulary> vocabulary_;
  BowDatabase bow_database_;          // bow: entry i of database_ is image i
  std::vector<double> path_total_m_;  // per node
  std::vector<LoopRecord> records_;
  LoopConsistency consistency_{o_.consistent_detections, o_.consistency_m};
  WorkerQueue<Input> queue_;  // last: its thread works on the members above
};

}  // namespace hvio::loop
