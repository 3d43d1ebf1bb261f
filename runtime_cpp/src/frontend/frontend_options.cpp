#include "hvio/frontend/frontend_options.h"

#include <nlohmann/json.hpp>

#include "hvio/core/errors.h"

namespace hvio::frontend {

FrontendOptions FrontendOptions::fromYaml(YamlReader f) {
  FrontendOptions o;
  {
    YamlReader s = f.child("detector");
    auto& d = o.detector;
    d.type = s.get<std::string>("type");
    d.max_features = s.get<int>("max_features");
    d.grid_cols = s.get<int>("grid_cols");
    d.grid_rows = s.get<int>("grid_rows");
    d.fast_threshold = s.get<int>("fast_threshold");
    d.fast_threshold_min = s.get<int>("fast_threshold_min");
    d.shi_tomasi_quality = s.get<double>("shi_tomasi_quality");
    d.min_distance_px = s.get<double>("min_distance_px");
    d.border_px = s.get<int>("border_px");
    d.clahe = s.get<bool>("clahe");
    d.clahe_clip_limit = s.get<double>("clahe_clip_limit");
    d.clahe_tiles = s.get<int>("clahe_tiles");
    d.min_corner_snr = s.get<double>("min_corner_snr");
    s.finish();
  }
  {
    YamlReader s = f.child("klt");
    o.klt.window_px = s.get<int>("window_px");
    o.klt.pyramid_levels = s.get<int>("pyramid_levels");
    o.klt.max_iterations = s.get<int>("max_iterations");
    o.klt.epsilon = s.get<double>("epsilon");
    o.klt.max_fb_error_px = s.get<double>("max_fb_error_px");
    o.klt.normalise_brightness = s.get<bool>("normalise_brightness");
    o.klt.prefilter_sigma_px = s.get<double>("prefilter_sigma_px");
    o.klt.highpass_px = s.get<int>("highpass_px");
    o.klt.max_flow_deviation_px = s.get<double>("max_flow_deviation_px");
    o.klt.flow_deviation_fraction = s.get<double>("flow_deviation_fraction");
    o.klt.flow_neighbours = s.get<int>("flow_neighbours");
    o.klt.anchor_frames = s.get<int>("anchor_frames");
    o.klt.max_anchor_shift_px = s.get<double>("max_anchor_shift_px");
    o.klt.imu_rotation_prior = s.get<bool>("imu_rotation_prior");
    o.klt.min_track_snr = s.get<double>("min_track_snr");
    s.finish();
  }
  {
    YamlReader s = f.child("stereo");
    o.stereo.enabled = s.get<bool>("enabled");
    o.stereo.max_epipolar_px = s.get<double>("max_epipolar_px");
    o.stereo.max_fb_error_px = s.get<double>("max_fb_error_px");
    o.stereo.min_depth_m = s.get<double>("min_depth_m");
    o.stereo.max_depth_m = s.get<double>("max_depth_m");
    o.stereo.init_depth_m = s.get<double>("init_depth_m");
    o.stereo.pyramid_levels = s.get<int>("pyramid_levels");
    o.stereo.tracked_forward_only = s.get<bool>("tracked_forward_only");
    o.stereo.max_depth_change = s.get<double>("max_depth_change");
    s.finish();
  }
  {
    YamlReader s = f.child("ransac");
    o.ransac.enabled = s.get<bool>("enabled");
    o.ransac.threshold_px = s.get<double>("threshold_px");
    o.ransac.confidence = s.get<double>("confidence");
    o.ransac.max_iterations = s.get<int>("max_iterations");
    o.ransac.min_points = s.get<int>("min_points");
    o.ransac.use_rotation_prior = s.get<bool>("use_rotation_prior");
    s.finish();
  }
  {
    YamlReader s = f.child("evidence");
    o.evidence.patch_radius_px = s.get<int>("patch_radius_px");
    o.evidence.saturation_level = s.get<int>("saturation_level");
    o.evidence.export_patch_px = s.get<int>("export_patch_px");
    s.finish();
  }
  {
    YamlReader s = f.child("weight");
    o.weight.snr_half = s.get<double>("snr_half");
    o.weight.sigma_fb_px = s.get<double>("sigma_fb_px");
    o.weight.sigma_stereo_px = s.get<double>("sigma_stereo_px");
    o.weight.sigma_epipolar_px = s.get<double>("sigma_epipolar_px");
    o.weight.young_weight = s.get<double>("young_weight");
    o.weight.length_scale_frames = s.get<double>("length_scale_frames");
    o.weight.w_min = s.get<double>("w_min");
    s.finish();
  }
  {
    YamlReader s = f.child("keyframe");
    o.keyframe.min_parallax_px = s.get<double>("min_parallax_px");
    o.keyframe.min_tracked_fraction = s.get<double>("min_tracked_fraction");
    o.keyframe.max_interval_s = s.get<double>("max_interval_s");
    s.finish();
  }
  {
    YamlReader s = f.child("quality");
    o.quality.min_image_std = s.get<double>("min_image_std");
    o.quality.max_saturated_fraction = s.get<double>("max_saturated_fraction");
    o.quality.min_signal_to_noise = s.get<double>("min_signal_to_noise");
    o.quality.min_features_warning = s.get<int>("min_features_warning");
    s.finish();
  }
  f.finish();
  o.validate(f.file());
  return o;
}

FrontendOptions FrontendOptions::fromFile(const std::string& path) {
  YamlReader root = YamlReader::fromFile(path);
  return fromYaml(root.child("frontend"));
}

namespace {

void require(bool ok, const std::string& file, const std::string& key, const std::string& rule, double value) {
  if (!ok) {
    throw ConfigError(file + ": key 'frontend." + key + "' must be " + rule + ", got " + std::to_string(value));
  }
}

}  // namespace

void FrontendOptions::validate(const std::string& file) const {
  if (detector.type != "fast" && detector.type != "shi_tomasi") {
    throw ConfigError(file + ": key 'frontend.detector.type' must be fast or shi_tomasi, got '" + detector.type + "'");
  }
  require(detector.max_features > 0, file, "detector.max_features", "> 0", detector.max_features);
  require(detector.grid_cols > 0, file, "detector.grid_cols", "> 0", detector.grid_cols);
  require(detector.grid_rows > 0, file, "detector.grid_rows", "> 0", detector.grid_rows);
  require(detector.fast_threshold > 0, file, "detector.fast_threshold", "> 0", detector.fast_threshold);
  require(detector.fast_threshold_min > 0 && detector.fast_threshold_min <= detector.fast_threshold, file,
          "detector.fast_threshold_min", "in (0, fast_threshold]", detector.fast_threshold_min);
  require(detector.shi_tomasi_quality > 0 && detector.shi_tomasi_quality < 1, file, "detector.shi_tomasi_quality",
          "in (0, 1)", detector.shi_tomasi_quality);
  require(detector.min_distance_px >= 1, file, "detector.min_distance_px", ">= 1", detector.min_distance_px);
  require(detector.border_px >= 0, file, "detector.border_px", ">= 0", detector.border_px);
  require(detector.clahe_clip_limit > 0, file, "detector.clahe_clip_limit", "> 0", detector.clahe_clip_limit);
  require(detector.clahe_tiles >= 1, file, "detector.clahe_tiles", ">= 1", detector.clahe_tiles);
  require(detector.min_corner_snr >= 0, file, "detector.min_corner_snr", ">= 0", detector.min_corner_snr);
  require(klt.window_px >= 5 && klt.window_px % 2 == 1, file, "klt.window_px", "odd and >= 5", klt.window_px);
  require(klt.pyramid_levels >= 0 && klt.pyramid_levels <= 8, file, "klt.pyramid_levels", "in [0, 8]",
          klt.pyramid_levels);
  require(klt.max_iterations >= 1, file, "klt.max_iterations", ">= 1", klt.max_iterations);
  require(klt.epsilon > 0, file, "klt.epsilon", "> 0", klt.epsilon);
  require(klt.max_fb_error_px > 0, file, "klt.max_fb_error_px", "> 0", klt.max_fb_error_px);
  require(klt.prefilter_sigma_px >= 0 && klt.prefilter_sigma_px <= 5, file, "klt.prefilter_sigma_px", "in [0, 5]",
          klt.prefilter_sigma_px);
  require(klt.highpass_px >= 0 && klt.highpass_px <= 100, file, "klt.highpass_px", "in [0, 100]", klt.highpass_px);
  require(klt.max_flow_deviation_px >= 0, file, "klt.max_flow_deviation_px", ">= 0", klt.max_flow_deviation_px);
  require(klt.flow_deviation_fraction >= 0 && klt.flow_deviation_fraction <= 1, file, "klt.flow_deviation_fraction",
          "in [0, 1]", klt.flow_deviation_fraction);
  require(klt.flow_neighbours >= 2 && klt.flow_neighbours <= 32, file, "klt.flow_neighbours", "in [2, 32]",
          klt.flow_neighbours);
  require(klt.anchor_frames >= 0 && klt.anchor_frames <= 100, file, "klt.anchor_frames", "in [0, 100]",
          klt.anchor_frames);
  require(klt.max_anchor_shift_px > 0, file, "klt.max_anchor_shift_px", "> 0", klt.max_anchor_shift_px);
  require(klt.min_track_snr >= 0, file, "klt.min_track_snr", ">= 0", klt.min_track_snr);
  require(klt.min_track_snr == 0 || klt.highpass_px == 0, file, "klt.min_track_snr",
          "0 when klt.highpass_px > 0 (the local-mean image's gain is not tracked)", klt.min_track_snr);
  require(stereo.max_epipolar_px > 0, file, "stereo.max_epipolar_px", "> 0", stereo.max_epipolar_px);
  require(stereo.max_fb_error_px >= 0, file, "stereo.max_fb_error_px", ">= 0 (0: no backward check)",
          stereo.max_fb_error_px);
  require(stereo.min_depth_m > 0, file, "stereo.min_depth_m", "> 0", stereo.min_depth_m);
  require(stereo.max_depth_m > stereo.min_depth_m, file, "stereo.max_depth_m", "> min_depth_m", stereo.max_depth_m);
  require(stereo.init_depth_m > 0, file, "stereo.init_depth_m", "> 0", stereo.init_depth_m);
  require(stereo.max_depth_change > 0, file, "stereo.max_depth_change", "> 0", stereo.max_depth_change);
  require(stereo.pyramid_levels >= 0 && stereo.pyramid_levels <= klt.pyramid_levels, file, "stereo.pyramid_levels",
          "in [0, klt.pyramid_levels]", stereo.pyramid_levels);
  require(ransac.threshold_px > 0, file, "ransac.threshold_px", "> 0", ransac.threshold_px);
  require(ransac.confidence > 0 && ransac.confidence < 1, file, "ransac.confidence", "in (0, 1)", ransac.confidence);
  require(ransac.max_iterations >= 1, file, "ransac.max_iterations", ">= 1", ransac.max_iterations);
  require(ransac.min_points >= 5, file, "ransac.min_points", ">= 5", ransac.min_points);
  require(evidence.patch_radius_px >= 1, file, "evidence.patch_radius_px", ">= 1", evidence.patch_radius_px);
  require(evidence.saturation_level >= 1 && evidence.saturation_level <= 255, file, "evidence.saturation_level",
          "in [1, 255]", evidence.saturation_level);
  require(evidence.export_patch_px >= 0 && evidence.export_patch_px <= 64, file, "evidence.export_patch_px",
          "in [0, 64]", evidence.export_patch_px);
  require(weight.snr_half > 0, file, "weight.snr_half", "> 0", weight.snr_half);
  require(weight.sigma_fb_px > 0, file, "weight.sigma_fb_px", "> 0", weight.sigma_fb_px);
  require(weight.sigma_stereo_px > 0, file, "weight.sigma_stereo_px", "> 0", weight.sigma_stereo_px);
  require(weight.sigma_epipolar_px > 0, file, "weight.sigma_epipolar_px", "> 0", weight.sigma_epipolar_px);
  require(weight.young_weight > 0 && weight.young_weight <= 1, file, "weight.young_weight", "in (0, 1]",
          weight.young_weight);
  require(weight.length_scale_frames > 0, file, "weight.length_scale_frames", "> 0", weight.length_scale_frames);
  require(weight.w_min > 0 && weight.w_min < 1, file, "weight.w_min", "in (0, 1)", weight.w_min);
  require(keyframe.min_parallax_px > 0, file, "keyframe.min_parallax_px", "> 0", keyframe.min_parallax_px);
  require(keyframe.min_tracked_fraction >= 0 && keyframe.min_tracked_fraction <= 1, file,
          "keyframe.min_tracked_fraction", "in [0, 1]", keyframe.min_tracked_fraction);
  require(keyframe.max_interval_s > 0, file, "keyframe.max_interval_s", "> 0", keyframe.max_interval_s);
  require(quality.min_image_std >= 0, file, "quality.min_image_std", ">= 0", quality.min_image_std);
  require(quality.max_saturated_fraction > 0 && quality.max_saturated_fraction <= 1, file,
          "quality.max_saturated_fraction", "in (0, 1]", quality.max_saturated_fraction);
  require(quality.min_signal_to_noise >= 0, file, "quality.min_signal_to_noise", ">= 0",
          quality.min_signal_to_noise);
  require(quality.min_features_warning >= 0, file, "quality.min_features_warning", ">= 0",
          quality.min_features_warning);
}

std::string FrontendOptions::toJson() const {
  nlohmann::json j;
  const auto& d = detector;
  j["detector"] = {{"type", d.type}, {"max_features", d.max_features}, {"grid_cols", d.grid_cols},
                   {"grid_rows", d.grid_rows}, {"fast_threshold", d.fast_threshold},
                   {"fast_threshold_min", d.fast_threshold_min}, {"shi_tomasi_quality", d.shi_tomasi_quality},
                   {"min_distance_px", d.min_distance_px}, {"border_px", d.border_px}, {"clahe", d.clahe},
                   {"clahe_clip_limit", d.clahe_clip_limit}, {"clahe_tiles", d.clahe_tiles},
                   {"min_corner_snr", d.min_corner_snr}};
  j["klt"] = {{"window_px", klt.window_px}, {"pyramid_levels", klt.pyramid_levels},
              {"max_iterations", klt.max_iterations}, {"epsilon", klt.epsilon},
              {"max_fb_error_px", klt.max_fb_error_px}, {"normalise_brightness", klt.normalise_brightness},
              {"prefilter_sigma_px", klt.prefilter_sigma_px}, {"highpass_px", klt.highpass_px},
              {"max_flow_deviation_px", klt.max_flow_deviation_px},
              {"flow_deviation_fraction", klt.flow_deviation_fraction}, {"flow_neighbours", klt.flow_neighbours},
              {"anchor_frames", klt.anchor_frames}, {"max_anchor_shift_px", klt.max_anchor_shift_px},
              {"imu_rotation_prior", klt.imu_rotation_prior}, {"min_track_snr", klt.min_track_snr}};
  j["stereo"] = {{"enabled", stereo.enabled}, {"max_epipolar_px", stereo.max_epipolar_px},
                 {"max_fb_error_px", stereo.max_fb_error_px}, {"min_depth_m", stereo.min_depth_m},
                 {"max_depth_m", stereo.max_depth_m}, {"init_depth_m", stereo.init_depth_m},
                 {"pyramid_levels", stereo.pyramid_levels}, {"tracked_forward_only", stereo.tracked_forward_only},
                 {"max_depth_change", stereo.max_depth_change}};
  j["ransac"] = {{"enabled", ransac.enabled}, {"threshold_px", ransac.threshold_px},
                 {"confidence", ransac.confidence}, {"max_iterations", ransac.max_iterations},
                 {"min_points", ransac.min_points}, {"use_rotation_prior", ransac.use_rotation_prior}};
  j["evidence"] = {{"patch_radius_px", evidence.patch_radius_px}, {"saturation_level", evidence.saturation_level},
                   {"export_patch_px", evidence.export_patch_px}};
  j["weight"] = {{"snr_half", weight.snr_half}, {"sigma_fb_px", weight.sigma_fb_px},
                 {"sigma_stereo_px", weight.sigma_stereo_px}, {"sigma_epipolar_px", weight.sigma_epipolar_px},
                 {"young_weight", weight.young_weight}, {"length_scale_frames", weight.length_scale_frames},
                 {"w_min", weight.w_min}};
  j["keyframe"] = {{"min_parallax_px", keyframe.min_parallax_px},
                   {"min_tracked_fraction", keyframe.min_tracked_fraction},
                   {"max_interval_s", keyframe.max_interval_s}};
  j["quality"] = {{"min_image_std", quality.min_image_std},
                  {"max_saturated_fraction", quality.max_saturated_fraction},
                  {"min_signal_to_noise", quality.min_signal_to_noise},
                  {"min_features_warning", quality.min_features_warning}};
  return j.dump(2);
}

}  // namespace hvio::frontend
