#include "hvio/census/census_options.h"

namespace hvio::census {

const options::Table<CensusOptions>& CensusOptions::table() {
  using namespace options;
  using C = CensusOptions;
  // clang-format off
  static const Table<C> rows = {
      flag("enabled", &C::enabled, "biological census: detector on keyframes in its own thread, animals mapped and counted (docs/census.md)"),
      text("model", &C::model, "detector ONNX; empty: models/detector/uodd_detector.onnx of the source tree"),
      text("oracle_boxes", &C::oracle_boxes, "COCO annotations whose boxes replace the detector (hvio run --oracle-boxes); empty: the detector"),
      number("oracle_time_offset_s", &C::oracle_time_offset_s, Bounds::any(), "pipeline time = annotation timestamp_ns + this, s (the camera's time offset)"),
      number("score_threshold", &C::score_threshold, Bounds::closed(0, 1), "detections below this score are not used"),
      number("min_keyframe_interval_s", &C::min_keyframe_interval_s, Bounds::atLeast(0), "at most one census frame per this much time, s; 0: every keyframe"),
      number("queue_capacity", &C::queue_capacity, Bounds::atLeast(1), "keyframes waiting for the census thread; beyond, skipped and counted"),
      number("min_box_px", &C::min_box_px, Bounds::atLeast(0), "boxes with a smaller side are not used, px"),
      number("border_px", &C::border_px, Bounds::atLeast(0), "boxes closer than this to the image border are not used (cut animals), px"),
      number("min_depth_points", &C::min_depth_points, Bounds::atLeast(1), "stereo points or landmarks inside a box needed to take their depth"),
      number("max_depth_m", &C::max_depth_m, Bounds::positive(), "depths beyond this are not used, m"),
      number("plane_radius_m", &C::plane_radius_m, Bounds::positive(), "landmarks within this of the view centre fit the local seabed plane, m"),
      number("pixel_sigma_frac", &C::pixel_sigma_frac, Bounds::positive(), "box-centre pixel sigma as a fraction of the box size"),
      number("position_sigma_floor_m", &C::position_sigma_floor_m, Bounds::positive(), "smallest position sigma of one observation, m"),
      number("track_min_iou", &C::track_min_iou, Bounds::closed(0, 1), "2D tracking: IoU of the VIO-predicted box and a detection to continue a track"),
      number("track_max_gap_s", &C::track_max_gap_s, Bounds::positive(), "2D tracking: a track not seen for this long ends, s"),
      number("merge_chi2", &C::merge_chi2, Bounds::positive(), "3D merging: Mahalanobis gate (chi-square, 3 dof; 11.34 = 99 %)"),
      number("merge_max_distance_m", &C::merge_max_distance_m, Bounds::positive(), "3D merging: never farther apart than this, m"),
      number("map_sigma_m", &C::map_sigma_m, Bounds::atLeast(0), "3D merging: map error added to both covariances, m"),
      number("length_sigma_frac", &C::length_sigma_frac, Bounds::atLeast(0), "3D merging: and this x the animal's length (the point wanders along a long body)"),
      flag("deform_on_loop", &C::deform_on_loop, "method.md (M6): animals move with their keyframes when loop closure corrects them"),
      number("deform_sigma_m", &C::deform_sigma_m, Bounds::positive(), "M6 weights: Gaussian in keyframe-animal distance, m"),
      number("min_observations", &C::min_observations, Bounds::atLeast(1), "animals seen in fewer census frames are not counted"),
      number("merge_interval_s", &C::merge_interval_s, Bounds::atLeast(0), "ended tracks are merged this often (census frames' time), and after each accepted loop, s"),
      number("max_track_samples", &C::max_track_samples, Bounds::atLeast(2), "per track: observation lengths and M6 anchor keyframes kept (beyond, a thinned sample)"),
      number("max_cluster_members", &C::max_cluster_members, Bounds::atLeast(1), "per animal: merged tracks kept apart for M6 (beyond, the two closest in time are folded)"),
      number("grid_cell_m", &C::grid_cell_m, Bounds::positive(), "density sub-region size, m"),
      number("coverage_cell_m", &C::coverage_cell_m, Bounds::positive(), "coverage raster cell (seabed seen by the census frames), m"),
      number("density_sigma_m", &C::density_sigma_m, Bounds::positive(), "density kernel whose maximum is the density centre, m"),
  };
  // clang-format on
  return rows;
}

}  // namespace hvio::census
