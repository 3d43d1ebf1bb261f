#include "hvio/frontend/frontend.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "hvio/core/errors.h"
#include "hvio/core/thread_clock.h"
#include "hvio/frontend/evidence.h"
#include "hvio/frontend/feature_detector.h"
#include "hvio/frontend/flow_consistency.h"
#include "hvio/frontend/image_filter.h"
#include "hvio/frontend/image_quality.h"
#include "hvio/frontend/outlier_rejection.h"
#include "hvio/frontend/reliability_weight.h"
#include "hvio/frontend/stereo_matcher.h"

namespace hvio::frontend {
namespace {

// Tracks closer than this to the image border are lost (KLT's window would leave the image).
constexpr float kTrackBorderPx = 1.0f;

// Global gain and offset to mean 128, std 48: one affine map per image, so KLT's brightness
// constancy holds across exposure changes without CLAHE's tile-wise (content-dependent) mapping.
cv::Mat normaliseBrightness(const cv::Mat& grey, double mean, double std) {
  cv::Mat out;
  const double gain = brightnessGain(std);
  grey.convertTo(out, CV_8U, gain, 128.0 - gain * mean);
  return out;
}

}  // namespace

std::string toString(WarningKind kind) {
  switch (kind) {
    case WarningKind::kDegenerateFrame:
      return "degenerate frame";
    case WarningKind::kFewFeatures:
      return "few features";
  }
  return "unknown";
}

std::string FrontendWarning::category() const { return cam + ": " + toString(kind); }

std::string FrontendWarning::message() const {
  return "t_ns=" + std::to_string(t_ns) + " " + category() + ", " + detail;
}

cv::Mat Frontend::trackImage(const cv::Mat& smooth, const ImageQuality& q) const {
  const auto& k = options_.klt;
  if (k.highpass_px > 0) return trackingImage(smooth, k.highpass_px);
  // The pre-filter keeps the mean; the std it lowers by the noise's share only (a few %).
  return k.normalise_brightness ? normaliseBrightness(smooth, q.mean, q.std) : smooth;
}

Frontend::Frontend(FrontendOptions options, CameraCalibration left, std::optional<CameraCalibration> right)
    : options_(std::move(options)), left_(std::move(left)), keyframes_(options_.keyframe) {
  options_.validate("FrontendOptions");
  if (right) {
    right_.emplace(*right);
    StereoCalibration s{left_.calibration(), *right};
    T_c1_c0_ = s.T_c0_c1().inverse();
    if (T_c1_c0_.translation().norm() < 1e-6) {
      throw InputError("stereo calibration " + left_.calibration().name + "/" + right->name +
                       ": baseline is zero (T_b_c of both cameras equal)");
    }
  }
  if (options_.detector.clahe) {
    clahe_ = cv::createCLAHE(options_.detector.clahe_clip_limit,
                             cv::Size(options_.detector.clahe_tiles, options_.detector.clahe_tiles));
  }
}

Frontend::~Frontend() = default;
Frontend::Frontend(Frontend&&) noexcept = default;
Frontend& Frontend::operator=(Frontend&&) noexcept = default;

void Frontend::reset() {
  tracks_.clear();
  prev_pyr_.clear();
  anchors_.clear();
  has_prev_ = false;
  keyframes_.reset();
}

cv::Mat Frontend::toGrey(const cv::Mat& image, const CameraModel& cam, const char* which) const {
  const auto& c = cam.calibration();
  if (image.empty()) throw InputError(std::string(which) + " image (" + c.name + ") is empty");
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    throw InputError(std::string(which) + " image (" + c.name + ") must be 8-bit grey or BGR, got type " +
                     std::to_string(image.type()));
  }
  if (image.cols != c.width || image.rows != c.height) {
    throw InputError(std::string(which) + " image (" + c.name + ") is " + std::to_string(image.cols) + "x" +
                     std::to_string(image.rows) + ", the calibration says " + std::to_string(c.width) + "x" +
                     std::to_string(c.height));
  }
  if (image.channels() == 1) return image;
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

std::vector<unsigned char> Frontend::refineFromAnchors(const Pyramid& pyr, const std::vector<size_t>& idx,
                                                       std::vector<cv::Point2f>* pts) {
  std::vector<unsigned char> ok(idx.size(), 1);
  const auto& o = options_.klt;
  std::map<std::int64_t, std::vector<size_t>> groups;  // anchor frame -> positions in idx
  for (size_t k = 0; k < idx.size(); ++k) {
    const Track& t = tracks_[idx[k]];
    // Anchored in the previous frame: the frame-to-frame result already is the anchored one.
    if (t.anchor_frame + 2 < frame_no_ && anchors_.count(t.anchor_frame)) groups[t.anchor_frame].push_back(k);
  }
  const cv::Size win(o.window_px, o.window_px);
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, o.max_iterations, o.epsilon);
  std::vector<cv::Point2f> from, to;
  std::vector<unsigned char> st;
  std::vector<float> err;
  for (const auto& [frame, ks] : groups) {
    from.clear();
    to.clear();
    for (size_t k : ks) {
      from.push_back(tracks_[idx[k]].anchor_uv);
      to.push_back((*pts)[idx[k]]);
    }
    // Full resolution only: the frame-to-frame result is already within a pixel or so.
    cv::calcOpticalFlowPyrLK(anchors_.at(frame), pyr, from, to, st, err, win, 0, crit, cv::OPTFLOW_USE_INITIAL_FLOW);
    for (size_t m = 0; m < ks.size(); ++m) {
      cv::Point2f& p = (*pts)[idx[ks[m]]];
      const float shift = std::hypot(to[m].x - p.x, to[m].y - p.y);
      if (!st[m] || !(shift <= o.max_anchor_shift_px)) {
        ok[ks[m]] = 0;
      } else {
        p = to[m];
      }
    }
  }
  return ok;
}

