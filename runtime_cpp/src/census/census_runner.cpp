#include "hvio/census/census_runner.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "hvio/core/errors.h"
#include "hvio/core/thread_clock.h"
#include "hvio/perception/detector.h"

namespace hvio::census {

namespace {

constexpr TimeNs kOracleMatchNs = 1'000'000;  // an annotation belongs to a frame within 1 ms

std::string detectorModelPath(const std::string& configured) {
  if (!configured.empty()) return configured;
  return HVIO_DEFAULT_DETECTOR_MODEL;
}

// The two rays of a stereo match meet (midpoint); nothing where they are parallel or behind.
std::optional<Eigen::Vector3d> stereoPoint(const FeatureObs& o, const Eigen::Isometry3d& T_c0_c1) {
  const Eigen::Vector3d d0(o.xn0.x, o.xn0.y, 1.0);
  const Eigen::Vector3d d1 = T_c0_c1.linear() * Eigen::Vector3d(o.xn1.x, o.xn1.y, 1.0);
  const Eigen::Vector3d b = T_c0_c1.translation();
  Eigen::Matrix<double, 3, 2> A;
  A << d0, -d1;
  const Eigen::Matrix2d AtA = A.transpose() * A;
  if (std::abs(AtA.determinant()) < 1e-12) return std::nullopt;
  const Eigen::Vector2d s = AtA.ldlt().solve(A.transpose() * b);
  if (s(0) <= 0 || s(1) <= 0) return std::nullopt;
  return Eigen::Vector3d(0.5 * (s(0) * d0 + b + s(1) * d1));
}

}  // namespace

OracleBoxes::OracleBoxes(const std::string& path, double time_offset_s) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": oracle boxes (census.oracle_boxes) cannot be read");
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw InputError(path + ": not JSON (" + e.what() + ")");
  }
  for (const char* key : {"images", "annotations", "categories"}) {
    if (!doc.contains(key) || !doc[key].is_array()) throw InputError(path + ": COCO field '" + key + "' missing");
  }
  for (const auto& c : doc["categories"]) {
    const int id = c.value("id", -1);
    if (id < 0 || id > 64) throw InputError(path + ": categories[].id " + c.dump() + " out of 0..64");
    if (static_cast<int>(class_names_.size()) <= id) class_names_.resize(id + 1);
    class_names_[id] = c.value("name", "class" + std::to_string(id));
  }
  const auto offset_ns = static_cast<TimeNs>(std::llround(time_offset_s * 1e9));
  std::map<long, TimeNs> image_t;
  for (const auto& im : doc["images"]) {
    if (!im.contains("timestamp_ns") || !im["timestamp_ns"].is_number_integer())
      throw InputError(path + ": images[].timestamp_ns missing or not an integer (image " + im.value("file_name", "?") +
                       ")");
    image_t[im.value("id", -1L)] = im["timestamp_ns"].get<TimeNs>() + offset_ns;
    boxes_[image_t[im.value("id", -1L)]];  // a frame without animals is a frame with no boxes
  }
  for (const auto& a : doc["annotations"]) {
    const auto it = image_t.find(a.value("image_id", -2L));
    if (it == image_t.end()) throw InputError(path + ": annotations[].image_id " + a.dump() + " names no image");
    const auto& bb = a.at("bbox");
    if (!bb.is_array() || bb.size() != 4) throw InputError(path + ": annotations[].bbox must be [x, y, w, h]");
    CensusBox b;
    b.class_id = a.value("category_id", 0);
    b.box_px = {bb[0].get<float>(), bb[1].get<float>(), bb[0].get<float>() + bb[2].get<float>(),
                bb[1].get<float>() + bb[3].get<float>()};
    boxes_[it->second].push_back(b);
  }
}

std::vector<CensusBox> OracleBoxes::at(TimeNs t_ns) const {
  auto it = boxes_.lower_bound(t_ns - kOracleMatchNs);
  if (it == boxes_.end() || std::llabs(it->first - t_ns) > kOracleMatchNs) return {};
  return it->second;
}

CensusRunner::CensusRunner(const CensusOptions& options, const frontend::CameraModel& left,
                           const frontend::CameraModel* right, const inference::OnnxRuntimeOptions& runtime)
    : o_(options),
      left_(left),
      map_(options, left),
      queue_(static_cast<size_t>(options.queue_capacity), [this](Input& in) { process(in); }) {
  if (right) {
    const Eigen::Matrix4d T = left.calibration().T_b_c.inverse() * right->calibration().T_b_c;
    Eigen::Isometry3d iso;
    iso.matrix() = T;
    T_c0_c1_ = iso;
  }
  if (!o_.oracle_boxes.empty()) {
    oracle_ = std::make_unique<OracleBoxes>(o_.oracle_boxes, o_.oracle_time_offset_s);
    class_names_ = oracle_->classNames();
  } else {
    perception::DetectorOptions d;
    d.score_threshold = static_cast<float>(std::min(0.3, o_.score_threshold));
    d.runtime = runtime;
    detector_ = std::make_unique<perception::Detector>(detectorModelPath(o_.model), d);
    class_names_ = detector_->contract().class_names;
  }
}

