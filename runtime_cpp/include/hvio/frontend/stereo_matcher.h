// Left -> right matching by KLT on the raw (unrectified) images of either distortion model,
// checked against the calibration: distance to the epipolar line and the triangulated depth
// (the disparity-range check of a rectified rig, written for an unrectified one).
#pragma once

#include <limits>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "hvio/frontend/camera_model.h"
#include "hvio/frontend/frontend_options.h"
#include "hvio/frontend/klt_tracker.h"

namespace hvio::frontend {

struct StereoMatches {
  std::vector<cv::Point2f> uv1;    ///< pixel in the right image
  std::vector<unsigned char> ok;   ///< passed KLT, fb, epipolar and depth checks
  std::vector<float> epipolar_px;  ///< distance to the epipolar line, right-camera px
  std::vector<float> depth_m;      ///< triangulated depth along the left optical axis
};

/// Distance (right-camera pixels, measured on the undistorted normalised plane times fx) of
/// the right observation from the epipolar line of the left one, and the triangulated depth
/// z in the left camera (NaN if the rays do not meet in front of both cameras).
void epipolarCheck(const CameraModel& left, const CameraModel& right, const Eigen::Isometry3d& T_c1_c0,
                   const cv::Point2f& uv0, const cv::Point2f& uv1, float* epipolar_px, float* depth_m);

/// `prior_depth_m` (optional, one per point): a track's last stereo depth, where the search in
/// the right image starts (it saves KLT iterations); NaN = unknown, searched from
/// `fallback_depth_m` (NaN: s.init_depth_m). With s.tracked_forward_only the points with a
/// prior are matched forward only and must land within s.max_depth_change of it instead of
/// passing the backward check.
StereoMatches matchStereo(const Pyramid& left_pyr, const Pyramid& right_pyr, const std::vector<cv::Point2f>& uv0,
                          const CameraModel& left, const CameraModel& right, const Eigen::Isometry3d& T_c1_c0,
                          const StereoOptions& s, const KltOptions& klt,
                          const std::vector<float>* prior_depth_m = nullptr,
                          float fallback_depth_m = std::numeric_limits<float>::quiet_NaN());

}  // namespace hvio::frontend
