// Options of the visual front-end, the `frontend:` section of a runtime config
// (configs/runtime/<name>.yaml). Each key is a row of FrontendOptions::table()
// (frontend_options.cpp: type, range, doc); member initialisers are the built-in defaults.
#pragma once

#include <string>

#include "hvio/core/option_table.h"

namespace hvio::frontend {

enum class DetectorType { Fast, ShiTomasi };

struct DetectorOptions {
  DetectorType type = DetectorType::Fast;  ///< FAST or Shi-Tomasi, run per grid cell
  int max_features = 150;                  ///< per frame, tracked + new
  int grid_cols = 8, grid_rows = 6;        ///< bucketing grid: features spread over weak texture
  int fast_threshold = 20;                 ///< grey levels
  int fast_threshold_min = 6;              ///< retried in cells where the first pass found nothing
  double shi_tomasi_quality = 0.01;        ///< relative to the cell's best corner
  double min_distance_px = 12.0;           ///< between features
  int border_px = 10;                      ///< no features this close to the image edge
  bool clahe = true;                       ///< contrast normalisation (CLAHE) before detection only
  double clahe_clip_limit = 2.0;
  int clahe_tiles = 8;  ///< tiles per image side
  /// Corner strength gate: a candidate's smaller gradient-tensor eigenvalue (7x7, on the
  /// pre-filtered image) over what noise alone gives (image_filter.h cornerSnr); 0 = off.
  /// Keeps FAST / Shi-Tomasi off corners made of sensor noise in weak texture.
  double min_corner_snr = 0.0;
};

struct KltOptions {
  int window_px = 15;      ///< odd
  int pyramid_levels = 3;  ///< levels above the base image
  int max_iterations = 20;
  double epsilon = 0.02;         ///< px
  double max_fb_error_px = 0.5;  ///< forward-backward threshold: larger e_fb -> dropped
  /// Track on images normalised by a global gain and offset (mean 128, std 48): it evens out
  /// exposure between frames and between the two cameras. CLAHE is not used for tracking: its
  /// tile-wise mapping changes as content moves across tiles, which biases KLT.
  bool normalise_brightness = true;
  /// Gaussian pre-filter (sigma, px) of the image that KLT tracks and corners are detected on:
  /// sensor noise and 1-px specks (marine snow, hot pixels) out, floor texture kept; 0 = off.
  double prefilter_sigma_px = 0.0;
  /// Local mean (box of side 2h+1) removed before tracking: light fixed to the camera (lamp
  /// backscatter, vignetting) does not pull KLT towards zero motion; 0 = off.
  int highpass_px = 0;
  /// Local flow consistency (flow_consistency.h): a track whose flow differs by more than this
  /// from the median flow of its flow_neighbours nearest tracks is dropped; 0 = off.
  double max_flow_deviation_px = 0.0;
  double flow_deviation_fraction = 0.0;  ///< plus this fraction of the neighbours' flow (fast turns)
  int flow_neighbours = 8;
  /// Drift-free tracking: each frame-to-frame result is refined by KLT from the track's anchor
  /// (the frame and position where it was born or last re-anchored) at full resolution, so
  /// errors do not add up frame after frame; the anchor moves to the current frame after this
  /// many frames (appearance changes with viewpoint). 0 = off (pure frame-to-frame).
  int anchor_frames = 0;
  /// A track whose anchored and frame-to-frame positions differ by more than this has drifted
  /// or lost its texture: dropped.
  double max_anchor_shift_px = 1.0;
  /// KLT starts where a point at infinity would go under the gyro rotation since the previous
  /// frame (fast turns). The pipeline integrates the gyro where this or
  /// ransac.use_rotation_prior asks for it.
  bool imu_rotation_prior = false;
  /// Conditioning gate of a frame-to-frame step: the smaller eigenvalue of the gradient tensor
  /// over the KLT window (the one cv::calcOpticalFlowPyrLK solves with, on the previous frame's
  /// patch) over the gradient variance noise alone gives there. KLT's position error grows as
  /// sigma_noise / sqrt(N lambda_min): a window that is noise in one direction slips along it;
  /// 0 = off. On the prefiltered, brightness-normalised tracking image (needs highpass_px 0).
  double min_track_snr = 0.0;
};

struct StereoOptions {
  bool enabled = true;
  double max_epipolar_px = 1.5;  ///< distance to the epipolar line of the calibration
  double max_fb_error_px = 1.0;  ///< right -> left check; 0 = none (forward only, cheaper right pyramid)
  double min_depth_m = 0.1;      ///< disparity-range check, via the triangulated depth
  double max_depth_m = 60.0;
  double init_depth_m = 3.0;  ///< depth at which the right-image initial guess is placed
  int pyramid_levels = 3;     ///< KLT levels for left -> right (2 is faster for small disparities)
  /// A track that kept its stereo depth is matched forward only, starting from that depth, and
  /// must land within max_depth_change (fraction) of it: the backward check for new points only.
  bool tracked_forward_only = false;
  double max_depth_change = 0.2;
};

struct RansacOptions {
  bool enabled = true;
  double threshold_px = 1.0;  ///< epipolar distance (in left-camera pixels) of an inlier
  double confidence = 0.99;
  int max_iterations = 200;
  int min_points = 10;  ///< fewer tracks: no rejection this frame
  /// With the gyro rotation since the previous frame: fit the translation only (2 points, cheap)
  /// instead of the 5-point essential matrix. Stricter: noisy tracks the essential matrix
  /// absorbs are rejected, which thins out dark, low-texture scenes.
  bool use_rotation_prior = false;
};

struct EvidenceOptions {
  int patch_radius_px = 5;     ///< contrast statistics over a (2r+1)^2 patch
  int saturation_level = 250;  ///< grey level counted as saturated
  int export_patch_px = 16;    ///< side of the patch kept for the learned model (0: none)
};

/// Parameters of the hand-made reliability weight, method.md (M3); formula in reliability_weight.h.
struct WeightOptions {
  double snr_half = 2.5;             ///< gradient SNR where the contrast term is 0.5
  double sigma_fb_px = 0.1;          ///< scale of the forward-backward term
  double sigma_stereo_px = 0.5;      ///< scale of the stereo-residual term
  double sigma_epipolar_px = 1.0;    ///< scale of the epipolar-history term
  double young_weight = 0.8;         ///< length term of a newborn track
  double length_scale_frames = 3.0;  ///< frames for the length term to approach 1
  double w_min = 0.05;               ///< floor, so no factor gets an infinite sigma
};

struct KeyframeOptions {
  double min_parallax_px = 12.0;      ///< median displacement since the last keyframe
  double min_tracked_fraction = 0.6;  ///< of the last keyframe's features still tracked
  double max_interval_s = 0.5;        ///< a keyframe at least this often
};

struct QualityOptions {
  double min_image_std = 2.0;            ///< grey levels; below: degenerate frame
  double max_saturated_fraction = 0.95;  ///< above: degenerate frame
  double min_signal_to_noise = 1.5;      ///< image std / noise sigma; below: noise only (a blackout)
  int min_features_warning = 30;         ///< fewer features: a warning
};

struct FrontendOptions {
  DetectorOptions detector;
  KltOptions klt;
  StereoOptions stereo;
  RansacOptions ransac;
  EvidenceOptions evidence;
  WeightOptions weight;
  KeyframeOptions keyframe;
  QualityOptions quality;

  /// One row per key, "klt.window_px" etc. (frontend_options.cpp).
  static const options::Table<FrontendOptions>& table();
  /// The `frontend` section of a runtime config as RuntimeOptions::load resolves it.
  static FrontendOptions fromFile(const std::string& path);
  /// Ranges and relations of options set in code; ConfigError naming `where` and the key.
  void validate(const std::string& where) const;
  /// Relations between keys the table's ranges cannot state; keys shown as `prefix` + key.
  void checkRelations(const options::Origins& at, const std::string& prefix = "") const;
  std::string toJson() const;
};

}  // namespace hvio::frontend