CensusRunner::~CensusRunner() { queue_.stop(); }

bool CensusRunner::due(TimeNs t_ns) const {
  return !finished_ && (!last_offered_t_ || nsToSeconds(t_ns - *last_offered_t_) >= o_.min_keyframe_interval_s);
}

bool CensusRunner::addKeyframe(TimeNs t_ns, const gtsam::Pose3& T_w_b, const cv::Mat& left,
                               const std::vector<FeatureObs>& obs, std::vector<Eigen::Vector3d> landmarks_w,
                               ColourDecoder colour) {
  if (!due(t_ns)) return false;
  last_offered_t_ = t_ns;
  ++offered_;
  if (!queue_.hasRoom()) {
    ++skipped_;  // the census thread is behind: this keyframe is not looked at
    return false;
  }
  Input in;
  in.frame.t_ns = t_ns;
  in.frame.T_w_b = T_w_b;
  in.frame.landmarks_w = std::move(landmarks_w);
  if (T_c0_c1_) {
    for (const auto& o : obs) {
      if (!o.has_right) continue;
      if (const auto p = stereoPoint(o, *T_c0_c1_)) in.frame.stereo.push_back({o.uv0, *p});
    }
  }
  if (!oracle_) {
    in.left = left.clone();  // a source may reuse its pixels
    in.colour = std::move(colour);
  }
  return queue_.push(std::move(in));
}

void CensusRunner::loopCorrected(Corrections corrections) {
  if (finished_) return;
  Input in;
  in.corrections = std::move(corrections);
  queue_.pushUncounted(std::move(in));
}

std::vector<int> CensusRunner::liveCounts() const {
  std::lock_guard<std::mutex> lock(live_mutex_);
  return live_counts_;
}

cv::Mat CensusRunner::colourOf(const Input& in) {
  if (in.colour) {
    try {
      cv::Mat bgr = in.colour();
      if (bgr.channels() == 3 && bgr.size() == in.left.size()) {
        ++colour_frames_;
        return bgr;
      }
    } catch (const InputError&) {  // the grey frame the pipeline decoded still serves
    }
  }
  if (in.left.channels() == 3) return in.left;
  cv::Mat bgr;
  cv::cvtColor(in.left, bgr, cv::COLOR_GRAY2BGR);  // a grey camera, or no colour source
  return bgr;
}

void CensusRunner::process(Input& in) {
  if (in.corrections) {
    map_.setCorrections(o_.deform_on_loop ? *in.corrections : Corrections{});
  } else {
    std::vector<CensusBox> boxes;
    if (oracle_) {
      boxes = oracle_->at(in.frame.t_ns);
    } else {
      cv::Mat bgr = colourOf(in);
      const double t0 = threadCpuMs();
      for (const auto& d : detector_->detect(bgr, in.frame.t_ns)) boxes.push_back({d.class_id, d.score, d.box_px});
      detector_cpu_s_ += (threadCpuMs() - t0) * 1e-3;
    }
    map_.addFrame(in.frame, boxes);
  }
  std::vector<int> live(class_names_.size(), 0);
  for (const Animal& a : map_.animals())
    if (a.class_id >= 0 && a.class_id < static_cast<int>(live.size())) ++live[a.class_id];
  std::lock_guard<std::mutex> lock(live_mutex_);
  live_counts_ = std::move(live);
}

CensusResult CensusRunner::finish(const Corrections& corrections) {
  CensusResult out;
  if (finished_) return out;
  finished_ = true;
  queue_.close();
  out.class_names = class_names_;
  out.deformed = o_.deform_on_loop && !corrections.nodes.empty();
  const Corrections applied = o_.deform_on_loop ? corrections : Corrections{};
  out.animals = map_.finish(applied);
  // Footprints and frames into the map frame by their frame's correction (the trajectory's rule).
  for (const Footprint& f : map_.footprints()) {
    const gtsam::Pose3 C = applied.at(f.t_ns);
    std::vector<Eigen::Vector2d> poly;
    for (const auto& p : f.xy_m) {
      const gtsam::Point3 q = C.transformFrom(gtsam::Point3(p.x(), p.y(), f.z_m));
      poly.emplace_back(q.x(), q.y());
    }
    out.footprints_w.push_back(std::move(poly));
  }
  out.counts = map_.counts();
  out.storage = map_.storage();
  out.keyframes_offered = offered_;
  out.keyframes_skipped = skipped_ + queue_.refused();
  out.colour_frames = colour_frames_;
  out.max_queue = queue_.maxQueued();
  out.thread_cpu_s = queue_.threadCpuS();
  out.detector_cpu_s = detector_cpu_s_;
  out.source = oracle_ ? "oracle " + o_.oracle_boxes : "detector " + detectorModelPath(o_.model);
  return out;
}

}  // namespace hvio::census
