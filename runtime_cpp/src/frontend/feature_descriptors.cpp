#include "hvio/frontend/feature_descriptors.h"

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstring>

namespace hvio::frontend {

namespace {

constexpr int kPatchSizePx = 31;  // ORB's patch; its radius is also the border kept clear
constexpr int kHalfPatchPx = kPatchSizePx / 2;

// Orientation of the patch around (u, v) by its intensity centroid (Rosin; ORB's angle), degrees.
float centroidAngleDeg(const cv::Mat& grey, int u, int v) {
  double m01 = 0, m10 = 0;
  for (int dy = -kHalfPatchPx; dy <= kHalfPatchPx; ++dy) {
    const int half_width = static_cast<int>(std::sqrt(kHalfPatchPx * kHalfPatchPx - dy * dy));
    const std::uint8_t* row = grey.ptr<std::uint8_t>(v + dy);
    for (int dx = -half_width; dx <= half_width; ++dx) {
      const double i = row[u + dx];
      m10 += dx * i;
      m01 += dy * i;
    }
  }
  float angle = static_cast<float>(std::atan2(m01, m10) * 180.0 / M_PI);
  return angle < 0 ? angle + 360.f : angle;
}

}  // namespace

void describeFeatures(const cv::Mat& grey, std::vector<FeatureObs>* obs) {
  if (grey.empty() || grey.type() != CV_8U) return;
  std::vector<cv::KeyPoint> keypoints;
  const int margin = kHalfPatchPx + 2;  // + ORB's blur
  for (size_t i = 0; i < obs->size(); ++i) {
    FeatureObs& o = (*obs)[i];
    o.has_descriptor = false;
    const int u = static_cast<int>(std::lround(o.uv0.x)), v = static_cast<int>(std::lround(o.uv0.y));
    if (u < margin || v < margin || u >= grey.cols - margin || v >= grey.rows - margin) continue;
    cv::KeyPoint k(cv::Point2f(static_cast<float>(u), static_cast<float>(v)), kPatchSizePx,
                   centroidAngleDeg(grey, u, v), 0.f, 0, static_cast<int>(i));
    keypoints.push_back(k);
  }
  if (keypoints.empty()) return;
  cv::Mat descriptors;
  cv::ORB::create(static_cast<int>(keypoints.size()), 1.2f, 1, kHalfPatchPx, 0, 2, cv::ORB::HARRIS_SCORE, kPatchSizePx)
      ->compute(grey, keypoints, descriptors);
  for (int r = 0; r < descriptors.rows; ++r) {
    FeatureObs& o = (*obs)[static_cast<size_t>(keypoints[static_cast<size_t>(r)].class_id)];
    std::memcpy(o.descriptor.data(), descriptors.ptr<std::uint8_t>(r), o.descriptor.size());
    o.has_descriptor = true;
  }
}

}  // namespace hvio::frontend
