#include "hvio/pipeline/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "hvio/backend/state_plausibility.h"
#include "hvio/core/errors.h"
#include "hvio/core/format.h"
#include "hvio/core/thread_clock.h"
#include "hvio/frontend/feature_descriptors.h"
#include "hvio/frontend/frontend.h"
#include "hvio/frontend/reliability_weight.h"
#include "hvio/pipeline/gyro_rotation.h"

namespace hvio::pipeline {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// The first few of each kind of fault become events; the rest are counted only, so a recording
// with a thousand bad rows gives a readable run.json.
constexpr int kEventsPerKind = 20;

backend::CameraGeometry geometryOf(const frontend::CameraCalibration& c) {
  backend::CameraGeometry g;
  g.T_b_c = gtsam::Pose3(c.T_b_c);
  g.fx = c.fx;
  g.fy = c.fy;
  g.cx = c.cx;
  g.cy = c.cy;
  return g;
}

// A frame waiting for the IMU to pass its stamp.
struct FrameJob {
  TimeNs t_ns = 0;
  cv::Mat left, right;  // right empty: mono, or a stereo pair whose right image is missing
  std::string error;
  census::ColourDecoder left_colour;  // the left image in colour, decoded only if the census looks
};

}  // namespace

const char* toString(PipelineEventKind kind) {
  switch (kind) {
    case PipelineEventKind::kImuRejected:
      return "imu_rejected";
    case PipelineEventKind::kStampDropped:
      return "stamp_dropped";
    case PipelineEventKind::kClockJump:
      return "clock_jump";
    case PipelineEventKind::kSegmentStart:
      return "segment_start";
    case PipelineEventKind::kUnpairedStereo:
      return "unpaired_stereo";
    case PipelineEventKind::kBadFrame:
      return "bad_frame";
    case PipelineEventKind::kImuEnded:
      return "no_imu";
  }
  return "unknown";
}

struct Pipeline::Impl {
  RuntimeOptions options;
  RigCalibration rig;
  PipelineSink* sink;
  const StreamOptions& limits;
  frontend::CameraModel left_model;
  std::optional<frontend::CameraModel> right_model;
  bool use_gyro_prior;

  // The current segment's estimator and front-end (rebuilt by startSegment).
  std::unique_ptr<frontend::Frontend> fe;
  std::unique_ptr<backend::VioEstimator> est;
  std::unique_ptr<loop::LoopCloser> loop_closer;       // loop.enabled, stereo: one per segment
  std::shared_ptr<const loop::Vocabulary> vocabulary;  // loop.place_recognition bow: read once
  std::unique_ptr<census::CensusRunner> census;        // census.enabled: one per segment (docs/census.md)
  int census_loops_seen = 0;                           // the loop closer's accepted loops the census has moved by
  GyroRotation gyro;
  std::optional<frontend::LearnedWeight> learned_weight;  // estimator.weight_mode learned
  int segment_index = -1;
  Segment current_segment;
  bool finished = false;
  bool in_imu_outage = false;

  std::deque<ImuSample> imu_queue;
  std::deque<PressureSample> pressure_queue;
  std::deque<FrameJob> frame_queue;
  std::optional<FrameJob> pending_left;  // stereo: waiting for the right image of its stamp
  std::optional<TimeNs> last_imu_t, last_pressure_t, last_image_t[2], last_frame_t;
  std::optional<backend::EstimatorState> last_state;
  std::map<PipelineEventKind, int> n_events;
  PipelineSummary out;

  Impl(const RuntimeOptions& o, const RigCalibration& r, PipelineSink* s)
      : options(o), rig(r), sink(s), limits(options.stream), left_model(r.left) {
    if (!sink) throw std::invalid_argument("Pipeline: sink is null");
    if (rig.right) right_model.emplace(*rig.right);
    use_gyro_prior = options.frontend.klt.imu_rotation_prior || options.frontend.ransac.use_rotation_prior;
    out.stereo = rig.right.has_value();
    if (options.estimator.weight_mode == backend::WeightMode::Learned) {
      learned_weight.emplace(frontend::reliabilityModelPath(options.inference.reliability_model), options.inference);
    }
  }