FrontendResult Frontend::processStereo(TimeNs t_ns, const cv::Mat& left, const cv::Mat& right,
                                       const Eigen::Matrix3d* R_c_prev, const StereoWanted& stereo_wanted) {
  if (!right_) throw InputError("processStereo called on a mono front-end (no right calibration given)");
  return process(t_ns, left, &right, R_c_prev, stereo_wanted ? &stereo_wanted : nullptr);
}

FrontendResult Frontend::processMono(TimeNs t_ns, const cv::Mat& image, const Eigen::Matrix3d* R_c_prev) {
  return process(t_ns, image, nullptr, R_c_prev, nullptr);
}

// One frame's intermediate results, passed through the steps of process().
struct Frontend::FrameWork {
  TimeNs t_ns = 0;
  std::int64_t frame = 0;
  cv::Mat grey, grey_r;
  ImageQuality q;
  cv::Mat smooth, proc;  ///< pre-filtered; contrast-normalised for detection
  Pyramid pyr;
  std::vector<cv::Point2f> from, cur;  ///< positions of tracks_ in the previous and this frame
  std::vector<float> fb_error_px;      ///< KLT's forward-backward error per track of tracks_
  std::vector<size_t> idx;             ///< tracks_ that passed KLT, the anchors and the flow check
  std::vector<Track> kept;             ///< continued and new tracks
  std::vector<float> fb_kept;
  KeyframeDecision kf;
  bool use_right = false;
  StereoMatches st;
  FrontendResult out;
};

void Frontend::preprocess(FrameWork& f) const {
  // Contrast normalisation for detection (CLAHE), brightness normalisation for tracking. Both on
  // the pre-filtered image (noise and 1-px specks out) when prefilter_sigma_px > 0.
  f.smooth = gaussianPrefilter(f.grey, options_.klt.prefilter_sigma_px);
  if (clahe_)
    clahe_->apply(f.smooth, f.proc);
  else
    f.proc = f.smooth;
  f.pyr = buildPyramid(trackImage(f.smooth, f.q), options_.klt);
}

