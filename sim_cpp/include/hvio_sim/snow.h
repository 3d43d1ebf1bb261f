// Marine snow: particles fixed in the world (a periodic cell), lit by the lamps and the ambient
// light, bilinearly splatted (sharp) or, within 0.5 m of the lens, defocused at quarter
// resolution; occluded by the rendered scene. The physics of hybrid_vio/sim/snow.py.
#pragma once

#include <vector>

#include "hvio_sim/camera.h"

namespace hvio::sim {

struct SnowParticles {
  const double* p_cell = nullptr;      // [n, 3] positions in one cell (m)
  const double* size_m = nullptr;      // [n]
  const double* brightness = nullptr;  // [n]
  int n = 0;
  double cell_m = 4.0;
};

struct SnowLight {
  double beta_per_m[3];
  double ambient_rgb[3];
  double intensity = 0;
  double cone_half_angle_rad = 0.7;
  std::vector<double> lamps;  // per lamp: p_c (3), axis_c (3)
  double ambient_on = 1, lamps_on = 1;
};

/// Adds the particles' radiance to out [3, H, W]; depth [H, W] (z, inf = open water) occludes.
/// T_w_c: row-major 4x4. Returns the number of particles drawn.
int addMarineSnow(const SnowParticles& p, const CameraIntrinsics& cam, const double T_w_c[16], const SnowLight& light,
                  const float* depth_m, float* out);

}  // namespace hvio::sim