  void event(TimeNs t, PipelineEventKind kind, const std::string& detail, double size = 0) {
    if (n_events[kind]++ < kEventsPerKind) out.events.push_back({t, kind, detail, size});
  }

  // --- inputs ----------------------------------------------------------------------------
  bool imuSane(const ImuSample& s) {
    std::string why;
    if (backend::imuSampleSane(s, options.imu, &why)) return true;
    ++out.counts.imu_rejected;
    event(s.t_ns, PipelineEventKind::kImuRejected, "IMU sample " + why + "; rejected");
    return false;
  }

  // A stamp that does not increase is dropped (true: keep the message).
  bool stampIncreases(std::optional<TimeNs>& last, TimeNs t, const char* stream) {
    if (last && t <= *last) {
      ++out.counts.stamps_dropped;
      event(t, PipelineEventKind::kStampDropped,
            std::string(stream) + " stamp " + std::to_string(t) + " ns is not after the previous " +
                std::to_string(*last) + " ns; dropped");
      return false;
    }
    last = t;
    return true;
  }

  void feedImu(const ImuSample& s) {
    if (!imuSane(s) || !stampIncreases(last_imu_t, s.t_ns, "IMU")) return;
    imu_queue.push_back(s);
    ++out.counts.imu_samples;
    flushPendingLeft(s.t_ns);
    runReadyFrames();
  }

  void feedPressure(const PressureSample& s) {
    if (!std::isfinite(s.depth_m) && !std::isfinite(s.pressure_pa)) return;
    if (!stampIncreases(last_pressure_t, s.t_ns, "pressure")) return;
    if (options.estimator.use_depth) pressure_queue.push_back(s);
    ++out.counts.pressure_samples;
    flushPendingLeft(s.t_ns);
  }

  void feedImage(TimeNs t, int cam, const cv::Mat& image, const std::string& error, census::ColourDecoder colour) {
    if (cam < 0 || cam > 1 || (cam == 1 && !rig.right)) {
      throw InputError("image of camera " + std::to_string(cam) + " for a rig of " + std::to_string(rig.right ? 2 : 1) +
                       " camera(s)");
    }
    if (!stampIncreases(last_image_t[cam], t, cam == 0 ? "cam0" : "cam1")) return;
    if (!rig.right) {
      queueFrame({t, image, {}, error, std::move(colour)});
      return;
    }
    if (cam == 0) {
      flushPendingLeft(t);
      pending_left = FrameJob{t, image, {}, error, std::move(colour)};
      return;
    }
    if (pending_left && pending_left->t_ns == t) {
      pending_left->right = image;
      if (pending_left->error.empty()) pending_left->error = error;
      queueFrame(std::move(*pending_left));
      pending_left.reset();
    } else {
      ++out.counts.unpaired_right;  // a right image without its left one cannot be used
    }
  }

  // A left image still waiting when a later message arrives has lost its right partner.
  void flushPendingLeft(TimeNs t_now) {
    if (!pending_left || pending_left->t_ns >= t_now) return;
    ++out.counts.unpaired_stereo;
    event(pending_left->t_ns, PipelineEventKind::kUnpairedStereo,
          "left image without its right one; run as a left-only frame");
    queueFrame(std::move(*pending_left));
    pending_left.reset();
  }

  void queueFrame(FrameJob job) {
    if (out.t_last_ns == 0) out.t_first_ns = job.t_ns;
    out.t_last_ns = std::max(out.t_last_ns, job.t_ns);
    frame_queue.push_back(std::move(job));
    runReadyFrames();
  }

