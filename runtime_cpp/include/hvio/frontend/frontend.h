// The visual front-end: images in, hvio::FrameFeatures out (docs/architecture.md). Per frame:
// quality check -> CLAHE -> KLT with forward-backward check -> RANSAC -> bucketed detection ->
// stereo matching -> evidence -> hand-made weight (M3) -> keyframe decision.
#pragma once

#include <functional>

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "hvio/core/features.h"
#include "hvio/frontend/camera_model.h"
#include "hvio/frontend/frontend_options.h"
#include "hvio/frontend/image_quality.h"
#include "hvio/frontend/keyframe_policy.h"
#include "hvio/frontend/klt_tracker.h"

namespace hvio::frontend {

/// Counts and timings of one frame, for logs and benches.
struct FrontendStats {
  int tracked = 0;          ///< tracks continued from the previous frame
  int lost_klt = 0;         ///< KLT failed or left the image
  int rejected_fb = 0;      ///< e_fb above the threshold
  int rejected_flow = 0;    ///< flow unlike the neighbours' (klt.max_flow_deviation_px)
  int rejected_anchor = 0;  ///< anchored and frame-to-frame positions disagree (drift)
  int rejected_snr = 0;     ///< KLT window too weak for its noise (klt.min_track_snr)
  int rejected_ransac = 0;  ///< geometric outliers
  int detected = 0;         ///< new features this frame
  int stereo_matched = 0;
  std::string ransac_model;  ///< "essential", "translation_given_rotation" or "none"
  double noise_sigma = 0.0;  ///< grey levels, estimated on cam0
  double parallax_px = 0.0;  ///< since the last keyframe
  double tracked_fraction = 0.0;
  std::string keyframe_reason;
  double elapsed_ms = 0.0;  ///< wall time of this call
  double cpu_ms = 0.0;      ///< CPU time of the calling thread (all of it when cv::setNumThreads(1))
  // Thread CPU time per stage, ms: quality + CLAHE + pyramid, KLT, RANSAC, detection, stereo
  // (right CLAHE + pyramid + matching), evidence + weight + patches.
  bool stereo_skipped = false;  ///< stereo matching skipped on request (processStereo's stereo_wanted)
  double preprocess_ms = 0.0, klt_ms = 0.0, ransac_ms = 0.0, detect_ms = 0.0, stereo_ms = 0.0, evidence_ms = 0.0;
};

enum class WarningKind {
  kDegenerateFrame,  ///< black, saturated or flat: no features (left camera) or no stereo (right)
  kFewFeatures,      ///< fewer than quality.min_features_warning features
};

/// "degenerate frame", "few features".
std::string toString(WarningKind kind);

struct FrontendWarning {
  TimeNs t_ns = 0;
  std::string cam;  ///< the camera's calibration name
  WarningKind kind = WarningKind::kDegenerateFrame;
  std::string detail;  ///< why, and what the front-end did about it
  /// What run.json counts: "<cam>: <kind>", e.g. "cam0: degenerate frame".
  std::string category() const;
  /// One line for logs: "t_ns=<t> <cam>: <kind>, <detail>".
  std::string message() const;
};

struct FrontendResult {
  FrameFeatures features;
  std::vector<FrontendWarning> warnings;
  FrontendStats stats;
};

class Frontend {
 public:
  /// Stereo when `right` is given. Throws InputError for an invalid calibration.
  Frontend(FrontendOptions options, CameraCalibration left, std::optional<CameraCalibration> right = std::nullopt);
  ~Frontend();
  Frontend(Frontend&&) noexcept;
  Frontend& operator=(Frontend&&) noexcept;

  /// 8-bit grey or BGR images of the calibrated size (else InputError), t_ns increasing (else
  /// InputError). `R_c_prev` (optional): rotation taking prev-camera vectors into the current
  /// camera (IMU prediction); it seeds KLT and lets RANSAC solve for translation only.
  /// `stereo_wanted` (optional), asked with this frame's keyframe decision: false skips the
  /// left -> right matching (features leave without a right observation). An estimator that
  /// uses keyframes only saves most of the stereo cost this way.
  using StereoWanted = std::function<bool(bool frontend_keyframe)>;
  FrontendResult processStereo(TimeNs t_ns, const cv::Mat& left, const cv::Mat& right,
                               const Eigen::Matrix3d* R_c_prev = nullptr, const StereoWanted& stereo_wanted = {});
  FrontendResult processMono(TimeNs t_ns, const cv::Mat& image, const Eigen::Matrix3d* R_c_prev = nullptr);

  /// Forgets all tracks (the next frame starts fresh with new track ids).
  void reset();

  const FrontendOptions& options() const { return options_; }
  bool isStereo() const { return right_.has_value(); }
  const CameraModel& leftCamera() const { return left_; }

 private:
  struct Track {
    std::int64_t id;
    cv::Point2f uv;
    int length;
    double epi_sq_sum;  ///< sum of squared RANSAC residuals, px^2
    int epi_n;
    float depth_m;                  ///< last stereo depth, NaN if none: the next frame's stereo prior
    std::int64_t anchor_frame = 0;  ///< frame number of the anchor (klt.anchor_frames)
    cv::Point2f anchor_uv;          ///< position in the anchor frame
  };
  /// Refines frame-to-frame positions from each track's anchor frame; 0 where it disagrees.
  std::vector<unsigned char> refineFromAnchors(const Pyramid& pyr, const std::vector<size_t>& idx,
                                               std::vector<cv::Point2f>* pts);
  FrontendResult process(TimeNs t_ns, const cv::Mat& left, const cv::Mat* right, const Eigen::Matrix3d* R,
                         const StereoWanted* stereo_wanted);
  // The steps of process(), in order, on one frame's intermediate results.
  struct FrameWork;
  void preprocess(FrameWork& f) const;                                         ///< pre-filter, CLAHE, pyramid
  void trackPrevious(const Eigen::Matrix3d* R, FrameWork& f);                  ///< KLT, anchors, flow consistency
  void rejectGeometricOutliers(const Eigen::Matrix3d* R, FrameWork& f) const;  ///< RANSAC; continues tracks
  void detectNew(FrameWork& f);                                                ///< new features where there is room
  void decideKeyframe(FrameWork& f);
  void matchRight(bool have_right, const StereoWanted* stereo_wanted, FrameWork& f) const;
  void buildObservations(FrameWork& f) const;  ///< evidence and weights
  void commitFrame(FrameWork& f);              ///< anchors, tracks, noise for the next frame
  cv::Mat toGrey(const cv::Mat& image, const CameraModel& cam, const char* which) const;
  /// The 8-bit image KLT tracks, from the pre-filtered one (klt options).
  cv::Mat trackImage(const cv::Mat& smooth, const ImageQuality& q) const;

  FrontendOptions options_;
  CameraModel left_;
  std::optional<CameraModel> right_;
  Eigen::Isometry3d T_c1_c0_ = Eigen::Isometry3d::Identity();
  cv::Ptr<cv::CLAHE> clahe_;
  KeyframePolicy keyframes_;
  std::vector<Track> tracks_;
  Pyramid prev_pyr_;
  bool has_prev_ = false;
  /// Gradient variance that noise alone gives in prev_pyr_'s base image (klt.min_track_snr).
  double prev_noise_grad_var_ = 0.0;
  TimeNs last_t_ns_ = 0;
  bool has_time_ = false;
  std::int64_t next_id_ = 0;
  std::int64_t frame_no_ = 0;                ///< frames processed since the last reset
  std::map<std::int64_t, Pyramid> anchors_;  ///< anchor frames with live tracks
};

}  // namespace hvio::frontend
