// Options of the visual front-end, read strictly (every key known, none missing) from the
// `frontend:` section of a runtime config (configs/runtime/<name>.yaml).
#pragma once

#include <string>

#include "hvio/core/yaml_reader.h"

namespace hvio::frontend {

struct DetectorOptions {
  std::string type = "fast";        ///< "fast" | "shi_tomasi" (run per grid cell)
  int max_features = 150;           ///< per frame, tracked + new
  int grid_cols = 8, grid_rows = 6; ///< bucketing grid: features spread over weak texture
  int fast_threshold = 20;          ///< grey levels
  int fast_threshold_min = 6;       ///< retried in cells where the first pass found nothing
  double shi_tomasi_quality = 0.01; ///< relative to the cell's best corner
  double min_distance_px = 12.0;    ///< between features
  int border_px = 10;               ///< no features this close to the image edge
  bool clahe = true;                ///< contrast normalisation (CLAHE) before detection only
  double clahe_clip_limit = 2.0;
  int clahe_tiles = 8;              ///< tiles per image side
};

struct KltOptions {
  int window_px = 15;               ///< odd
  int pyramid_levels = 3;           ///< levels above the base image
  int max_iterations = 20;
  double epsilon = 0.02;            ///< px
  double max_fb_error_px = 0.5;     ///< forward-backward threshold: larger e_fb -> dropped
  /// Track on images normalised by a global gain and offset (mean 128, std 48): it evens out
  /// exposure between frames and between the two cameras. CLAHE is not used for tracking: its
  /// tile-wise mapping changes as content moves across tiles, which biases KLT.
  bool normalise_brightness = true;
};

struct StereoOptions {
  bool enabled = true;
  double max_epipolar_px = 1.5;     ///< distance to the epipolar line of the calibration
  double max_fb_error_px = 1.0;     ///< right -> left check
  double min_depth_m = 0.1;         ///< disparity-range check, via the triangulated depth
  double max_depth_m = 60.0;
  double init_depth_m = 3.0;        ///< depth at which the right-image initial guess is placed
  int pyramid_levels = 3;           ///< KLT levels for left -> right (2 is faster for small disparities)
};

struct RansacOptions {
  bool enabled = true;
  double threshold_px = 1.0;        ///< epipolar distance (in left-camera pixels) of an inlier
  double confidence = 0.99;
  int max_iterations = 200;
  int min_points = 10;              ///< fewer tracks: no rejection this frame
};

struct EvidenceOptions {
  int patch_radius_px = 5;          ///< contrast statistics over a (2r+1)^2 patch
  int saturation_level = 250;       ///< grey level counted as saturated
  int export_patch_px = 16;         ///< side of the patch kept for the learned model (0: none)
};

/// Parameters of the hand-made reliability weight, method.md (M3); formula in reliability_weight.h.
struct WeightOptions {
  double snr_half = 2.5;            ///< gradient SNR where the contrast term is 0.5
  double sigma_fb_px = 0.1;         ///< scale of the forward-backward term
  double sigma_stereo_px = 0.5;     ///< scale of the stereo-residual term
  double sigma_epipolar_px = 1.0;   ///< scale of the epipolar-history term
  double young_weight = 0.8;        ///< length term of a newborn track
  double length_scale_frames = 3.0; ///< frames for the length term to approach 1
  double w_min = 0.05;              ///< floor, so no factor gets an infinite sigma
};

struct KeyframeOptions {
  double min_parallax_px = 12.0;        ///< median displacement since the last keyframe
  double min_tracked_fraction = 0.6;    ///< of the last keyframe's features still tracked
  double max_interval_s = 0.5;          ///< a keyframe at least this often
};

struct QualityOptions {
  double min_image_std = 2.0;             ///< grey levels; below: degenerate frame
  double max_saturated_fraction = 0.95;   ///< above: degenerate frame
  double min_signal_to_noise = 1.5;       ///< image std / noise sigma; below: noise only (a blackout)
  int min_features_warning = 30;          ///< fewer features: a warning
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

  /// Reads the `frontend` section given as `section`; throws ConfigError naming the key.
  static FrontendOptions fromYaml(YamlReader section);
  /// Reads the `frontend` section of a runtime config; the other sections are RuntimeOptions'.
  static FrontendOptions fromFile(const std::string& path);
  /// Throws ConfigError (naming `file` and the key) for an out-of-range value.
  void validate(const std::string& file) const;
  std::string toJson() const;
};

}  // namespace hvio::frontend
