#include "hvio/loop/loop_closer.h"

#include <algorithm>
#include <cmath>

#include "hvio/core/errors.h"
#include "hvio/core/thread_clock.h"

#ifndef HVIO_DEFAULT_VOCABULARY
#define HVIO_DEFAULT_VOCABULARY "models/vocabulary/orb_k10_l4.bow"
#endif

namespace hvio::loop {

namespace {

// A streak of consistent detections is broken when this many nodes pass without one.
constexpr int kStreakGapNodes = 4;
// Candidates scored by descriptor matching per query, the nearest (radius) or the most similar
// (bow) first: bounds the search.
constexpr size_t kMaxScored = 20;

nlohmann::json poseJson(const gtsam::Pose3& T) {
  const gtsam::Quaternion q = T.rotation().toQuaternion();
  return {T.x(), T.y(), T.z(), q.x(), q.y(), q.z(), q.w()};
}

}  // namespace

nlohmann::json LoopResult::toJson() const {
  const LoopCounts& c = counts;
  nlohmann::json j = {{"enabled", true},
                      {"nodes", c.nodes},
                      {"nodes_without_images", c.nodes_without_images},
                      {"queries", c.queries},
                      {"candidates", c.candidates},
                      {"verified", c.verified},
                      {"accepted", c.accepted},
                      {"refused", c.refused},
                      {"optimisations", c.optimisations},
                      {"failed_optimisations", c.failed_optimisations},
                      {"max_queue", c.max_queue},
                      {"thread_cpu_s", c.thread_cpu_s}};
  if (!nodes.empty())
    j["final_T_map_odom"] = poseJson(nodes.back().T_w_b_optimised * nodes.back().T_w_b_odom.inverse());
  return j;
}

std::shared_ptr<const Vocabulary> loadVocabulary(const LoopOptions& options) {
  const std::string path = options.vocabulary.empty() ? HVIO_DEFAULT_VOCABULARY : options.vocabulary;
  return std::make_shared<const Vocabulary>(Vocabulary::load(path));
}

namespace {

// Checked before the loop thread starts (the queue is the last member).
std::shared_ptr<const Vocabulary> requiredVocabulary(const LoopOptions& o, std::shared_ptr<const Vocabulary> v) {
  if (o.place_recognition == PlaceRecognition::Bow && (!v || v->empty()))
    throw ConfigError("loop.place_recognition bow needs a vocabulary (loop.vocabulary)");
  return v;
}

}  // namespace

LoopCloser::LoopCloser(const LoopOptions& options, const StereoRig& rig, std::shared_ptr<const Vocabulary> vocabulary)
    : o_(options),
      rig_(rig),
      graph_(options),
      vocabulary_(requiredVocabulary(options, std::move(vocabulary))),
      bow_database_(vocabulary_ ? vocabulary_->words() : 0),
      queue_(static_cast<size_t>(options.queue_capacity), [this](Input& in) { process(in); }) {}

LoopCloser::~LoopCloser() { queue_.stop(); }

void LoopCloser::noteFrame(TimeNs t_ns, const gtsam::Pose3& T_w_b) {
  if (!frames_.empty()) path_since_node_m_ += (T_w_b.translation() - frames_.back().second.translation()).norm();
  frames_.emplace_back(t_ns, T_w_b);
}

bool LoopCloser::addKeyframe(TimeNs t_ns, const gtsam::Pose3& T_w_b, const cv::Mat& left, const cv::Mat& right) {
  if (finished_) return false;
  const bool due = !last_node_t_ || path_since_node_m_ >= o_.min_node_spacing_m ||
                   nsToSeconds(t_ns - *last_node_t_) >= o_.min_node_interval_s;
  if (!due) return false;
  // Copies: a source may hand the pipeline pixels it reuses (Python arrays).
  Input in{t_ns, T_w_b, last_node_t_ ? path_since_node_m_ : 0.0, cv::Mat(), cv::Mat()};
  last_node_t_ = t_ns;
  path_since_node_m_ = 0;
  if (!queue_.hasRoom()) {    // only the loop thread empties the queue meanwhile
    ++nodes_without_images_;  // the loop thread is behind: the node joins the graph, unsearchable
    queue_.pushUncounted(std::move(in));
    return true;
  }
  in.left = left.clone();
  in.right = right.clone();
  queue_.push(std::move(in));
  return true;
}

gtsam::Pose3 LoopCloser::mapFromOdom() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return map_from_odom_;
}

