// Optics and sensor: motion blur along each pixel's exact image motion over the shutter time,
// then vignetting, gain, shot + read noise, gamma and 8-bit quantisation.
#pragma once

#include <cstdint>
#include <vector>

#include "hvio_sim/camera.h"

namespace hvio::sim {

/// The motion of each pixel's 3-D point (rays_c [H*W, 3] z = 1 times depth [H*W], inf -> 20 m)
/// from the mid-exposure camera to the camera at the end of the exposure (row-major R, t).
struct ExposureMotion {
  const float* rays_c = nullptr;
  const float* depth_m = nullptr;
  float R_end_mid[9];
  float t_end_mid[3];
};

/// Averages img [3, H, W] along each pixel's motion path (the start of the exposure mirrors the
/// end) with `taps` samples into out. Returns false (out untouched) when the largest image
/// motion is below a third of a pixel: no visible blur.
bool motionBlur(const CameraIntrinsics& cam, const ExposureMotion& m, int taps, const float* img, float* out);

struct SensorParams {
  float gain = 1;  // gain x exposure scale
  float shot_noise = 0;
  float read_noise = 0;
  float gamma = 2.2f;
  bool colour = true;
};

/// Linear radiance [3, H, W] x vignette [H, W] -> uint8, BGR interleaved [H, W, 3] (colour) or
/// grey [H, W]; noise: standard normal draws [C, H, W] (C = 3 colour, 1 grey).
void expose(const SensorParams& p, int width, int height, const float* radiance, const float* vignette,
            const float* noise, std::uint8_t* out);

}  // namespace hvio::sim
