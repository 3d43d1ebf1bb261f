// The onboard pipeline as an object fed by messages (OpenVINS's feed_measurement_* shape):
// feedImu / feedPressure / feedImage in time order -> front-end -> estimator -> a sink.
// Sources live outside (io/asl_source.h for hvio-run, the Python readers through the
// extension for hvio run); the run folder is written by a sink (run_report.h).
//
// What it guards, because recordings are wrong in the ways real ones are (issue #17):
// - IMU samples that are not finite or outside the sensor's range are rejected and counted;
// - stamps that do not increase are dropped; a forward jump of a sensor clock beyond
//   stream.max_clock_jump_s starts a new segment: a fresh front-end and estimator (no velocity or
//   bias carried from before), marked in the trajectory and in run.json;
// - a stereo pair whose right image is missing runs as a left-only frame; frames after the
//   IMU stream ended are counted, not run blind.
// A frame is processed once the IMU has passed its stamp (or a later frame arrived), so the
// result does not depend on how a source orders messages of equal stamps.
#pragma once

#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "hvio/backend/vio_estimator.h"
#include "hvio/census/census_runner.h"
#include "hvio/frontend/camera_model.h"
#include "hvio/loop/loop_closer.h"
#include "hvio/runtime_options.h"

namespace hvio::pipeline {

/// The cameras the sequence was recorded with (the IMU noise comes from the config).
struct RigCalibration {
  frontend::CameraCalibration left;
  std::optional<frontend::CameraCalibration> right;  ///< stereo when set
};

enum class PipelineEventKind {
  kImuRejected,     ///< a sample not finite or outside imu range (first ones; all are counted)
  kStampDropped,    ///< a stamp not after the previous one of its stream
  kClockJump,       ///< a forward jump of a sensor clock beyond max_clock_jump_s
  kSegmentStart,    ///< the estimator restarted from a fresh state
  kUnpairedStereo,  ///< a left image without its right one (first ones)
  kBadFrame,        ///< an image that could not be decoded or used (first ones)
  kImuEnded,        ///< frames no IMU sample reaches (an outage, or after the IMU stream ended)
};
const char* toString(PipelineEventKind kind);

struct PipelineEvent {
  TimeNs t_ns = 0;
  PipelineEventKind kind = PipelineEventKind::kImuRejected;
  std::string detail;
  double size = 0;  ///< the fault's size where it has one (jump or gap in s, value)
};

/// One stretch of the run with one estimator: the first starts at the first frame.
struct Segment {
  int index = 0;
  TimeNs t_start_ns = 0;
  std::string reason;  ///< "start" or what restarted it
};

struct FrameTiming {
  TimeNs t_ns = 0;
  double frontend_ms = 0, backend_ms = 0, total_ms = 0;  ///< wall time (latency on this machine, load included)
  double frontend_cpu_ms = 0, backend_cpu_ms = 0;        ///< the pipeline thread's CPU time (the work itself)
};

/// Where the pipeline's outputs go as they are made.
class PipelineSink {
 public:
  virtual ~PipelineSink() = default;
  virtual void onSegment(const Segment& segment) = 0;
  virtual void onState(const backend::EstimatorState& state) = 0;
  virtual void onTiming(const FrameTiming& timing) = 0;
  /// Every frame's observations as the estimator gets them (stream.features_csv only).
  virtual void onFeatures(const FrameFeatures& features) {}
};

/// What one segment's estimator ended with.
struct SegmentResult {
  Segment segment;
  std::vector<backend::EstimatorEvent> events;
  std::vector<std::pair<TimeNs, gtsam::Pose3>> keyframes;
  std::vector<backend::LandmarkEstimate> landmarks;
  std::optional<backend::ExtrinsicEstimate> extrinsic;
  int reinitialisations = 0;
  std::optional<loop::LoopResult> loop;        ///< loop.enabled on a stereo rig
  std::optional<census::CensusResult> census;  ///< census.enabled (docs/census.md)
  nlohmann::json census_json;                  ///< census.json of the segment
};

struct PipelineCounts {
  int frames = 0, keyframes = 0, visual_keyframes = 0;
  long imu_samples = 0, pressure_samples = 0;
  int imu_rejected = 0, stamps_dropped = 0, unpaired_stereo = 0, unpaired_right = 0, bad_frames = 0;
  int frames_without_imu = 0, initialised_frames = 0;
};

/// Everything the run folder's run.json reports, typed.
struct PipelineSummary {
  bool stereo = false;
  PipelineCounts counts;
  std::vector<PipelineEvent> events;
  std::vector<SegmentResult> segments;
  std::map<std::string, int> warnings;   ///< front-end warnings by kind
  std::vector<std::string> bad_frames;   ///< the first ones, with why
  TimeNs t_first_ns = 0, t_last_ns = 0;  ///< first and last frame fed
  double visual_gap_s = 0;               ///< keyframe time without any visual factor
  double max_step_m = 0;                 ///< largest position step between consecutive frames
  double max_step_speed_mps = 0;         ///< the largest of step / time between consecutive frames
  std::vector<double> frame_cpu_ms, frontend_ms, backend_ms, total_ms;
  std::string loop_note;  ///< why loop closure did not run although enabled (mono)
};

class Pipeline {
 public:
  /// Sanity limits from options.imu (gyro_range_rps, accel_range_mps2) and options.stream.
  Pipeline(const RuntimeOptions& options, const RigCalibration& rig, PipelineSink* sink);
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  void feedImu(const ImuSample& sample);
  void feedPressure(const PressureSample& sample);
  /// A decoded 8-bit image of camera cam_id (0 left, 1 right); `error` non-empty: the image
  /// could not be decoded (the frame is counted as bad, the run goes on).
  /// `colour`: decodes the same image in colour, for the census's detector (left camera only).
  void feedImage(TimeNs t_ns, int cam_id, const cv::Mat& image, const std::string& error = "",
                 census::ColourDecoder colour = {});
  /// The end of the streams: frames still waiting are run or counted, the estimator finishes.
  void finish();

  const PipelineSummary& summary() const;
  bool isStereo() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hvio::pipeline
