// See raycast.h. Three passes per camera: geometry of the static scene (floor, walls,
// surface), the animals over their pixel rectangles (nearest first), then shading + water.
#include "hvio_sim/raycast.h"

#include "hvio_sim/fastmath.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hvio::sim {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
// cos of Snell's window half angle, asin(1 / 1.33) = 48.8 deg
const float kSnellCos = static_cast<float>(std::cos(std::asin(1.0 / 1.33)));
constexpr float kSqrt2 = 1.41421356237f;

enum Kind : std::uint8_t { kFloor = 0, kWall = 1, kSurface = 2 };

inline void rotate(const float R[9], const float v[3], float out[3]) {
  out[0] = R[0] * v[0] + R[1] * v[1] + R[2] * v[2];
  out[1] = R[3] * v[0] + R[4] * v[1] + R[5] * v[2];
  out[2] = R[6] * v[0] + R[7] * v[1] + R[8] * v[2];
}

inline void rotateT(const float R[9], const float v[3], float out[3]) {
  out[0] = R[0] * v[0] + R[3] * v[1] + R[6] * v[2];
  out[1] = R[1] * v[0] + R[4] * v[1] + R[7] * v[2];
  out[2] = R[2] * v[0] + R[5] * v[1] + R[8] * v[2];
}

inline float dot3(const float a[3], const float b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

}  // namespace

float Raycaster::textureNoise(int cls, const float p[3], float scale) const {
  const float x = p[0] * scale, y = p[1] * scale, z = p[2] * scale;
  float s = 0.f;
  for (int k = 0; k < kTexWaves; ++k) {
    const float* f = tex_.freq[cls][k];
    s += std::sin(x * f[0] + y * f[1] + z * f[2] + tex_.phase[cls][k]);
  }
  return s / kTexWaves * kSqrt2;
}

void Raycaster::castGeometry(const CameraRays& cam, const FrameState& f, float* t_out) {
  const int W = cam.width;
  const FloorScene& fl = floor_;
  const float ox = f.o_w[0], oy = f.o_w[1], oz = f.o_w[2];
  const bool walls = fl.walls_height_m > 0;
  // a row at a time, the Newton steps of all its pixels before the next step: the pixels are
  // independent, so the height-field lookups of many pixels are in flight at once (pixel by
  // pixel, every step waited for the previous one's memory reads)
  geo_row_.resize(6 * static_cast<size_t>(W));
  float *dx = geo_row_.data(), *dy = dx + W, *dz = dy + W, *tr = dz + W, *hx = tr + W, *hy = hx + W;
  for (int r = 0; r < cam.height; ++r) {
    const int i0 = r * W;
    for (int c = 0; c < W; ++c) {
      float d[3];
      rotate(f.R_w_c, cam.rays_c + 3 * (i0 + c), d);
      dx[c] = d[0], dy[c] = d[1], dz[c] = d[2];
      // floor: Newton steps on z(t) - h(x(t)) from the plane z = 0; a ray that does not point
      // down never meets it
      tr[c] = d[2] < -1e-4f ? std::clamp((0.f - oz) / d[2], 0.02f, kTMaxM) : kInf;
      hx[c] = hy[c] = 0.f;
    }
    for (int s = 0; s < fl.newton_steps; ++s) {
      for (int c = 0; c < W; ++c) {
        const float t = tr[c];
        if (!(dz[c] < -1e-4f)) continue;
        float h[3];
        sampleReflect<3>(fl.height, fl.size_x_m, fl.size_y_m, ox + t * dx[c], oy + t * dy[c], h);
        const float fz = oz + t * dz[c] - h[0];
        float fp = dz[c] - h[1] * dx[c] - h[2] * dy[c];
        fp = fp < -1e-4f ? fp : -1e-4f;
        const float step = std::clamp(fz / fp, -0.3f * t, 0.3f * t);  // damped: no jump to a far root
        tr[c] = std::clamp(t - step, 0.02f, kTMaxM);
        hx[c] = h[1], hy[c] = h[2];
      }
    }
    for (int c = 0; c < W; ++c) {
      const int i = i0 + c;
      const float d[3] = {dx[c], dy[c], dz[c]};
      float t = tr[c];
      float n[3] = {0.f, 0.f, 1.f};
      std::uint8_t kind = kFloor;
      if (d[2] < -1e-4f) {
        const float inv = 1.f / std::sqrt(hx[c] * hx[c] + hy[c] * hy[c] + 1.f);  // normal at the last sample
        n[0] = -hx[c] * inv;
        n[1] = -hy[c] * inv;
        n[2] = inv;
        if (!(t < kTMaxM - 1e-3f)) t = kInf;
      }
      if (walls) {
        // a wall can come first only if the floor hit is outside the tank (the tank is convex)
        const float tf = std::isfinite(t) ? t : kTMaxM;
        const float xf = ox + tf * d[0], yf = oy + tf * d[1];
        if (!(xf > 0.f && xf < fl.size_x_m && yf > 0.f && yf < fl.size_y_m)) {
          float best = kInf, nw[3] = {0, 0, 0}, uv[2] = {0, 0};
          for (int w = 0; w < 4; ++w) {
            const int axis = w / 2, other = 1 - axis;
            const float plane = (w % 2 == 0) ? 0.f : (axis == 0 ? fl.size_x_m : fl.size_y_m);
            const float ext = other == 1 ? fl.size_y_m : fl.size_x_m;
            const float dd = std::fabs(d[axis]) > 1e-6f ? d[axis] : 1e-6f;
            const float tw = (plane - f.o_w[axis]) / dd;
            const float p_other = f.o_w[other] + tw * d[other], pz = oz + tw * d[2];
            if (tw > 0.02f && pz < fl.walls_height_m && p_other >= -0.01f && p_other <= ext + 0.01f && tw < best) {
              best = tw;
              nw[0] = nw[1] = nw[2] = 0.f;
              nw[axis] = (w % 2 == 0) ? 1.f : -1.f;
              uv[0] = p_other;
              uv[1] = pz;
            }
          }
          if (best < t) {
            t = best;
            n[0] = nw[0], n[1] = nw[1], n[2] = nw[2];
            wall_uv_[2 * i] = uv[0];
            wall_uv_[2 * i + 1] = uv[1];
            kind = kWall;
          }
        }
      }
      if (d[2] > 1e-4f) {  // the water surface from below
        const float ts = (fl.surface_z_m - oz) / d[2];
        if (ts < t) {
          t = ts;
          kind = kSurface;
        }
      }
      t_out[i] = t;
      normal_[3 * i] = n[0];
      normal_[3 * i + 1] = n[1];
      normal_[3 * i + 2] = n[2];
      kind_[i] = kind;
    }
  }
}

