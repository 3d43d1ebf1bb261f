// Options of the biological census (docs/census.md): which frames, the detector or the
// simulator's true boxes, back-projection, tracking, 3D merging, M6 and the density grid.
// Section `census` of a runtime config; each key is a row of table() (census_options.cpp).
#pragma once

#include <string>

#include "hvio/core/option_table.h"

namespace hvio::census {

struct CensusOptions {
  bool enabled = false;      ///< detector on keyframes in its own thread, animals mapped and counted
  std::string model;         ///< detector ONNX; empty: models/detector/uodd_detector.onnx of the source tree
  std::string oracle_boxes;  ///< COCO annotations (instance boxes) used instead of the detector; empty: detector
  double oracle_time_offset_s = 0.0;     ///< t_pipeline = annotation timestamp_ns + this (the camera's time offset)
  double score_threshold = 0.4;          ///< detections below this score are not used
  double min_keyframe_interval_s = 0.0;  ///< at most one census frame per this much time (0: every keyframe)
  int queue_capacity = 8;                ///< keyframes waiting for the census thread; beyond: skipped, counted
  double min_box_px = 6.0;               ///< boxes with a smaller side are not used
  double border_px = 2.0;                ///< boxes touching the image border closer than this are not used
  // Back-projection.
  int min_depth_points = 2;        ///< stereo points / landmarks inside a box to use their depth
  double max_depth_m = 6.0;        ///< depths beyond this are not used
  double plane_radius_m = 1.5;     ///< landmarks within this of the view centre fit the seabed plane
  double pixel_sigma_frac = 0.08;  ///< box-centre pixel sigma as a fraction of the box size
  double position_sigma_floor_m = 0.01;
  // Short-term 2D tracking (box predicted by the VIO motion).
  double track_min_iou = 0.2;    ///< predicted box vs detection: IoU to continue a track
  double track_max_gap_s = 1.5;  ///< a track not seen for this long ends
  // 3D merging.
  double merge_chi2 = 11.34;           ///< Mahalanobis gate (chi-square, 3 dof, 99 %)
  double merge_max_distance_m = 0.25;  ///< and never farther apart than this
  double map_sigma_m = 0.03;           ///< added to both covariances when merging (map error)
  double length_sigma_frac = 0.25;     ///< ... and this x the animal's length (its point wanders along a long body)
  bool deform_on_loop = true;          ///< method.md (M6): animals move with their keyframes on loop closure
  double deform_sigma_m = 1.0;         ///< M6 weights: Gaussian in keyframe-animal distance
  int min_observations = 2;            ///< animals seen fewer times are not counted
  // Bounded storage and the live census.
  double merge_interval_s = 2.0;  ///< ended tracks are merged this often (census time), and after each loop
  int max_track_samples = 32;     ///< per track: lengths and M6 anchors kept (a thinned sample beyond)
  int max_cluster_members = 8;  ///< per animal: merged tracks kept apart for M6 (beyond, the two closest in time fold)
  // Density.
  double grid_cell_m = 1.0;       ///< density sub-region size
  double coverage_cell_m = 0.25;  ///< coverage raster cell: seabed seen by the census frames
  double density_sigma_m = 0.75;  ///< kernel of the density map whose maximum is the density centre

  static const options::Table<CensusOptions>& table();
};

}  // namespace hvio::census
