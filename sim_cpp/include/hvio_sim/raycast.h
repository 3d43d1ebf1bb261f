// The simulator's per-pixel ray caster: height-field floor (Newton steps on h with its exact
// gradient), tank walls and the water surface as planes, animals as analytic ellipsoids with
// procedural texture; shading with ambient light and the vehicle's lamps, and the underwater
// image formation of method.md M7 with the lamps' tabulated backscatter. One camera per call,
// one thread: frames are rendered in parallel by worker processes (hybrid_vio/sim/parallel.py).
#pragma once

#include <cstdint>
#include <vector>

#include "hvio_sim/grid.h"

namespace hvio::sim {

constexpr float kTMaxM = 40.0f;  // rays longer than this see open water

/// The static floor of a scene (world frame, z up): [0, size_x] x [0, size_y].
struct FloorScene {
  MapView height;   // [rows, cols, 3]: h, dh/dx, dh/dy (m)
  MapView albedo0;  // [rows, cols, 3] mip level 0, linear reflectance
  MapView albedo2;  // [rows, cols, 3] mip level 2
  float size_x_m = 0, size_y_m = 0;
  float texel_m = 0.01f;  // level-0 texel
  int newton_steps = 4;
  MapView wall;  // [rows, cols, 3] wrap-around wall texture; empty: no walls
  float wall_texel_m = 0.01f;
  float walls_height_m = 0;  // 0: no walls
  float surface_z_m = 2.0f;
};

/// The water (M7) and the ambient light field.
struct WaterParams {
  float beta_per_m[3] = {0, 0, 0};
  float veil_rgb[3] = {0, 0, 0};
  float ambient_rgb[3] = {0, 0, 0};
};

struct LampParams {
  float p_c[3];     // lamp position in the camera frame (m)
  float axis_c[3];  // beam direction in the camera frame (unit)
};

struct LightsParams {
  float colour_rgb[3] = {1, 1, 1};
  float intensity = 0;
  float cone_half_angle_rad = 0.7f;
  std::vector<LampParams> lamps;  // of this camera
};

/// Lamp backscatter S(pixel, d) tabulated on a coarse pixel grid x log-distance:
/// [rows, cols, n_d, 3], nodes logspaced over [d_min, d_max].
struct BackscatterTable {
  const float* data = nullptr;
  int rows = 0, cols = 0, n_d = 0;
  float d_min_m = 0.05f, d_max_m = 20.0f;
};

/// Per class (0 sea_cucumber, 1 sea_urchin, 2 scallop, 3 starfish): the plane waves of its
/// band-limited texture noise, sum of sin(p . freq_k + phase_k).
constexpr int kTexWaves = 24;
struct AnimalTextures {
  float freq[4][kTexWaves][3];
  float phase[4][kTexWaves];
};

/// An animal to intersect and the pixel rectangle [r0, r1) x [c0, c1) where it may appear.
struct AnimalInView {
  float R_w_a[9];  // row-major
  float c_w[3];    // ellipsoid centre
  float semi_axes_m[3];
  int cls = 0;
  int id = 0;
  float tone_a[3], tone_b[3];
  int r0 = 0, r1 = 0, c0 = 0, c1 = 0;
  // a real instance's appearance (hybrid_vio/sim/appearance.py), or null: procedural texture.
  // [n, n, 6] over the animal's top view, u along x, v along y in [-1, 1]: linear albedo rgb,
  // relief h in [0, 1] (0 = outside the silhouette) and its slopes dh/du, dh/dv
  const float* appearance = nullptr;
  int appearance_n = 0;
};

/// The relief of a textured animal in its unit frame: z = kReliefBase + (1 - kReliefBase) h(u, v).
constexpr float kReliefBase = -0.5f;

/// The fixed part of one camera: per-pixel rays in the optical frame (z = 1) and their lengths.
struct CameraRays {
  const float* rays_c = nullptr;   // [H*W, 3]
  const float* ray_len = nullptr;  // [H*W]
  int width = 0, height = 0;
  float fx = 1;
};

struct FrameState {
  float R_w_c[9];  // row-major
  float o_w[3];
  float ambient_on = 1;
  float lamps_on = 1;
  // true radiance: the scene as in clear water under the same light (no attenuation along the
  // line of sight, no veil, no backscatter); the light reaching each surface is unchanged
  bool clear_water = false;
};

/// Outputs, caller-owned: radiance [3, H, W] planar linear RGB; depth [H, W] along the optical
/// axis (inf = nothing hit); instance [H, W] animal id or -1.
struct RenderTargets {
  float* radiance = nullptr;
  float* depth_m = nullptr;
  std::int32_t* instance = nullptr;
};

// Holds per-pixel scratch of the last camera: one render() at a time per object (each worker
// process has its own).
class Raycaster {
 public:
  Raycaster(FloorScene floor, WaterParams water, AnimalTextures textures)
      : floor_(floor), water_(water), tex_(textures) {}

  void render(const CameraRays& cam, const LightsParams& lights, const BackscatterTable& bs, const FrameState& frame,
              const std::vector<AnimalInView>& animals, RenderTargets out);

  /// Band-limited 3-D texture noise of a class at p (m), in about [-1, 1].
  float textureNoise(int cls, const float p[3], float scale = 1.0f) const;

 private:
  void castGeometry(const CameraRays& cam, const FrameState& f, float* t_out);
  void castAnimal(const CameraRays& cam, const FrameState& f, const AnimalInView& a, float* t_best, std::int32_t* ids);
  void shade(const CameraRays& cam, const LightsParams& lights, const BackscatterTable& bs, const FrameState& f,
             const float* t, const std::int32_t* ids, float* radiance);
  void animalAlbedo(const AnimalInView& a, const float q[3], float out[3]) const;
  bool castEllipsoid(const AnimalInView& a, const float ol[3], const float dl[3], float C, float* t, float q[3]) const;
  bool hitRelief(const AnimalInView& a, const float ol[3], const float dl[3], float t0, float t1, float* t, float q[3],
                 float n_unit[3]) const;

  FloorScene floor_;
  WaterParams water_;
  AnimalTextures tex_;
  // per-pixel scratch of the last camera: normal (world), kind, wall (u, v), animal albedo
  std::vector<float> normal_, wall_uv_, albedo_;
  std::vector<std::uint8_t> kind_;
  static constexpr int kRowFields = 19;  // shading's per-row structure of arrays
  std::vector<float> row_;
  std::vector<float> bs_row_;
  std::vector<float> geo_row_;  // ray directions, t and slopes of the row in the Newton steps
};

}  // namespace hvio::sim