void Raycaster::animalAlbedo(const AnimalInView& a, const float q[3], float out[3]) const {
  const float p[3] = {q[0] * a.semi_axes_m[0], q[1] * a.semi_axes_m[1], q[2] * a.semi_axes_m[2]};  // metres
  const float* ta = a.tone_a;
  const float* tb = a.tone_b;
  switch (a.cls) {
    case 0: {  // sea cucumber: papillae (bright tips, dark bases), paler underside at the edges
      const float nse = textureNoise(0, p);
      const float warts = nse > 0.25f ? 1.f : 0.f, pits = nse < -0.6f ? 1.f : 0.f;
      const float m = std::clamp(0.5f + 0.8f * textureNoise(0, p, 0.3f), 0.f, 1.f);
      const float belly = q[2] < -0.2f ? 1.f : 0.f;
      for (int k = 0; k < 3; ++k) {
        float o = ta[k] * (1.f - m) + tb[k] * m;
        o = o * (1.f - 0.6f * pits) + 0.5f * warts * ta[k];
        out[k] = o * (1.f - 0.3f * belly) + 0.3f * belly * ta[k] * 1.4f;
      }
      return;
    }
    case 1: {  // sea urchin
      const float nse = textureNoise(1, p);
      const float bright = 1.f + 0.6f * std::max(nse, 0.f), tip = nse > 0.8f ? 1.f : 0.f;
      for (int k = 0; k < 3; ++k) out[k] = ta[k] * bright + tb[k] * tip;
      return;
    }
    case 2: {  // scallop: ribs radiate from the hinge at -x, growth rings
      const float nse = textureNoise(2, p);
      const float phi = std::atan2(q[1], q[0] + 1.1f);
      const float rr = std::sqrt((q[0] + 1.1f) * (q[0] + 1.1f) + q[1] * q[1]);
      const float ribs = 0.5f + 0.5f * std::sin(phi * 34.f);
      const float rings = 0.5f + 0.5f * std::sin(rr * 30.f + 2.f * nse);
      const float m = 0.55f * ribs + 0.25f * rings;
      for (int k = 0; k < 3; ++k) out[k] = ta[k] * (1.f - m) + tb[k] * m;
      return;
    }
    default: {  // starfish: papulae dots on an orange body
      const float m = textureNoise(3, p) > 0.5f ? 1.f : 0.f;
      for (int k = 0; k < 3; ++k) out[k] = ta[k] * (1.f - 0.5f * m) + tb[k] * 0.5f * m;
    }
  }
}

