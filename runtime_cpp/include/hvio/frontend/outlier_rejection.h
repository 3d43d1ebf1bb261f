// Geometric outlier rejection between two frames of one camera, on undistorted normalised
// coordinates (so it holds for both distortion models): RANSAC on the essential matrix
// (5-point), or, given an IMU-predicted rotation, 2-point RANSAC on the translation direction
// only. Moving animals and particles are what it removes.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "hvio/frontend/frontend_options.h"

namespace hvio::frontend {

struct OutlierRejection {
  bool ran = false;                   ///< false: too few points or too little parallax to judge
  std::string model;                  ///< "essential" | "translation_given_rotation" | "none"
  std::vector<unsigned char> inlier;  ///< one per point (all 1 when !ran)
  std::vector<float> residual_px;     ///< epipolar distance to the model, px (0 when !ran)
};

/// `x_prev`, `x_cur`: normalised undistorted coordinates; `focal_px` converts the pixel
/// threshold; `R_cur_prev` (optional) rotates prev-camera vectors into the current camera.
OutlierRejection rejectOutliers(const std::vector<cv::Point2d>& x_prev, const std::vector<cv::Point2d>& x_cur,
                                double focal_px, const RansacOptions& o, const Eigen::Matrix3d* R_cur_prev);

}  // namespace hvio::frontend
