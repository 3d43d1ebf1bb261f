#include "hvio/frontend/reliability_weight.h"

#include <algorithm>
#include <cmath>

namespace hvio::frontend {

float handMadeWeight(const FeatureEvidence& e, bool has_stereo, const WeightOptions& p) {
  // method.md (M3); the formula is written out in reliability_weight.h.
  const double s2 = static_cast<double>(e.gradient_snr) * e.gradient_snr;
  const double contrast = s2 / (s2 + p.snr_half * p.snr_half);
  auto kernel = [](double r, double sigma) { return std::exp(-0.5 * (r / sigma) * (r / sigma)); };
  double consistency = kernel(e.fb_error_px, p.sigma_fb_px) * kernel(e.reprojection_rms_px, p.sigma_epipolar_px);
  if (has_stereo) consistency *= kernel(e.stereo_residual_px, p.sigma_stereo_px);
  const double age = std::max(0.0, static_cast<double>(e.track_length) - 1.0);
  consistency *= 1.0 - (1.0 - p.young_weight) * std::exp(-age / p.length_scale_frames);
  const double saturation = 1.0 - std::clamp(static_cast<double>(e.patch_saturation), 0.0, 1.0);
  const double w = contrast * consistency * saturation;
  return static_cast<float>(std::clamp(std::isfinite(w) ? w : 0.0, p.w_min, 1.0));
}

}  // namespace hvio::frontend