namespace {

// The entry and exit of a ray (origin o, direction d, unit frame) through the box
// [-1, 1] x [-1, 1] x [kReliefBase, 1] that holds a textured animal's relief.
inline bool reliefBox(const float o[3], const float d[3], float* t0, float* t1) {
  const float lo[3] = {-1.f, -1.f, kReliefBase}, hi[3] = {1.f, 1.f, 1.f};
  float a = -kInf, b = kInf;
  for (int k = 0; k < 3; ++k) {
    if (std::fabs(d[k]) < 1e-12f) {
      if (o[k] < lo[k] || o[k] > hi[k]) return false;
      continue;
    }
    const float inv = 1.f / d[k];
    float ta = (lo[k] - o[k]) * inv, tb = (hi[k] - o[k]) * inv;
    if (ta > tb) std::swap(ta, tb);
    a = std::max(a, ta), b = std::min(b, tb);
  }
  *t0 = a, *t1 = b;
  return a < b && b > 0.f;
}

// The relief's texel (6 channels) at unit-frame (x, y); x runs along the texture's columns.
inline void reliefAt(const AnimalInView& a, float x, float y, float out[6]) {
  const int n = a.appearance_n;
  const MapView m{a.appearance, n, n, 6};
  bilinear<6>(m, borderCoord((x + 1.f) * 0.5f * n - 0.5f, n), borderCoord((y + 1.f) * 0.5f * n - 0.5f, n), out);
}

// Signed height of a unit-frame point above the relief; positive (outside) off the silhouette.
inline float aboveRelief(const AnimalInView& a, const float q[3], float tex[6]) {
  reliefAt(a, q[0], q[1], tex);
  if (!(tex[3] > 0.02f)) return 1.f;
  return q[2] - (kReliefBase + (1.f - kReliefBase) * tex[3]);
}

}  // namespace

// March along the ray through the relief's box, then bisect the first crossing: the surface
// of a real instance's silhouette with its relief (a height field over the animal's top view).
bool Raycaster::hitRelief(const AnimalInView& a, const float ol[3], const float dl[3], float t0, float t1, float* t,
                          float q[3], float n_unit[3]) const {
  constexpr int kSteps = 20, kBisect = 6;
  float tex[6];
  const float dt = (t1 - t0) / kSteps;
  float prev = t0;
  for (int s = 0; s <= kSteps; ++s) {
    const float ts = t0 + s * dt;
    const float p[3] = {ol[0] + ts * dl[0], ol[1] + ts * dl[1], ol[2] + ts * dl[2]};
    if (aboveRelief(a, p, tex) > 0.f) {
      prev = ts;
      continue;
    }
    float lo = prev, hi = ts;  // lo outside (or the entry), hi inside
    for (int b = 0; b < kBisect && s > 0; ++b) {
      const float mid = 0.5f * (lo + hi);
      const float pm[3] = {ol[0] + mid * dl[0], ol[1] + mid * dl[1], ol[2] + mid * dl[2]};
      (aboveRelief(a, pm, tex) > 0.f ? lo : hi) = mid;
    }
    *t = hi;
    for (int k = 0; k < 3; ++k) q[k] = ol[k] + hi * dl[k];
    reliefAt(a, q[0], q[1], tex);
    // z = base + (1 - base) h(x, y): the gradient of z - g(x, y), with dh/du = dh/dx
    n_unit[0] = -(1.f - kReliefBase) * tex[4];
    n_unit[1] = -(1.f - kReliefBase) * tex[5];
    n_unit[2] = 1.f;
    return true;
  }
  return false;
}