void Frontend::trackPrevious(const Eigen::Matrix3d* R, FrameWork& f) {
  const auto& opt = options_;
  FrontendStats& stats = f.out.stats;
  f.from.resize(tracks_.size());
  for (size_t i = 0; i < tracks_.size(); ++i) f.from[i] = tracks_[i].uv;
  std::vector<cv::Point2f> guess;
  if (R != nullptr && opt.klt.imu_rotation_prior) {  // where the point goes if it were at infinity
    guess = f.from;
    for (size_t i = 0; i < f.from.size(); ++i) {
      Eigen::Vector3d b;
      cv::Point2d uv;
      if (left_.unproject(f.from[i], &b) && left_.project(*R * b, &uv)) guess[i] = cv::Point2f(uv);
    }
  }
  // Frame-to-frame KLT with the forward-backward check and the SNR gate.
  const KltResult klt = trackForwardBackward(prev_pyr_, f.pyr, f.from, guess.empty() ? nullptr : &guess, opt.klt,
                                             opt.klt.max_fb_error_px);
  std::vector<size_t> idx_fb;
  const double snr_gate = opt.klt.min_track_snr * prev_noise_grad_var_;
  for (size_t i = 0; i < f.from.size(); ++i) {
    if (!std::isfinite(klt.fb_error_px[i]) || !left_.inImage(klt.pts[i], kTrackBorderPx)) {
      ++stats.lost_klt;
    } else if (!klt.ok[i]) {
      ++stats.rejected_fb;
    } else if (snr_gate > 0 && !(klt.min_eig[i] >= snr_gate)) {
      ++stats.rejected_snr;
    } else {
      idx_fb.push_back(i);
    }
  }
  f.fb_error_px = klt.fb_error_px;
  // Drift-free refinement from each track's anchor frame.
  f.cur = klt.pts;
  if (opt.klt.anchor_frames > 0) {
    const std::vector<unsigned char> ok = refineFromAnchors(f.pyr, idx_fb, &f.cur);
    std::vector<size_t> keep;
    for (size_t k = 0; k < idx_fb.size(); ++k) {
      if (ok[k] && left_.inImage(f.cur[idx_fb[k]], kTrackBorderPx))
        keep.push_back(idx_fb[k]);
      else
        ++stats.rejected_anchor;
    }
    idx_fb = std::move(keep);
  }
  // Local flow consistency among the tracks that passed the checks so far.
  f.idx.clear();
  if (opt.klt.max_flow_deviation_px <= 0) {
    f.idx = std::move(idx_fb);
    return;
  }
  std::vector<cv::Point2f> a(idx_fb.size()), b(idx_fb.size());
  for (size_t k = 0; k < idx_fb.size(); ++k) {
    a[k] = f.from[idx_fb[k]];
    b[k] = f.cur[idx_fb[k]];
  }
  const std::vector<unsigned char> ok = flowConsistent(a, b, opt.klt.flow_neighbours, opt.klt.max_flow_deviation_px,
                                                       nullptr, opt.klt.flow_deviation_fraction);
  for (size_t k = 0; k < idx_fb.size(); ++k) {
    if (ok[k])
      f.idx.push_back(idx_fb[k]);
    else
      ++stats.rejected_flow;
  }
}

void Frontend::rejectGeometricOutliers(const Eigen::Matrix3d* R, FrameWork& f) const {
  // On undistorted coordinates; the survivors continue their tracks.
  FrontendStats& stats = f.out.stats;
  std::vector<cv::Point2d> x_prev, x_cur;
  std::vector<size_t> idx_ok;
  for (size_t i : f.idx) {
    cv::Point2d a, b;
    if (left_.undistortToNormalised(f.from[i], &a) && left_.undistortToNormalised(f.cur[i], &b)) {
      x_prev.push_back(a);
      x_cur.push_back(b);
      idx_ok.push_back(i);
    } else {
      ++stats.lost_klt;
    }
  }
  const OutlierRejection rej = rejectOutliers(x_prev, x_cur, left_.calibration().fx, options_.ransac,
                                              options_.ransac.use_rotation_prior ? R : nullptr);
  stats.ransac_model = rej.model;
  for (size_t k = 0; k < idx_ok.size(); ++k) {
    if (!rej.inlier[k]) {
      ++stats.rejected_ransac;
      continue;
    }
    Track t = tracks_[idx_ok[k]];
    t.uv = f.cur[idx_ok[k]];
    t.length += 1;
    if (rej.ran) {
      t.epi_sq_sum += static_cast<double>(rej.residual_px[k]) * rej.residual_px[k];
      t.epi_n += 1;
    }
    f.kept.push_back(t);
    f.fb_kept.push_back(f.fb_error_px[idx_ok[k]]);
  }
}

void Frontend::detectNew(FrameWork& f) {
  // New features where the grid has room.
  const auto& opt = options_;
  std::vector<cv::Point2f> existing(f.kept.size());
  for (size_t i = 0; i < f.kept.size(); ++i) existing[i] = f.kept[i].uv;
  CornerGate gate;
  if (opt.detector.min_corner_snr > 0) {
    gate.smooth = f.smooth;
    gate.noise_grad_var = f.q.noise_sigma * f.q.noise_sigma * noiseGradientVariance(opt.klt.prefilter_sigma_px);
  }
  const std::vector<cv::Point2f> fresh = detectFeatures(f.proc, existing, opt.detector, &gate);
  for (const auto& p : fresh) {
    f.kept.push_back(Track{next_id_++, p, 1, 0.0, 0, std::numeric_limits<float>::quiet_NaN(), f.frame, p});
    f.fb_kept.push_back(0.f);
  }
  f.out.stats.detected = static_cast<int>(fresh.size());
}

