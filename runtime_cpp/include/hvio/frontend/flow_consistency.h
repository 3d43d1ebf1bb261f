// Local flow consistency: a tracked point must move like its neighbours. KLT locks onto
// things that do not move with the floor (marine snow, a lamp pattern fixed to the camera,
// noise) and the forward-backward check cannot see it (the lock is symmetric); the epipolar
// test cannot either (zero flow fits any pure translation). The floor's flow is smooth, so a
// track whose flow differs from the component-wise median of its k nearest neighbours by
// more than max_deviation_px is rejected.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace hvio::frontend {

/// 1 where |flow_i - median(flow of the k nearest other points)| <= max_deviation_px +
/// fraction * |that median| (KLT errors grow with the displacement and its blur); with
/// fewer than k+1 points every point passes (nothing to compare with). `deviation_px` (if
/// given) receives each point's deviation.
std::vector<unsigned char> flowConsistent(const std::vector<cv::Point2f>& from, const std::vector<cv::Point2f>& to,
                                          int k, double max_deviation_px, std::vector<float>* deviation_px = nullptr,
                                          double fraction = 0.0);

}  // namespace hvio::frontend