void Raycaster::castAnimal(const CameraRays& cam, const FrameState& f, const AnimalInView& a, float* t_best,
                           std::int32_t* ids) {
  const float* s = a.semi_axes_m;
  const float oc[3] = {f.o_w[0] - a.c_w[0], f.o_w[1] - a.c_w[1], f.o_w[2] - a.c_w[2]};
  float ol[3];
  rotateT(a.R_w_a, oc, ol);
  for (int k = 0; k < 3; ++k) ol[k] /= s[k];
  const float C = dot3(ol, ol) - 1.f;
  const bool textured = a.appearance != nullptr;
  for (int r = a.r0; r < a.r1; ++r) {
    for (int c = a.c0; c < a.c1; ++c) {
      const int i = r * cam.width + c;
      float d[3], dl[3];
      rotate(f.R_w_c, cam.rays_c + 3 * i, d);
      rotateT(a.R_w_a, d, dl);
      for (int k = 0; k < 3; ++k) dl[k] /= s[k];
      float t = 0.f, q[3], g[3];  // g: gradient of the implicit surface in the unit frame
      bool hit = false;
      if (textured) {
        float t0, t1;
        hit = reliefBox(ol, dl, &t0, &t1) && t0 < t_best[i] &&
              hitRelief(a, ol, dl, std::max(t0, 0.02f), std::min(t1, t_best[i]), &t, q, g);
      } else {
        hit = castEllipsoid(a, ol, dl, C, &t, q);
        g[0] = q[0], g[1] = q[1], g[2] = q[2];
      }
      if (!(hit && t > 0.02f && t < t_best[i])) continue;
      const float qs[3] = {g[0] / s[0], g[1] / s[1], g[2] / s[2]};
      float nrm[3];
      rotate(a.R_w_a, qs, nrm);
      const float inv = 1.f / std::sqrt(dot3(nrm, nrm));
      for (int k = 0; k < 3; ++k) normal_[3 * i + k] = nrm[k] * inv;
      if (textured) {
        float tex[6];
        reliefAt(a, q[0], q[1], tex);
        for (int k = 0; k < 3; ++k) albedo_[3 * i + k] = tex[k];
      } else {
        animalAlbedo(a, q, &albedo_[3 * i]);
      }
      t_best[i] = t;
      ids[i] = a.id;
    }
  }
}

// The procedural animal: the ellipsoid, the urchin's spiny fringe, the starfish's arms.
bool Raycaster::castEllipsoid(const AnimalInView& a, const float ol[3], const float dl[3], float C, float* t_out,
                              float q[3]) const {
  const float A = dot3(dl, dl), dlol = dot3(dl, ol), B = 2.f * dlol;
  const float disc = B * B - 4.f * A * C;
  bool hit = disc > 0.f;
  float t = (-B - std::sqrt(std::max(disc, 0.f))) / (2.f * A);
  for (int k = 0; k < 3; ++k) q[k] = ol[k] + t * dl[k];  // on the unit sphere
  if (a.cls == 1 && !hit) {
    // spiny fringe: rays passing within 1.55 radii hit a spine where a spiky mask allows
    const float tc = -dlol / A;
    const float qc[3] = {ol[0] + tc * dl[0], ol[1] + tc * dl[1], ol[2] + tc * dl[2]};
    const float rmin = std::sqrt(dot3(qc, qc));
    if (rmin < 1.55f) {
      const float inv = 1.f / std::max(rmin, 1e-6f);
      const float dirn[3] = {qc[0] * inv, qc[1] * inv, qc[2] * inv};
      if (textureNoise(1, dirn, 0.07f) > 0.1f + 1.5f * (rmin - 1.f)) {
        t = tc;
        q[0] = dirn[0], q[1] = dirn[1], q[2] = dirn[2];
        hit = true;
      }
    }
  }
  if (a.cls == 3 && hit) {  // five arms cut out of a flat ellipsoid
    const float phi = std::atan2(q[1], q[0]);
    const float rr = std::sqrt(q[0] * q[0] + q[1] * q[1]);
    const float arm = 0.28f + 0.72f * std::pow(std::fabs(std::cos(2.5f * phi)), 2.5f);
    hit = rr < arm && q[2] > -0.2f;
  }
  *t_out = t;
  return hit;
}

