// Corner detection with spatial bucketing: the image is cut into a grid and each cell is
// filled up to its quota, so features spread over weak-texture images instead of clumping
// on the one textured rock.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "hvio/frontend/frontend_options.h"

namespace hvio::frontend {

/// New corners in `grey` (CV_8UC1), at least min_distance_px from `existing` and from each
/// other, at most max_features - existing.size() of them, best response first per cell.
/// With `gate`, a candidate must also reach o.min_corner_snr (cornerSnr of image_filter.h).
struct CornerGate {
  cv::Mat smooth;             ///< the pre-filtered (not contrast-stretched) image
  double noise_grad_var = 0;  ///< noise_sigma^2 * noiseGradientVariance(prefilter sigma)
};
std::vector<cv::Point2f> detectFeatures(const cv::Mat& grey, const std::vector<cv::Point2f>& existing,
                                        const DetectorOptions& o, const CornerGate* gate = nullptr);

}  // namespace hvio::frontend
