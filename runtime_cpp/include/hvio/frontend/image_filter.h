// Image conditioning for tracking and detection under sensor noise and uneven light:
//  - a Gaussian pre-filter (sensor noise; 1-px marine-snow specks and hot pixels),
//  - an optional high-pass (box mean removed) so a light pattern fixed to the camera (lamp
//    backscatter, vignetting) does not pull KLT towards zero motion,
//  - the corner strength of a point relative to what noise alone would give.
#pragma once

#include <opencv2/core.hpp>

namespace hvio::frontend {

/// Gaussian blur with an explicit odd kernel of 2*ceil(3 sigma)+1 taps (the same kernel as
/// noiseGradientVariance assumes); sigma <= 0 returns the input.
cv::Mat gaussianPrefilter(const cv::Mat& grey, double sigma_px);

/// Gain that maps an image of grey-level std `std` to std 48 (the tracking images' contrast;
/// std below 1 is taken as 1 so a flat frame is not blown up into noise).
inline double brightnessGain(double std) { return 48.0 / (std > 1.0 ? std : 1.0); }

/// The 8-bit image KLT tracks: `smooth` with its local mean (box of side 2*highpass_px+1)
/// removed when highpass_px > 0, then a global gain and offset to mean 128, std 48.
cv::Mat trackingImage(const cv::Mat& smooth, int highpass_px);

/// Variance of a central-difference gradient (I(x+1)-I(x-1))/2 of white noise of std 1 after
/// gaussianPrefilter(sigma_px): sum((g[i+1]-g[i-1])/2)^2 * sum(g[j]^2). No blur: 0.5.
double noiseGradientVariance(double sigma_px);

/// Smaller eigenvalue of the mean gradient tensor over the (2r+1)^2 window at uv of `smooth`
/// (central differences), divided by the gradient variance of noise of std noise_sigma after
/// the same filter. Noise alone gives ~1; a trackable corner several times that.
double cornerSnr(const cv::Mat& smooth, const cv::Point2f& uv, int r, double noise_grad_var);

}  // namespace hvio::frontend