void Frontend::decideKeyframe(FrameWork& f) {
  // Before stereo: whoever consumes only keyframes may skip their matching.
  std::vector<cv::Point2f> uv0(f.kept.size());
  std::vector<std::int64_t> ids(f.kept.size());
  for (size_t i = 0; i < f.kept.size(); ++i) {
    uv0[i] = f.kept[i].uv;
    ids[i] = f.kept[i].id;
  }
  f.kf = keyframes_.decide(f.t_ns, ids, uv0);
  f.out.features.is_keyframe = f.kf.is_keyframe;
  f.out.stats.parallax_px = f.kf.parallax_px;
  f.out.stats.tracked_fraction = f.kf.tracked_fraction;
  f.out.stats.keyframe_reason = f.kf.reason;
}

void Frontend::matchRight(bool have_right, const StereoWanted* stereo_wanted, FrameWork& f) const {
  const auto& opt = options_;
  const size_t n = f.kept.size();
  const bool stereo_possible = have_right && opt.stereo.enabled && n > 0;
  f.use_right = stereo_possible && (!stereo_wanted || (*stereo_wanted)(f.kf.is_keyframe));
  f.out.stats.stereo_skipped = stereo_possible && !f.use_right;
  if (!f.use_right) return;
  const ImageQuality qr = assessImage(f.grey_r, opt.quality, opt.evidence.saturation_level);
  if (qr.degenerate) {
    f.out.warnings.push_back({f.t_ns, right_->calibration().name, WarningKind::kDegenerateFrame,
                              qr.reason + "; no stereo matches this frame"});
    f.use_right = false;
    return;
  }
  // The right pyramid needs derivatives only for the backward (right -> left) check.
  const Pyramid pyr_r = buildPyramid(trackImage(gaussianPrefilter(f.grey_r, opt.klt.prefilter_sigma_px), qr), opt.klt,
                                     opt.stereo.max_fb_error_px > 0);
  // Stereo prior: a track's last depth; new features start from the median depth of the others.
  std::vector<float> prior(n), known;
  std::vector<cv::Point2f> uv0(n);
  for (size_t i = 0; i < n; ++i) {
    uv0[i] = f.kept[i].uv;
    prior[i] = f.kept[i].depth_m;
    if (std::isfinite(prior[i])) known.push_back(prior[i]);
  }
  float median_depth_m = std::numeric_limits<float>::quiet_NaN();
  if (!known.empty()) {
    std::nth_element(known.begin(), known.begin() + known.size() / 2, known.end());
    median_depth_m = known[known.size() / 2];
  }
  f.st = matchStereo(f.pyr, pyr_r, uv0, left_, *right_, T_c1_c0_, opt.stereo, opt.klt, &prior, median_depth_m);
}

void Frontend::buildObservations(FrameWork& f) const {
  // Evidence and the hand-made weight (M3).
  const auto& opt = options_;
  FrontendStats& stats = f.out.stats;
  stats.noise_sigma = f.q.noise_sigma;
  const size_t n = f.kept.size();
  f.out.features.obs.resize(n);
  for (size_t i = 0; i < n; ++i) {
    FeatureObs& o = f.out.features.obs[i];
    Track& t = f.kept[i];
    o.track_id = t.id;
    o.uv0 = t.uv;
    patchEvidence(f.grey, t.uv, stats.noise_sigma, opt.evidence, &o.evidence);
    o.evidence.fb_error_px = f.fb_kept[i];
    o.evidence.track_length = static_cast<float>(t.length);
    // The front-end has no landmarks: its "reprojection history" is the RMS of the track's
    // epipolar residuals against each frame's RANSAC model; the back-end may overwrite it.
    o.evidence.reprojection_rms_px = t.epi_n > 0 ? static_cast<float>(std::sqrt(t.epi_sq_sum / t.epi_n)) : 0.f;
    if (!f.st.ok.empty() && f.st.ok[i]) {
      o.has_right = true;
      o.uv1 = f.st.uv1[i];
      o.evidence.stereo_residual_px = f.st.epipolar_px[i];
      ++stats.stereo_matched;
      t.depth_m = f.st.depth_m[i];
    } else if (f.use_right) {
      t.depth_m = std::numeric_limits<float>::quiet_NaN();
    }  // stereo skipped: the track keeps its last depth as the next prior
    o.weight = handMadeWeight(o.evidence, o.has_right, opt.weight);
    o.patch = exportPatch(f.grey, t.uv, opt.evidence);
  }
}

