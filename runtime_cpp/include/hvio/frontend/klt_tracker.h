// Pyramidal Lucas-Kanade tracking with the forward-backward check: track a -> b, then the
// result back b -> a; the distance between the start and the returned point is e_fb, the
// paper's "perceptual asymmetry" (method.md M3). It is kept per feature as evidence.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "hvio/frontend/frontend_options.h"

namespace hvio::frontend {

/// An image pyramid as cv::calcOpticalFlowPyrLK takes it (built once, used for several calls).
using Pyramid = std::vector<cv::Mat>;
/// Without derivatives (cheaper, ~1/5 of the cost) when the pyramid is only ever the target
/// image b of a forward-only track (the right image of stereo without its backward check).
Pyramid buildPyramid(const cv::Mat& grey, const KltOptions& o, bool with_derivatives = true);

struct KltResult {
  std::vector<cv::Point2f> pts;    ///< position in image b
  std::vector<float> fb_error_px;  ///< forward-backward error (inf where the track failed)
  std::vector<unsigned char> ok;   ///< tracked, inside image b, and e_fb <= max_fb_error_px
  /// Smaller eigenvalue of the mean gradient tensor (grey levels^2 / px^2 of image a) over the
  /// window at `from`, as OpenCV solves with it (trackForwardBackward only; NaN where failed).
  std::vector<float> min_eig;
};

/// Tracks `from` (in image a) into image b. `initial` (optional, same size) is the predicted
/// position in b (e.g. from an IMU rotation or a stereo prior); otherwise b's search starts at
/// `from`.
KltResult trackForwardBackward(const Pyramid& a, const Pyramid& b, const std::vector<cv::Point2f>& from,
                               const std::vector<cv::Point2f>* initial, const KltOptions& o, double max_fb_error_px);

/// Forward only (no backward pass): ok = tracked and inside b; fb_error_px is 0 where ok.
KltResult trackForward(const Pyramid& a, const Pyramid& b, const std::vector<cv::Point2f>& from,
                       const std::vector<cv::Point2f>* initial, const KltOptions& o);

}  // namespace hvio::frontend