int LoopCloser::acceptedLoops() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return accepted_loops_;
}

std::vector<std::pair<TimeNs, gtsam::Pose3>> LoopCloser::nodeCorrections() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return node_corrections_;
}

void LoopCloser::process(Input& in) {
  const int node = graph_.addNode(in.t_ns, in.T_w_b, in.path_m);
  path_total_m_.push_back((path_total_m_.empty() ? 0.0 : path_total_m_.back()) + in.path_m);
  ++counts_.nodes;
  if (in.left.empty()) return;
  KeyframeFeatures features = extractKeyframeFeatures(in.t_ns, in.left, in.right, rig_, o_);
  const bool bow = o_.place_recognition == PlaceRecognition::Bow;
  const BowVector words = bow ? vocabulary_->transform(features.descriptors) : BowVector{};
  if (const std::optional<LoopRecord> best = query(node, features, words)) {
    records_.push_back(*best);
    const auto match = std::find_if(database_.begin(), database_.end(),
                                    [&](const Entry& e) { return e.features.t_ns == best->t_match_ns; });
    consider(*best, node, match->node);
  } else {
    apply(consistency_.noLoopAt(node));
  }
  if (features.n_points == 0) return;
  database_.push_back({node, path_total_m_.back(), std::move(features)});
  if (bow) bow_database_.add(words);
}

// Database nodes old enough, within the drift radius of the query's odometry position, nearest first.
LoopCloser::Candidates LoopCloser::nearInOdometry(int node, const KeyframeFeatures& q) const {
  const gtsam::Pose3& T_w_q = graph_.odometry(node);
  const double path_q = path_total_m_[node];
  Candidates near;
  for (const Entry& e : database_) {
    if (nsToSeconds(q.t_ns - e.features.t_ns) < o_.min_age_s) continue;
    const double d = (graph_.odometry(e.node).translation() - T_w_q.translation()).norm();
    if (d <= o_.search_radius_m + o_.search_drift_fraction * (path_q - e.path_total_m)) near.emplace_back(d, &e);
  }
  std::sort(near.begin(), near.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return near;
}

// Database nodes old enough whose bag of words scores at least bow_min_ratio x the query's
// score against the newest node (DBoW2's normalisation: what "similar" means in this place),
// anywhere in the map, most similar first.
LoopCloser::Candidates LoopCloser::similarInAppearance(const KeyframeFeatures& q, const BowVector& bow) const {
  Candidates similar;
  if (database_.empty()) return similar;
  const std::vector<double> s = bow_database_.scores(bow);
  const double reference = s.back();  // the previous searchable node: seconds ago, the same place
  for (size_t i = 0; i < database_.size(); ++i) {
    if (nsToSeconds(q.t_ns - database_[i].features.t_ns) < o_.min_age_s) continue;
    if (s[i] > 0 && s[i] >= o_.bow_min_ratio * reference) similar.emplace_back(-s[i], &database_[i]);
  }
  std::sort(similar.begin(), similar.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return similar;
}

// The best verified candidate of the database for the query, if any reached PnP.
std::optional<LoopRecord> LoopCloser::query(int node, const KeyframeFeatures& q, const BowVector& bow) {
  ++counts_.queries;
  const gtsam::Pose3& T_w_q = graph_.odometry(node);
  const double path_q = path_total_m_[node];
  Candidates near =
      o_.place_recognition == PlaceRecognition::Bow ? similarInAppearance(q, bow) : nearInOdometry(node, q);
  if (near.size() > kMaxScored) near.resize(kMaxScored);
  // Appearance score: the fraction of the query's corners with a ratio-test match to the candidate's points.
  std::vector<std::tuple<double, const Entry*, std::vector<std::pair<int, int>>>> scored;
  for (const auto& [d, e] : near) {
    ++counts_.candidates;
    auto pairs = matchToPoints(q, e->features);
    const double score = q.xn.empty() ? 0.0 : static_cast<double>(pairs.size()) / static_cast<double>(q.xn.size());
    if (score >= o_.min_score) scored.emplace_back(score, e, std::move(pairs));
  }
  std::sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) { return std::get<0>(a) > std::get<0>(b); });
  if (scored.size() > static_cast<size_t>(o_.max_candidates)) scored.resize(static_cast<size_t>(o_.max_candidates));
  std::optional<LoopRecord> best;
  const gtsam::Pose3 T_b_c0(rig_.left.calibration().T_b_c);
  for (const auto& [score, e, pairs] : scored) {
    LoopCheck check = verifyGeometry(q, e->features, pairs, T_b_c0, rig_.left.calibration().fx, o_);
    if (check.ok) ++counts_.verified;
    gateAgainstOdometry(T_w_q, graph_.odometry(e->node), path_q - e->path_total_m, o_, &check);
    if (!check.ok) ++counts_.refused[check.reason];
    if (check.inliers < o_.min_inliers) continue;  // no pose: not a row of loops.csv
    LoopRecord r{q.t_ns, e->features.t_ns, check.T_query_match, check.inliers, score, check.ok, check.reason};
    if (!best || (r.accepted && !best->accepted) || (r.accepted == best->accepted && r.inliers > best->inliers))
      best = r;
  }
  return best;
}