  // Frames run once the IMU has passed their stamp. One the IMU has not reached after
  // max_frame_wait_s (an outage) or by the end of the streams is run only if the IMU stopped
  // less than max_imu_gap_s before it; otherwise it is counted, not run blind.
  void runReadyFrames() {
    while (!frame_queue.empty()) {
      const FrameJob& f = frame_queue.front();
      const bool imu_passed = last_imu_t && *last_imu_t > f.t_ns;
      const bool waited = frame_queue.back().t_ns - f.t_ns > secondsToNs(limits.max_frame_wait_s);
      if (!imu_passed && !waited && !finished) return;
      FrameJob job = std::move(frame_queue.front());
      frame_queue.pop_front();
      const bool imu_near = last_imu_t && job.t_ns - *last_imu_t <= secondsToNs(options.estimator.max_imu_gap_s);
      if (imu_passed || imu_near) {
        in_imu_outage = false;
        runFrame(job);
        continue;
      }
      ++out.counts.frames_without_imu;
      if (!in_imu_outage) {  // one event per outage
        event(job.t_ns, PipelineEventKind::kImuEnded,
              "no IMU reaches this frame (last sample " + (last_imu_t ? std::to_string(*last_imu_t) + " ns" : "none") +
                  "): frames without IMU are not run");
      }
      in_imu_outage = true;
    }
  }

  // --- segments --------------------------------------------------------------------------
  void closeSegment() {
    if (!est) return;
    est->finish();  // a mono start-up window the segment did not fill
    for (const auto& earlier : est->takeDelayedStates()) emitState(earlier);
    SegmentResult r;
    r.segment = current_segment;
    r.events = est->events();
    r.keyframes = est->keyframePoses();
    r.landmarks = est->landmarks();
    r.extrinsic = est->extrinsicEstimate();
    r.reinitialisations = est->reinitCount();
    if (loop_closer) r.loop = loop_closer->finish();
    loop_closer.reset();
    finishCensus(r);
    out.segments.push_back(std::move(r));
    est.reset();
  }

  void startSegment(TimeNs t, const std::string& reason) {
    closeSegment();
    ++segment_index;
    fe = std::make_unique<frontend::Frontend>(options.frontend, rig.left, rig.right);
    backend::RigGeometry geometry;
    geometry.cameras.push_back(geometryOf(rig.left));
    if (rig.right) geometry.cameras.push_back(geometryOf(*rig.right));
    est = std::make_unique<backend::VioEstimator>(options.estimator, options.imu, geometry);
    startLoopCloser();
    if (options.census.enabled) {
      census = std::make_unique<census::CensusRunner>(options.census, left_model, right_model ? &*right_model : nullptr,
                                                      options.inference);
      census_loops_seen = 0;
    }
    gyro = GyroRotation();
    last_state.reset();
    // IMU and pressure from before a jump belong to the old clock.
    const TimeNs keep_from = t - secondsToNs(limits.max_clock_jump_s);
    while (!imu_queue.empty() && imu_queue.front().t_ns < keep_from) imu_queue.pop_front();
    while (!pressure_queue.empty() && pressure_queue.front().t_ns < keep_from) pressure_queue.pop_front();
    current_segment = {segment_index, t, reason};
    if (segment_index > 0) event(t, PipelineEventKind::kSegmentStart, "estimator restarted: " + reason);
    sink->onSegment(current_segment);
  }

  // Loop closure runs on stereo rigs only: its database keeps stereo points.
  void startLoopCloser() {
    if (!options.loop.enabled) return;
    if (!right_model) {
      out.loop_note = "loop closure needs a stereo rig; not run on this mono one";
      return;
    }
    if (options.loop.place_recognition == loop::PlaceRecognition::Bow && !vocabulary)
      vocabulary = loop::loadVocabulary(options.loop);
    loop_closer =
        std::make_unique<loop::LoopCloser>(options.loop, loop::StereoRig{left_model, *right_model}, vocabulary);
  }

  // --- census (docs/census.md): keyframes in, animals moved by the loop's corrections (M6) out
  void offerCensus(const backend::EstimatorState& state, const FrameJob& job, const FrameFeatures& features) {
    if (census && loop_closer && loop_closer->acceptedLoops() != census_loops_seen) {
      census_loops_seen = loop_closer->acceptedLoops();  // a loop was accepted: the animals move (M6) now
      census->loopCorrected({loop_closer->nodeCorrections()});
    }
    if (!census || !state.initialised || !state.is_keyframe || !census->due(state.t_ns)) return;
    std::vector<Eigen::Vector3d> landmarks_w;
    for (const auto& l : est->landmarks()) landmarks_w.push_back(l.p_w);
    census->addKeyframe(state.t_ns, state.T_w_b, job.left, features.obs, std::move(landmarks_w),
                        job.left_colour);  // never blocks
  }