void Frontend::commitFrame(FrameWork& f) {
  const auto& opt = options_;
  // Anchors: re-anchor old ones here, keep this frame's pyramid while a track refers to it.
  if (opt.klt.anchor_frames > 0) {
    for (Track& t : f.kept) {
      if (f.frame - t.anchor_frame >= opt.klt.anchor_frames) {
        t.anchor_frame = f.frame;
        t.anchor_uv = t.uv;
      }
    }
    anchors_[f.frame] = f.pyr;  // shares the pixels with prev_pyr_
    for (auto it = anchors_.begin(); it != anchors_.end();) {
      const bool used =
          std::any_of(f.kept.begin(), f.kept.end(), [&](const Track& t) { return t.anchor_frame == it->first; });
      it = used ? std::next(it) : anchors_.erase(it);
    }
  }
  tracks_ = std::move(f.kept);
  prev_pyr_ = std::move(f.pyr);
  // Noise in the tracking image: the sensor's, times the brightness gain of trackImage, through
  // the pre-filter and the gradient (image_filter.h noiseGradientVariance).
  const double track_gain = opt.klt.normalise_brightness ? brightnessGain(f.q.std) : 1.0;
  prev_noise_grad_var_ =
      f.q.noise_sigma * f.q.noise_sigma * track_gain * track_gain * noiseGradientVariance(opt.klt.prefilter_sigma_px);
  has_prev_ = true;
}

FrontendResult Frontend::process(TimeNs t_ns, const cv::Mat& left_in, const cv::Mat* right_in, const Eigen::Matrix3d* R,
                                 const StereoWanted* stereo_wanted) {
  const auto t_start = std::chrono::steady_clock::now();
  const double cpu_start = threadCpuMs();
  if (has_time_ && t_ns <= last_t_ns_) {
    throw InputError("frame t_ns=" + std::to_string(t_ns) + " is not after the previous frame's " +
                     std::to_string(last_t_ns_));
  }
  FrameWork f;
  f.t_ns = t_ns;
  f.out.features.t_ns = t_ns;
  f.grey = toGrey(left_in, left_, "left");
  if (right_in) f.grey_r = toGrey(*right_in, *right_, "right");
  has_time_ = true;
  last_t_ns_ = t_ns;
  FrontendStats& stats = f.out.stats;
  auto lap = [last = cpu_start]() mutable {
    const double now = threadCpuMs();
    const double ms = now - last;
    last = now;
    return ms;
  };
  auto finish = [&]() {
    stats.cpu_ms = threadCpuMs() - cpu_start;
    stats.elapsed_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count();
    return std::move(f.out);
  };
  // A frame nothing can be tracked in (black, saturated, one grey): no features, a warning, and
  // the tracks end here (KLT across it would only invent motion).
  f.q = assessImage(f.grey, options_.quality, options_.evidence.saturation_level);
  if (f.q.degenerate) {
    f.out.warnings.push_back(
        {t_ns, left_.calibration().name, WarningKind::kDegenerateFrame, f.q.reason + "; no features, tracks reset"});
    reset();
    return finish();
  }
  f.frame = frame_no_++;
  preprocess(f);
  stats.preprocess_ms = lap();
  if (has_prev_ && !tracks_.empty()) {
    trackPrevious(R, f);
    stats.klt_ms = lap();
    rejectGeometricOutliers(R, f);
    stats.ransac_ms = lap();
  }
  stats.tracked = static_cast<int>(f.kept.size());
  detectNew(f);
  stats.detect_ms = lap();
  decideKeyframe(f);
  matchRight(right_in != nullptr, stereo_wanted, f);
  stats.stereo_ms = lap();
  buildObservations(f);
  stats.evidence_ms = lap();
  const size_t n = f.kept.size();
  if (static_cast<int>(n) < options_.quality.min_features_warning) {
    f.out.warnings.push_back({t_ns, left_.calibration().name, WarningKind::kFewFeatures,
                              "only " + std::to_string(n) + " (< " +
                                  std::to_string(options_.quality.min_features_warning) +
                                  "): weak texture or low contrast"});
  }
  commitFrame(f);
  return finish();
}

}  // namespace hvio::frontend
