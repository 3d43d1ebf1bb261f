// Image evidence of one feature: contrast and intensity statistics of the patch around it,
// on the raw image (the signal the camera got, before contrast normalisation).
#pragma once

#include <opencv2/core.hpp>

#include "hvio/core/features.h"
#include "hvio/frontend/frontend_options.h"

namespace hvio::frontend {

/// Fills rms_contrast, gradient_snr, patch_mean and patch_saturation of `ev` from the
/// (2r+1)^2 patch of `grey` (CV_8UC1) centred on `uv` (clipped at the image edge).
///   rms_contrast = std(I) / mean(I)                       (0 where mean is 0)
///   gradient_snr = sqrt(mean(gx^2 + gy^2)) / noise_sigma   (central differences, grey levels)
void patchEvidence(const cv::Mat& grey, const cv::Point2f& uv, double noise_sigma, const EvidenceOptions& o,
                   FeatureEvidence* ev);

/// The small patch kept for the learned model (export_patch_px square, bilinear, CV_8U);
/// empty when export_patch_px is 0.
cv::Mat exportPatch(const cv::Mat& grey, const cv::Point2f& uv, const EvidenceOptions& o);

}  // namespace hvio::frontend
