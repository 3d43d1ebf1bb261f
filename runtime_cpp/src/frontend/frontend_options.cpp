#include "hvio/frontend/frontend_options.h"

#include "hvio/runtime_options.h"

namespace hvio::frontend {
namespace {

using namespace options;

// clang-format off
Table<DetectorOptions> detectorRows() {
  using D = DetectorOptions;
  return {
      choice("type", &D::type, {{DetectorType::Fast, "fast"}, {DetectorType::ShiTomasi, "shi_tomasi"}}, "corner detector, run per grid cell"),
      number("max_features", &D::max_features, Bounds::atLeast(1), "per frame, tracked + new"),
      number("grid_cols", &D::grid_cols, Bounds::atLeast(1), "bucketing grid columns"),
      number("grid_rows", &D::grid_rows, Bounds::atLeast(1), "bucketing grid rows"),
      number("fast_threshold", &D::fast_threshold, Bounds::atLeast(1), "FAST threshold, grey levels"),
      number("fast_threshold_min", &D::fast_threshold_min, Bounds::atLeast(1), "second pass in cells the first left empty; <= fast_threshold"),
      number("shi_tomasi_quality", &D::shi_tomasi_quality, Bounds::open(0, 1), "relative to the cell's best corner"),
      number("min_distance_px", &D::min_distance_px, Bounds::atLeast(1), "between features, px"),
      number("border_px", &D::border_px, Bounds::atLeast(0), "no features this close to the image edge, px"),
      flag("clahe", &D::clahe, "contrast normalisation (CLAHE) before detection only"),
      number("clahe_clip_limit", &D::clahe_clip_limit, Bounds::positive(), "CLAHE clip limit"),
      number("clahe_tiles", &D::clahe_tiles, Bounds::atLeast(1), "CLAHE tiles per image side"),
      number("min_corner_snr", &D::min_corner_snr, Bounds::atLeast(0), "corner strength over noise's (image_filter.h); 0 = off"),
  };
}

Table<KltOptions> kltRows() {
  using K = KltOptions;
  return {
      number("window_px", &K::window_px, Bounds::atLeast(5), "KLT window side, px, odd"),
      number("pyramid_levels", &K::pyramid_levels, Bounds::closed(0, 8), "levels above the base image"),
      number("max_iterations", &K::max_iterations, Bounds::atLeast(1), "KLT iterations per level"),
      number("epsilon", &K::epsilon, Bounds::positive(), "KLT convergence, px"),
      number("max_fb_error_px", &K::max_fb_error_px, Bounds::positive(), "forward-backward threshold, px"),
      flag("normalise_brightness", &K::normalise_brightness, "track on gain/offset-normalised images"),
      number("prefilter_sigma_px", &K::prefilter_sigma_px, Bounds::closed(0, 5), "Gaussian before tracking and detection, px; 0 = off"),
      number("highpass_px", &K::highpass_px, Bounds::closed(0, 100), "local mean removed (light fixed to the camera), px; 0 = off"),
      number("max_flow_deviation_px", &K::max_flow_deviation_px, Bounds::atLeast(0), "vs the median flow of the nearest tracks, px; 0 = off"),
      number("flow_deviation_fraction", &K::flow_deviation_fraction, Bounds::closed(0, 1), "plus this fraction of the neighbours' flow"),
      number("flow_neighbours", &K::flow_neighbours, Bounds::closed(2, 32), "tracks in the local flow median"),
      number("anchor_frames", &K::anchor_frames, Bounds::closed(0, 100), "refine each track from its anchor frame, re-anchor after N; 0 = off"),
      number("max_anchor_shift_px", &K::max_anchor_shift_px, Bounds::positive(), "anchored vs frame-to-frame position: larger -> dropped, px"),
      flag("imu_rotation_prior", &K::imu_rotation_prior, "the gyro rotation since the previous frame seeds KLT"),
      number("min_track_snr", &K::min_track_snr, Bounds::atLeast(0), "KLT window lambda_min over noise's; 0 = off (needs highpass_px 0)"),
  };
}

Table<StereoOptions> stereoRows() {
  using S = StereoOptions;
  return {
      flag("enabled", &S::enabled, "stereo matching where there is a right camera"),
      number("max_epipolar_px", &S::max_epipolar_px, Bounds::positive(), "distance to the epipolar line, px"),
      number("max_fb_error_px", &S::max_fb_error_px, Bounds::atLeast(0), "right -> left check, px; 0 = none"),
      number("min_depth_m", &S::min_depth_m, Bounds::positive(), "nearest stereo depth, m"),
      number("max_depth_m", &S::max_depth_m, Bounds::positive(), "farthest stereo depth, m; > min_depth_m"),
      number("init_depth_m", &S::init_depth_m, Bounds::positive(), "depth of the right-image initial guess, m"),
      number("pyramid_levels", &S::pyramid_levels, Bounds::atLeast(0), "left -> right KLT levels; <= klt.pyramid_levels"),
      flag("tracked_forward_only", &S::tracked_forward_only, "tracks that kept a stereo depth skip the backward check"),
      number("max_depth_change", &S::max_depth_change, Bounds::positive(), "allowed depth change of such a track, fraction"),
  };
}

Table<RansacOptions> ransacRows() {
  using R = RansacOptions;
  return {
      flag("enabled", &R::enabled, "epipolar RANSAC on frame-to-frame tracks"),
      number("threshold_px", &R::threshold_px, Bounds::positive(), "epipolar distance of an inlier, px"),
      number("confidence", &R::confidence, Bounds::open(0, 1), "RANSAC confidence"),
      number("max_iterations", &R::max_iterations, Bounds::atLeast(1), "RANSAC iterations cap"),
      number("min_points", &R::min_points, Bounds::atLeast(5), "fewer tracks: no rejection this frame"),
      flag("use_rotation_prior", &R::use_rotation_prior, "translation-only RANSAC with the gyro rotation"),
  };
}

Table<EvidenceOptions> evidenceRows() {
  using V = EvidenceOptions;
  return {
      number("patch_radius_px", &V::patch_radius_px, Bounds::atLeast(1), "contrast statistics over a (2r+1)^2 patch"),
      number("saturation_level", &V::saturation_level, Bounds::closed(1, 255), "grey level counted as saturated"),
      number("export_patch_px", &V::export_patch_px, Bounds::closed(0, 64), "side of the patch kept for the learned model; 0 = none"),
  };
}

Table<WeightOptions> weightRows() {
  using W = WeightOptions;
  return {
      number("snr_half", &W::snr_half, Bounds::positive(), "gradient SNR where the contrast term is 0.5"),
      number("sigma_fb_px", &W::sigma_fb_px, Bounds::positive(), "scale of the forward-backward term, px"),
      number("sigma_stereo_px", &W::sigma_stereo_px, Bounds::positive(), "scale of the stereo-residual term, px"),
      number("sigma_epipolar_px", &W::sigma_epipolar_px, Bounds::positive(), "scale of the epipolar-history term, px"),
      number("young_weight", &W::young_weight, Bounds::leftOpen(0, 1), "length term of a newborn track"),
      number("length_scale_frames", &W::length_scale_frames, Bounds::positive(), "frames for the length term to approach 1"),
      number("w_min", &W::w_min, Bounds::open(0, 1), "floor of the weight"),
  };
}

Table<KeyframeOptions> keyframeRows() {
  using K = KeyframeOptions;
  return {
      number("min_parallax_px", &K::min_parallax_px, Bounds::positive(), "median displacement since the last keyframe, px"),
      number("min_tracked_fraction", &K::min_tracked_fraction, Bounds::closed(0, 1), "of the last keyframe's features still tracked"),
      number("max_interval_s", &K::max_interval_s, Bounds::positive(), "a front-end keyframe at least this often, s"),
  };
}

Table<QualityOptions> qualityRows() {
  using Q = QualityOptions;
  return {
      number("min_image_std", &Q::min_image_std, Bounds::atLeast(0), "grey levels; below: degenerate frame"),
      number("max_saturated_fraction", &Q::max_saturated_fraction, Bounds::leftOpen(0, 1), "above: degenerate frame"),
      number("min_signal_to_noise", &Q::min_signal_to_noise, Bounds::atLeast(0), "image std over noise sigma; below: noise only (blackout)"),
      number("min_features_warning", &Q::min_features_warning, Bounds::atLeast(0), "fewer features: a warning"),
  };
}
// clang-format on

}  // namespace

const Table<FrontendOptions>& FrontendOptions::table() {
  using F = FrontendOptions;
  static const Table<F> rows = [] {
    Table<F> t;
    append(t, nest("detector", &F::detector, detectorRows()));
    append(t, nest("klt", &F::klt, kltRows()));
    append(t, nest("stereo", &F::stereo, stereoRows()));
    append(t, nest("ransac", &F::ransac, ransacRows()));
    append(t, nest("evidence", &F::evidence, evidenceRows()));
    append(t, nest("weight", &F::weight, weightRows()));
    append(t, nest("keyframe", &F::keyframe, keyframeRows()));
    append(t, nest("quality", &F::quality, qualityRows()));
    return t;
  }();
  return rows;
}

FrontendOptions FrontendOptions::fromFile(const std::string& path) { return RuntimeOptions::load(path).frontend; }

void FrontendOptions::checkRelations(const Origins& at, const std::string& prefix) const {
  const auto key = [&](const char* k) { return prefix + k; };
  require(detector.fast_threshold_min <= detector.fast_threshold, at, key("detector.fast_threshold_min"),
          detector.fast_threshold_min, "<= detector.fast_threshold (" + std::to_string(detector.fast_threshold) + ")",
          key("detector.fast_threshold"));
  require(klt.window_px % 2 == 1, at, key("klt.window_px"), klt.window_px, "odd");
  // The gate measures the brightness-normalised image; the local-mean image's gain is not tracked.
  require(klt.min_track_snr == 0 || klt.highpass_px == 0, at, key("klt.min_track_snr"), klt.min_track_snr,
          "0 when klt.highpass_px > 0 (the local-mean image's gain is not tracked)", key("klt.highpass_px"));
  require(stereo.max_depth_m > stereo.min_depth_m, at, key("stereo.max_depth_m"), stereo.max_depth_m,
          "> stereo.min_depth_m (" + nlohmann::json(stereo.min_depth_m).dump() + ")", key("stereo.min_depth_m"));
  require(stereo.pyramid_levels <= klt.pyramid_levels, at, key("stereo.pyramid_levels"), stereo.pyramid_levels,
          "<= klt.pyramid_levels (" + std::to_string(klt.pyramid_levels) + ")", key("klt.pyramid_levels"));
}

void FrontendOptions::validate(const std::string& where) const {
  const Origins at(where);
  checkRanges(table(), *this, at, "frontend.");
  checkRelations(at, "frontend.");
}

std::string FrontendOptions::toJson() const { return options::toJson(table(), *this).dump(2); }

}  // namespace hvio::frontend
