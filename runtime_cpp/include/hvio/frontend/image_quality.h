// Whole-image statistics: is the frame usable at all, and how noisy is it.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "hvio/frontend/frontend_options.h"

namespace hvio::frontend {

struct ImageQuality {
  double mean = 0.0, std = 0.0;     ///< grey levels
  double saturated_fraction = 0.0;  ///< pixels >= saturation level
  double noise_sigma = 0.0;         ///< estimateNoiseSigma of the frame, grey levels
  bool degenerate = false;          ///< black, saturated, uniform or noise only: nothing to track
  std::string reason;               ///< why, in words with the numbers, when degenerate
};

/// `grey` is CV_8UC1.
ImageQuality assessImage(const cv::Mat& grey, const QualityOptions& q, int saturation_level);

/// Standard deviation of the additive image noise, grey levels (Immerkaer, "Fast noise variance
/// estimation", CVIU 1996: a Laplacian-difference kernel that cancels edges to first order),
/// floored at 0.5 so that a synthetic noise-free image gives a finite SNR.
double estimateNoiseSigma(const cv::Mat& grey);

}  // namespace hvio::frontend