  void finishCensus(SegmentResult& r) {
    if (!census) return;
    census::Corrections corrections;
    if (r.loop) {
      for (const auto& n : r.loop->nodes)
        corrections.nodes.emplace_back(n.t_ns, n.T_w_b_optimised * n.T_w_b_odom.inverse());
    }
    r.census = census->finish(corrections);
    r.census_json = census::censusSummaryJson(*r.census, options.census);
    census.reset();
  }

  // --- one frame -------------------------------------------------------------------------
  void runFrame(FrameJob& job) {
    const TimeNs t = job.t_ns;
    if (!est) {
      startSegment(t, segment_index < 0 ? "start" : "restart");
    } else if (last_frame_t && t - *last_frame_t > secondsToNs(limits.max_clock_jump_s)) {
      const double jump_s = nsToSeconds(t - *last_frame_t);
      event(t, PipelineEventKind::kClockJump, "camera clock jumped " + fixed(jump_s, 3) + " s forward", jump_s);
      startSegment(t, "clock jump of " + fixed(jump_s, 3) + " s");
    }
    last_frame_t = t;
    const std::optional<Eigen::Matrix3d> R_c1_c0 = drainSensors(t);
    runFrontendAndEstimator(job, R_c1_c0 ? &*R_c1_c0 : nullptr);
  }

  // IMU and pressure up to the frame into the estimator; returns the gyro's camera rotation.
  std::optional<Eigen::Matrix3d> drainSensors(TimeNs t) {
    for (; !imu_queue.empty() && imu_queue.front().t_ns <= t; imu_queue.pop_front()) {
      est->addImu(imu_queue.front());
      if (use_gyro_prior) gyro.addImu(imu_queue.front());
    }
    for (; !pressure_queue.empty() && pressure_queue.front().t_ns <= t; pressure_queue.pop_front()) {
      est->addPressure(pressure_queue.front());
    }
    if (!use_gyro_prior) return std::nullopt;
    const std::optional<Eigen::Matrix3d> R_b0_b1 = gyro.take(t);
    if (!R_b0_b1) return std::nullopt;
    return cameraRotation(*R_b0_b1, rig.left.T_b_c.topLeftCorner<3, 3>());
  }

  void badFrame(TimeNs t, const std::string& why) {
    ++out.counts.bad_frames;
    if (out.bad_frames.size() < kEventsPerKind) out.bad_frames.push_back(why);
    event(t, PipelineEventKind::kBadFrame, why);
  }

  // The back-end wants undistorted normalised coordinates; the front-end owns the models.
  void normalise(std::vector<FeatureObs>& obs) const {
    obs.erase(std::remove_if(obs.begin(), obs.end(),
                             [&](FeatureObs& o) {
                               cv::Point2d xy;
                               if (!left_model.undistortToNormalised(o.uv0, &xy)) return true;
                               o.xn0 = cv::Point2f(static_cast<float>(xy.x), static_cast<float>(xy.y));
                               if (o.has_right) {
                                 if (right_model && right_model->undistortToNormalised(o.uv1, &xy)) {
                                   o.xn1 = cv::Point2f(static_cast<float>(xy.x), static_cast<float>(xy.y));
                                 } else {
                                   o.has_right = false;
                                 }
                               }
                               return false;
                             }),
              obs.end());
  }

