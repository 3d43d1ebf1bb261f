// The census beside the pipeline (docs/census.md): the pipeline thread hands each initialised
// keyframe (pose, left image, its stereo matches, the map's landmarks) to the census thread
// through a queue that never blocks: when queue_capacity keyframes are waiting, the next one
// is skipped and counted. The census thread runs the detector (or looks the frame up in the
// simulator's annotations, census.oracle_boxes) and feeds the CensusMap (census_map.h), which
// merges as it goes; a loop correction (loopCorrected) goes through the same queue, never skipped,
// and moves the mapped animals (M6) in the census thread.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "hvio/census/census_map.h"
#include "hvio/core/features.h"
#include "hvio/core/worker_queue.h"
#include "hvio/inference/onnx_model.h"

namespace hvio::perception {
class Detector;
}

namespace hvio::census {

/// Boxes of the simulator's COCO annotations by pipeline time (instance boxes = a perfect detector).
class OracleBoxes {
 public:
  /// Throws InputError naming the file and field when it is not COCO with timestamp_ns images.
  OracleBoxes(const std::string& coco_path, double time_offset_s);
  /// The boxes of the frame at t_ns (within 1 ms), none when the file has no such frame.
  std::vector<CensusBox> at(TimeNs t_ns) const;
  const std::vector<std::string>& classNames() const { return class_names_; }

 private:
  std::map<TimeNs, std::vector<CensusBox>> boxes_;
  std::vector<std::string> class_names_;
};

struct CensusResult {
  std::vector<std::string> class_names;
  std::vector<Animal> animals;                             ///< in the map frame (M6 applied)
  std::vector<std::vector<Eigen::Vector2d>> footprints_w;  ///< census frames' seabed footprints, map frame
  CensusCounts counts;
  CensusStorage storage;  ///< what the map held at the end (bounded: docs/census.md)
  int keyframes_offered = 0, keyframes_skipped = 0;
  int colour_frames = 0;  ///< frames the detector saw in colour (the rest: grey as three channels)
  size_t max_queue = 0;
  double thread_cpu_s = 0, detector_cpu_s = 0;
  std::string source;     ///< "detector <model>" or "oracle <file>"
  bool deformed = false;  ///< loop corrections applied (M6)
};

/// Decodes a keyframe's image in colour (BGR) on demand; throws InputError when it cannot.
using ColourDecoder = std::function<cv::Mat()>;

class CensusRunner {
 public:
  /// `right`: the stereo rig's right camera (stereo depth inside boxes); null on a mono rig.
  /// Loads the detector or the oracle boxes now: ModelError / InputError before the run starts.
  CensusRunner(const CensusOptions& options, const frontend::CameraModel& left, const frontend::CameraModel* right,
               const inference::OnnxRuntimeOptions& runtime);
  ~CensusRunner();  ///< stops the thread (what is queued is dropped)
  CensusRunner(const CensusRunner&) = delete;
  CensusRunner& operator=(const CensusRunner&) = delete;

  /// Whether a keyframe at t_ns would be looked at (min_keyframe_interval_s): the caller skips
  /// gathering the map's landmarks for one that would not.
  bool due(TimeNs t_ns) const;
  /// A keyframe: its live pose, left image (grey or BGR), its observations (stereo matches with
  /// has_right) and the map's landmarks. `colour`, when set, decodes the left image in colour
  /// (BGR) in the census thread: the detector learnt the species in colour, the pipeline
  /// decodes grey. Never blocks; false when skipped.
  bool addKeyframe(TimeNs t_ns, const gtsam::Pose3& T_w_b, const cv::Mat& left, const std::vector<FeatureObs>& obs,
                   std::vector<Eigen::Vector3d> landmarks_w, ColourDecoder colour = {});
  /// A loop was accepted: the corrections of every pose-graph node so far. Queued (never
  /// skipped, never blocks); the census thread moves the animals (M6) and merges again.
  void loopCorrected(Corrections corrections);
  /// The animals counted so far, thread-safe (updated after each census frame).
  std::vector<int> liveCounts() const;
  /// Waits for the queue to drain; the animals moved by `corrections` (M6, when deform_on_loop) and merged.
  CensusResult finish(const Corrections& corrections);

 private:
  struct Input {
    CensusFrame frame;
    cv::Mat left;
    ColourDecoder colour;
    std::optional<Corrections> corrections;  // set: a loop correction, not a frame
  };
  void process(Input& in);
  cv::Mat colourOf(const Input& in);

  CensusOptions o_;
  frontend::CameraModel left_;
  std::optional<Eigen::Isometry3d> T_c0_c1_;
  std::unique_ptr<perception::Detector> detector_;
  std::unique_ptr<OracleBoxes> oracle_;
  std::vector<std::string> class_names_;
  CensusMap map_;
  std::optional<TimeNs> last_offered_t_;
  int offered_ = 0, skipped_ = 0, colour_frames_ = 0;
  bool finished_ = false;
  double detector_cpu_s_ = 0;
  mutable std::mutex live_mutex_;
  std::vector<int> live_counts_;
  WorkerQueue<Input> queue_;  // last: its thread works on the members above
};

/// run.json's `census` and the files of the run folder: animals.csv, census.json (per species:
/// count, coverage area, density, density centre; the sub-region grid).
nlohmann::json censusSummaryJson(const CensusResult& r, const CensusOptions& o);
std::string animalsCsv(const CensusResult& r);

}  // namespace hvio::census
