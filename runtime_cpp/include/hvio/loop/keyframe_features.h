// What the keyframe database keeps of a keyframe for place recognition and verification
// (docs/loop_closure.md): ORB corners of the left image with their descriptors, and for the
// corners the right image also shows, the stereo point in the body frame.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "hvio/core/conventions.h"
#include "hvio/frontend/camera_model.h"
#include "hvio/loop/loop_options.h"

namespace hvio::loop {

struct KeyframeFeatures {
  TimeNs t_ns = 0;
  std::vector<cv::Point2d> xn;          ///< left corners, undistorted normalised plane
  cv::Mat descriptors;                  ///< CV_8U, one ORB row per corner
  std::vector<Eigen::Vector3d> p_b;     ///< stereo point of corner i in the body frame ...
  std::vector<std::uint8_t> has_point;  ///< ... where has_point[i]
  int n_points = 0;
};

/// The stereo rig as the loop thread needs it.
struct StereoRig {
  frontend::CameraModel left, right;
};

/// ORB on both images, left-right descriptor matches kept where the two rays meet: the
/// triangulated point reprojects within stereo_max_residual_px in both images, in front of both
/// cameras and nearer than max_depth_m. `right` empty: corners without points (mono).
KeyframeFeatures extractKeyframeFeatures(TimeNs t_ns, const cv::Mat& left, const cv::Mat& right, const StereoRig& rig,
                                         const LoopOptions& options);

/// The database's ORB (same parameters) on a grey image: one 32-byte row per corner. For
/// training the vocabulary on images of any camera.
cv::Mat orbDescriptors(const cv::Mat& grey, int n_features);

/// Indices (query i, match j) of ratio-test matches (best < 0.8 x second best, Hamming <= 64)
/// from the query's corners to the match's corners that have a stereo point.
std::vector<std::pair<int, int>> matchToPoints(const KeyframeFeatures& query, const KeyframeFeatures& match);

}  // namespace hvio::loop