  void runFrontendAndEstimator(FrameJob& job, const Eigen::Matrix3d* rotation_prior) {
    const TimeNs t = job.t_ns;
    const auto t0 = Clock::now();
    const double cpu_fe0_ms = threadCpuMs();
    frontend::FrontendResult fr;
    try {
      if (!job.error.empty()) throw InputError(job.error);
      // Only keyframes reach the graph: stereo matching for the others would be thrown away.
      const frontend::Frontend::StereoWanted for_keyframes = [&](bool fe_keyframe) {
        return est->wantsKeyframe(t, fe_keyframe);
      };
      fr = job.right.empty() ? fe->processMono(t, job.left, rotation_prior)
                             : fe->processStereo(t, job.left, job.right, rotation_prior, for_keyframes);
    } catch (const InputError& e) {
      badFrame(t, e.what());  // a broken image mid-run is a gap, not the end of the dive
      return;
    }
    countWarnings(fr);
    normalise(fr.features.obs);
    if (learned_weight)
      learned_weight->apply(&fr.features.obs, options.estimator.learned_share);  // one batch per frame (M3)
    // Map reuse (estimator.map_reuse, docs/estimator.md): descriptors where a keyframe may come.
    if (est->wantsDescriptors() && est->wantsKeyframe(t, fr.features.is_keyframe)) {
      frontend::describeFeatures(job.left, &fr.features.obs);
    }
    if (options.stream.features_csv) sink->onFeatures(fr.features);
    const double fe_ms = msSince(t0);
    const auto t1 = Clock::now();
    const double cpu_be0_ms = threadCpuMs();
    const backend::EstimatorState state = est->addFrame(fr.features);
    const double be_cpu_ms = threadCpuMs() - cpu_be0_ms, fe_cpu_ms = cpu_be0_ms - cpu_fe0_ms;
    const double be_ms = msSince(t1);
    if (use_gyro_prior && state.initialised) gyro.setGyroBias(state.bias.gyroscope());
    for (const auto& earlier : est->takeDelayedStates()) emitState(earlier);  // the mono start-up window
    emitState(state);
    if (loop_closer && state.initialised && state.is_keyframe && !job.right.empty()) {
      loop_closer->addKeyframe(t, state.T_w_b, job.left, job.right);  // never blocks
    }
    offerCensus(state, job, fr.features);
    sink->onTiming({t, fe_ms, be_ms, fe_ms + be_ms, fe_cpu_ms, be_cpu_ms});
    out.frame_cpu_ms.push_back(fe_cpu_ms + be_cpu_ms);
    out.frontend_ms.push_back(fe_ms);
    out.backend_ms.push_back(be_ms);
    out.total_ms.push_back(fe_ms + be_ms);
    ++out.counts.frames;
    if (state.is_keyframe) {
      ++out.counts.keyframes;
      out.counts.visual_keyframes += state.n_visual_factors > 0;
    }
  }

  void countWarnings(const frontend::FrontendResult& fr) {
    for (const auto& w : fr.warnings) ++out.warnings[w.category()];
  }

  void emitState(const backend::EstimatorState& s) {
    if (s.initialised) {
      ++out.counts.initialised_frames;
      if (last_state && last_state->initialised) {
        const double step = (s.T_w_b.translation() - last_state->T_w_b.translation()).norm();
        const double dt_s = std::max(1e-6, nsToSeconds(s.t_ns - last_state->t_ns));
        const double step_m = std::isfinite(step) ? step : 1e300;
        out.max_step_m = std::max(out.max_step_m, step_m);
        out.max_step_speed_mps = std::max(out.max_step_speed_mps, step_m / dt_s);
        if (s.is_keyframe && s.n_visual_factors == 0) out.visual_gap_s += nsToSeconds(s.t_ns - last_state->t_ns);
      }
      last_state = s;
      if (loop_closer) loop_closer->noteFrame(s.t_ns, s.T_w_b);
    }
    sink->onState(s);
  }

  void finish() {
    if (finished) return;
    finished = true;
    if (pending_left) flushPendingLeft(pending_left->t_ns + 1);
    runReadyFrames();
    closeSegment();
  }
};

Pipeline::Pipeline(const RuntimeOptions& options, const RigCalibration& rig, PipelineSink* sink)
    : impl_(std::make_unique<Impl>(options, rig, sink)) {}
Pipeline::~Pipeline() = default;

void Pipeline::feedImu(const ImuSample& s) { impl_->feedImu(s); }
void Pipeline::feedPressure(const PressureSample& s) { impl_->feedPressure(s); }
void Pipeline::feedImage(TimeNs t, int cam, const cv::Mat& image, const std::string& error,
                         census::ColourDecoder colour) {
  impl_->feedImage(t, cam, image, error, std::move(colour));
}
void Pipeline::finish() { impl_->finish(); }
const PipelineSummary& Pipeline::summary() const { return impl_->out; }
bool Pipeline::isStereo() const { return impl_->rig.right.has_value(); }

}  // namespace hvio::pipeline