// A loop that passed the gates waits for consistent followers (loop_consistency.h).
void LoopCloser::consider(const LoopRecord& r, int node, int match_node) {
  if (!r.accepted) return;
  const gtsam::Pose3 T_w_m_loop = graph_.odometry(node) * r.T_query_match;
  const gtsam::Vector3 offset = T_w_m_loop.translation() - graph_.odometry(match_node).translation();
  records_.back().accepted = false;
  records_.back().reason = "waiting";
  apply(consistency_.offer(records_.size() - 1, node, match_node, offset));
}

void LoopCloser::apply(const std::vector<LoopConsistency::Decision>& decisions) {
  for (const LoopConsistency::Decision& d : decisions) {
    LoopRecord& record = records_[d.record];
    if (d.accepted) {
      record.accepted = true;
      record.reason.clear();
      acceptLoop(d.query_node, d.match_node, record.T_query_match);
    } else {
      record.reason = "consistency";
      ++counts_.refused["consistency"];
    }
  }
}

void LoopCloser::acceptLoop(int query_node, int match_node, const gtsam::Pose3& T_query_match) {
  graph_.addLoop(query_node, match_node, T_query_match);
  ++counts_.accepted;
  ++counts_.optimisations;
  if (!graph_.optimise()) ++counts_.failed_optimisations;
  const gtsam::Pose3 correction = graph_.correction(graph_.size() - 1);
  std::vector<std::pair<TimeNs, gtsam::Pose3>> nodes;  // for the census's M6 (docs/census.md)
  for (int i = 0; i < graph_.size(); ++i) nodes.emplace_back(graph_.stamp(i), graph_.correction(i));
  std::lock_guard<std::mutex> lock(mutex_);
  map_from_odom_ = correction;
  ++accepted_loops_;
  node_corrections_ = std::move(nodes);
}

LoopResult LoopCloser::finish() {
  LoopResult out;
  if (finished_) return out;
  finished_ = true;
  queue_.close();
  apply(consistency_.finish());  // a streak still waiting at the end was never confirmed
  out.counts = counts_;
  out.counts.nodes_without_images = nodes_without_images_;
  out.counts.max_queue = queue_.maxQueued();
  out.counts.thread_cpu_s = queue_.threadCpuS();
  out.loops = records_;
  for (int i = 0; i < graph_.size(); ++i)
    out.nodes.push_back({graph_.stamp(i), graph_.odometry(i), graph_.estimate(i)});
  // Every frame corrected by the latest node at or before it (the first node's before it).
  size_t k = 0;
  for (const auto& [t, T] : frames_) {
    while (k + 1 < out.nodes.size() && out.nodes[k + 1].t_ns <= t) ++k;
    const gtsam::Pose3 correction =
        out.nodes.empty() ? gtsam::Pose3() : out.nodes[k].T_w_b_optimised * out.nodes[k].T_w_b_odom.inverse();
    out.frames_optimised.emplace_back(t, correction * T);
  }
  return out;
}

}  // namespace hvio::loop