namespace {

// One row of shading after the gathers, branch-free over kLanes<V> pixels at a time:
// irradiance E = ambient hemisphere + lamps (spot, Lambert, inverse square, attenuation on the
// lamp-to-surface leg), then M7 with the lamps' backscatter.
struct LightRow {
  const float *hemi, *tt, *rx, *ry, *rz, *ncx, *ncy, *ncz, *lit, *dist;
  const float* alb[3];
  const float* J0[3];
  const float* S[3];
  float* out;  // radiance at this row's first pixel, planes n_px apart
  long n_px;
  int W, W4;
  bool lamps;
  bool clear_water;  // true radiance: no attenuation along the line of sight, no veil, no backscatter
  float inv_half_angle;
  const LightsParams* lights;
  const WaterParams* water;
  const FrameState* frame;
};

template <class V>
HVIO_SIM_INLINE void lightRowT(const LightRow& a) {
  constexpr int N = fm::kLanes<V>;
  const LightsParams& lights = *a.lights;
  const WaterParams& wp = *a.water;
  const FrameState& f = *a.frame;
  V amb[3], beta[3];
  for (int k = 0; k < 3; ++k) {
    amb[k] = fm::splat<V>(f.ambient_on * wp.ambient_rgb[k]);
    beta[k] = fm::splat<V>(wp.beta_per_m[k]);
  }
  const float k_lamp = f.lamps_on * lights.intensity;
  for (int c = 0; c < a.W4; c += N) {
    const V h = fm::load<V>(a.hemi + c);
    V E[3] = {amb[0] * h, amb[1] * h, amb[2] * h};
    if (a.lamps) {
      const V t = fm::load<V>(a.tt + c);
      const V Xx = t * fm::load<V>(a.rx + c), Xy = t * fm::load<V>(a.ry + c), Xz = t * fm::load<V>(a.rz + c);
      const V nx = fm::load<V>(a.ncx + c), ny = fm::load<V>(a.ncy + c), nz = fm::load<V>(a.ncz + c);
      for (const LampParams& lp : lights.lamps) {
        V Lx = Xx - lp.p_c[0], Ly = Xy - lp.p_c[1], Lz = Xz - lp.p_c[2];
        const V r_l = fm::vmax(fm::vsqrt(Lx * Lx + Ly * Ly + Lz * Lz), fm::splat<V>(0.03f));
        const V inv = 1.f / r_l;
        Lx *= inv, Ly *= inv, Lz *= inv;
        const V lam = fm::vmax(-(Lx * nx + Ly * ny + Lz * nz), fm::splat<V>(0.f));
        const V ang = fm::acos(fm::vclamp(Lx * lp.axis_c[0] + Ly * lp.axis_c[1] + Lz * lp.axis_c[2], -1.f, 1.f)) *
                      a.inv_half_angle;
        const V e = k_lamp * fm::exp(-ang * ang) * lam * inv * inv;
        for (int k = 0; k < 3; ++k) E[k] += e * lights.colour_rgb[k] * fm::exp(-beta[k] * r_l);
      }
    }
    // M7: I = J exp(-beta d) + B (1 - exp(-beta d)); the veil is ambient light scattered, so it
    // dims with the ambient light
    const V l = fm::load<V>(a.lit + c), d = fm::load<V>(a.dist + c);
    for (int k = 0; k < 3; ++k) {
      const V J = l * fm::load<V>(a.alb[k] + c) * E[k] + fm::load<V>(a.J0[k] + c);
      V I = J;
      if (!a.clear_water) {
        const V T = fm::exp(-beta[k] * d);
        I = J * T + (wp.veil_rgb[k] * f.ambient_on) * (1.f - T) + f.lamps_on * fm::load<V>(a.S[k] + c);
      }
      float* o = a.out + k * a.n_px + c;
      if (c + N <= a.W) {
        fm::store(o, I);
      } else {
        for (int q = 0; c + q < a.W; ++q) o[q] = I[q];
      }
    }
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
// 8 lanes where the CPU has AVX2 (checked at run time; the build itself stays generic). No FMA:
// ISO C++ mode does not contract, so both paths give the same bits.
__attribute__((target("avx2"))) void lightRowAvx2(const LightRow& a) { lightRowT<fm::V8>(a); }
#endif

void lightRow(const LightRow& a) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (fm::cpuHasAvx2()) return lightRowAvx2(a);
#endif
  lightRowT<fm::V4>(a);
}

}  // namespace

void Raycaster::shade(const CameraRays& cam, const LightsParams& lights, const BackscatterTable& bs,
                      const FrameState& f, const float* tbuf, const std::int32_t* ids, float* radiance) {
  const int W = cam.width, H = cam.height, n_px = W * H;
  const FloorScene& fl = floor_;
  const WaterParams& wp = water_;
  const bool lamps = f.lamps_on > 0.f && lights.intensity > 0.f;
  const float inv_half_angle = 1.f / lights.cone_half_angle_rad;
  const float inv_log_span = 1.f / std::log(bs.d_max_m / bs.d_min_m);
  const float wall_span_x = fl.wall.cols * fl.wall_texel_m, wall_span_y = fl.wall.rows * fl.wall_texel_m;
  // one image row at a time, structure of arrays: a scalar pass gathers what each pixel sees
  // (albedo, normal, backscatter), a branch-free pass does the lamps and the water (vectorised)
  const int W4 = (W + 7) / 8 * 8;  // rows padded to whole vectors (padding lanes stay zero)
  row_.assign(static_cast<size_t>(kRowFields) * W4, 0.f);
  float* const R0 = row_.data();
  float *tt = R0, *dist = R0 + W4, *rx = R0 + 2 * W4, *ry = R0 + 3 * W4, *rz = R0 + 4 * W4;
  float *ncx = R0 + 5 * W4, *ncy = R0 + 6 * W4, *ncz = R0 + 7 * W4, *lit = R0 + 8 * W4, *hemi = R0 + 9 * W4;
  float* alb[3] = {R0 + 10 * W4, R0 + 11 * W4, R0 + 12 * W4};
  float* J0[3] = {R0 + 13 * W4, R0 + 14 * W4, R0 + 15 * W4};
  float* S[3] = {R0 + 16 * W4, R0 + 17 * W4, R0 + 18 * W4};
  const int bs_row = bs.cols * bs.n_d * 3;
  bs_row_.resize(bs_row);
  for (int r = 0; r < H; ++r) {
    if (lamps) {  // the backscatter table interpolated to this image row: bilinear -> linear per pixel
      const float iy = borderCoord((r + 0.5f) * bs.rows / H - 0.5f, bs.rows);
      const int by0 = static_cast<int>(iy), by1 = std::min(by0 + 1, bs.rows - 1);
      const float bwy = iy - by0;
      const float* t0 = bs.data + static_cast<long>(by0) * bs_row;
      const float* t1 = bs.data + static_cast<long>(by1) * bs_row;
      for (int q = 0; q < bs_row; ++q) bs_row_[q] = (1.f - bwy) * t0[q] + bwy * t1[q];
    }
    for (int c = 0; c < W; ++c) {
      const int i = r * W + c;
      const float t = tbuf[i];
      const bool hit = std::isfinite(t);
      const float* ray = cam.rays_c + 3 * i;
      const float rl = cam.ray_len[i];
      const float dst = t * rl;  // inf = open water
      const std::uint8_t kind = kind_[i];
      float d[3];
      rotate(f.R_w_c, ray, d);
      tt[c] = hit ? t : 0.f;
      dist[c] = dst;
      rx[c] = ray[0], ry[c] = ray[1], rz[c] = ray[2];
      lit[c] = 0.f;
      hemi[c] = 0.f;
      ncx[c] = 0.f, ncy[c] = 0.f, ncz[c] = 1.f;
      for (int k = 0; k < 3; ++k) alb[k][c] = 0.f, J0[k][c] = 0.f;
      if (hit && kind == kSurface) {
        // the water surface seen from below: Snell's window bright, total reflection outside
        const float cos_up = std::clamp(d[2] / rl, 0.f, 1.f);
        const float sky = cos_up > kSnellCos ? 2.f : 0.25f;
        for (int k = 0; k < 3; ++k) J0[k][c] = sky * wp.ambient_rgb[k] * f.ambient_on;
      } else if (hit) {
        const float* n = &normal_[3 * i];
        float a[3];
        if (ids[i] >= 0) {
          a[0] = albedo_[3 * i], a[1] = albedo_[3 * i + 1], a[2] = albedo_[3 * i + 2];
        } else if (kind == kWall) {
          const float u = wall_uv_[2 * i] - std::floor(wall_uv_[2 * i] / wall_span_x) * wall_span_x;
          const float v = wall_uv_[2 * i + 1] - std::floor(wall_uv_[2 * i + 1] / wall_span_y) * wall_span_y;
          bilinear<3>(fl.wall, borderCoord(u / wall_span_x * fl.wall.cols - 0.5f, fl.wall.cols),
                      borderCoord(v / wall_span_y * fl.wall.rows - 0.5f, fl.wall.rows), a);
        } else {
          // floor albedo: mip levels 0 and 2 blended by the pixel's footprint on the surface
          const float x = f.o_w[0] + t * d[0], y = f.o_w[1] + t * d[1];
          const float cos_inc = std::max(std::fabs(dot3(d, n) / rl), 0.2f);
          const float texels = dst / cam.fx / cos_inc / fl.texel_m;  // texels per pixel
          const float w = texels <= 1.f ? 0.f : std::clamp(fm::log2(texels) / 2.f, 0.f, 1.f);
          float a0[3] = {0, 0, 0}, a2[3] = {0, 0, 0};
          if (w < 1.f) sampleReflect<3>(fl.albedo0, fl.size_x_m, fl.size_y_m, x, y, a0);
          if (w > 0.f) sampleReflect<3>(fl.albedo2, fl.size_x_m, fl.size_y_m, x, y, a2);
          for (int k = 0; k < 3; ++k) a[k] = a0[k] * (1.f - w) + a2[k] * w;
        }
        for (int k = 0; k < 3; ++k) alb[k][c] = a[k];
        lit[c] = 1.f;
        hemi[c] = std::max(0.5f + 0.5f * n[2], 0.05f);  // ambient hemisphere: brighter facing up
        float nc[3];
        rotateT(f.R_w_c, n, nc);
        ncx[c] = nc[0], ncy[c] = nc[1], ncz[c] = nc[2];
      }
      // the lamps' backscatter along this line of sight, trilinear in (row, col, log distance)
      if (lamps) {
        const float dc = std::clamp(dst, bs.d_min_m, bs.d_max_m);
        const float iz = std::clamp(fm::log(dc / bs.d_min_m) * inv_log_span * bs.n_d - 0.5f, 0.f, bs.n_d - 1.f);
        const float ix = borderCoord((c + 0.5f) * bs.cols / W - 0.5f, bs.cols);
        const int x0 = static_cast<int>(ix), z0 = static_cast<int>(iz);
        const float wx = ix - x0, wz = iz - z0;
        const int x1 = std::min(x0 + 1, bs.cols - 1), z1 = std::min(z0 + 1, bs.n_d - 1);
        const float* c0 = bs_row_.data() + x0 * bs.n_d * 3;
        const float* c1 = bs_row_.data() + x1 * bs.n_d * 3;
        for (int k = 0; k < 3; ++k)
          S[k][c] = (1.f - wx) * ((1.f - wz) * c0[z0 * 3 + k] + wz * c0[z1 * 3 + k]) +
                    wx * ((1.f - wz) * c1[z0 * 3 + k] + wz * c1[z1 * 3 + k]);
      }
    }
    const LightRow lr{hemi,
                      tt,
                      rx,
                      ry,
                      rz,
                      ncx,
                      ncy,
                      ncz,
                      lit,
                      dist,
                      {alb[0], alb[1], alb[2]},
                      {J0[0], J0[1], J0[2]},
                      {S[0], S[1], S[2]},
                      radiance + static_cast<long>(r) * W,
                      n_px,
                      W,
                      W4,
                      lamps,
                      f.clear_water,
                      inv_half_angle,
                      &lights,
                      &wp,
                      &f};
    lightRow(lr);
  }
}

void Raycaster::render(const CameraRays& cam, const LightsParams& lights, const BackscatterTable& bs,
                       const FrameState& frame, const std::vector<AnimalInView>& animals, RenderTargets out) {
  const std::size_t n_px = static_cast<std::size_t>(cam.width) * cam.height;
  normal_.resize(3 * n_px);
  albedo_.resize(3 * n_px);
  kind_.resize(n_px);
  wall_uv_.resize(2 * n_px);
  std::fill(out.instance, out.instance + n_px, -1);
  castGeometry(cam, frame, out.depth_m);
  for (const AnimalInView& a : animals) castAnimal(cam, frame, a, out.depth_m, out.instance);
  shade(cam, lights, bs, frame, out.depth_m, out.instance, out.radiance);
}

}  // namespace hvio::sim
