#include "hvio_sim/sensor.h"

#include "hvio_sim/fastmath.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace hvio::sim {
namespace {

// The image motion of pixel (x, y) (its point at the rendered depth seen from the camera at the
// end of the exposure); the pixel's own projection at mid-exposure is (x, y) itself (the rays
// are the exact inverse of the projection).
inline void flowAt(const CameraIntrinsics& cam, const ExposureMotion& m, int x, int y, float& fu, float& fv) {
  const long i = static_cast<long>(y) * cam.width + x;
  const float* r = m.rays_c + 3 * i;
  const float d = std::isfinite(m.depth_m[i]) ? m.depth_m[i] : 20.f;  // open water: far
  const float X[3] = {r[0] * d, r[1] * d, r[2] * d};
  const float* R = m.R_end_mid;
  const float Y[3] = {R[0] * X[0] + R[1] * X[1] + R[2] * X[2] + m.t_end_mid[0],
                      R[3] * X[0] + R[4] * X[1] + R[5] * X[2] + m.t_end_mid[1],
                      R[6] * X[0] + R[7] * X[1] + R[8] * X[2] + m.t_end_mid[2]};
  float u1, v1;
  const float z1 = std::max(Y[2], 0.01f);
  distortToPixel<float>(cam, Y[0] / z1, Y[1] / z1, u1, v1);
  fu = u1 - static_cast<float>(x);
  fv = v1 - static_cast<float>(y);
}

// Four pixels of a row at once (pinhole or radtan; the equidistant model goes pixel by pixel).
inline void flowAt4(const CameraIntrinsics& cam, const ExposureMotion& m, int x, int y, fm::V4& fu, fm::V4& fv) {
  using fm::V4;
  const long i = static_cast<long>(y) * cam.width + x;
  V4 rx, ry, rz, d;
  for (int q = 0; q < 4; ++q) {
    const float* r = m.rays_c + 3 * (i + q);
    rx[q] = r[0], ry[q] = r[1], rz[q] = r[2];
    d[q] = std::isfinite(m.depth_m[i + q]) ? m.depth_m[i + q] : 20.f;
  }
  const V4 X0 = rx * d, X1 = ry * d, X2 = rz * d;
  const float* R = m.R_end_mid;
  const V4 Y0 = R[0] * X0 + R[1] * X1 + R[2] * X2 + m.t_end_mid[0];
  const V4 Y1 = R[3] * X0 + R[4] * X1 + R[5] * X2 + m.t_end_mid[1];
  const V4 Y2 = fm::vmax(R[6] * X0 + R[7] * X1 + R[8] * X2 + m.t_end_mid[2], fm::splat(0.01f));
  const V4 xn = Y0 / Y2, yn = Y1 / Y2;
  V4 xd = xn, yd = yn;
  if (cam.model == Distortion::kRadtan) {
    const float k1 = float(cam.k[0]), k2 = float(cam.k[1]), p1 = float(cam.k[2]), p2 = float(cam.k[3]);
    const V4 r2 = xn * xn + yn * yn;
    const V4 radial = 1.f + k1 * r2 + k2 * r2 * r2;
    xd = xn * radial + 2.f * p1 * xn * yn + p2 * (r2 + 2.f * xn * xn);
    yd = yn * radial + p1 * (r2 + 2.f * yn * yn) + 2.f * p2 * xn * yn;
  }
  const V4 px = fm::V4{float(x), float(x + 1), float(x + 2), float(x + 3)};
  fu = float(cam.fx) * xd + float(cam.cx) - px;
  fv = float(cam.fy) * yd + float(cam.cy) - float(y);
}

// thresholds[q] = ((q - 0.5) / 255)^gamma: the 8-bit level of x is the number of thresholds
// q = 1..255 at or below x (= floor(x^(1/gamma) * 255 + 0.5)); a table over x gives the level
// at the start of x's bin, fine enough that the walk up from it is almost always 0 or 1 step.
struct GammaTable {
  std::array<float, 257> thr;
  static constexpr int kBins = 16384;
  std::vector<std::uint8_t> start = std::vector<std::uint8_t>(kBins);
  explicit GammaTable(float g) {
    thr[0] = -1.f;
    for (int q = 1; q <= 255; ++q) thr[q] = static_cast<float>(std::pow((q - 0.5) / 255.0, double(g)));
    thr[256] = 2.f;
    int q = 0;
    for (int b = 0; b < kBins; ++b) {
      const float x = static_cast<float>(b) / kBins;
      while (q < 255 && thr[q + 1] <= x) ++q;
      start[b] = static_cast<std::uint8_t>(q);
    }
  }
  std::uint8_t level(float x) const {  // x in [0, 1]
    int q = start[std::min(static_cast<int>(x * kBins), kBins - 1)];
    while (thr[q + 1] <= x) ++q;
    return static_cast<std::uint8_t>(q);
  }
};

struct BlurArgs {
  const float* img;  // [3, H, W]
  const float *flow_u, *flow_v;
  const float* tap_s;  // per tap, the fraction of the end-of-exposure flow (-1 .. 1)
  int taps, W, H;
  float* out;
};

// One pixel: the taps in time order (the sum of the torch version, tap by tap).
inline void blurPixel(const BlurArgs& a, int x, int y) {
  const long n_px = static_cast<long>(a.W) * a.H, i = static_cast<long>(y) * a.W + x;
  const float* c[3] = {a.img, a.img + n_px, a.img + 2 * n_px};
  float sum[3] = {0.f, 0.f, 0.f};
  for (int tap = 0; tap < a.taps; ++tap) {
    const float s = a.tap_s[tap];
    if (s == 0.f) {  // mid-exposure: the image itself
      for (int k = 0; k < 3; ++k) sum[k] += c[k][i];
      continue;
    }
    const float ix = std::clamp(x - s * a.flow_u[i], 0.f, a.W - 1.f);  // border padding
    const float iy = std::clamp(y - s * a.flow_v[i], 0.f, a.H - 1.f);
    const int x0 = static_cast<int>(ix), y0 = static_cast<int>(iy);
    const int x1 = std::min(x0 + 1, a.W - 1), y1 = std::min(y0 + 1, a.H - 1);
    const float wx = ix - x0, wy = iy - y0;
    const float w00 = (1.f - wx) * (1.f - wy), w01 = wx * (1.f - wy), w10 = (1.f - wx) * wy, w11 = wx * wy;
    const long i00 = static_cast<long>(y0) * a.W + x0, i01 = static_cast<long>(y0) * a.W + x1;
    const long i10 = static_cast<long>(y1) * a.W + x0, i11 = static_cast<long>(y1) * a.W + x1;
    for (int k = 0; k < 3; ++k) sum[k] += w00 * c[k][i00] + w01 * c[k][i01] + w10 * c[k][i10] + w11 * c[k][i11];
  }
  for (int k = 0; k < 3; ++k) a.out[k * n_px + i] = sum[k] / static_cast<float>(a.taps);
}

// kLanes<V> pixels of a row at once: the same operations lane by lane (same bits as blurPixel),
// the texel reads gathered lane by lane.
template <class V>
HVIO_SIM_INLINE void blurTapsT(const BlurArgs& a) {
  typedef typename fm::IntOf<V>::type I;
  constexpr int N = fm::kLanes<V>;
  const long n_px = static_cast<long>(a.W) * a.H;
  const float* c[3] = {a.img, a.img + n_px, a.img + 2 * n_px};
  V lane;
  for (int q = 0; q < N; ++q) lane[q] = static_cast<float>(q);
  const I one = I{} + 1, w_max = I{} + (a.W - 1), h_max = I{} + (a.H - 1);
  for (int y = 0; y < a.H; ++y) {
    int x = 0;
    for (; x + N <= a.W; x += N) {
      const long i = static_cast<long>(y) * a.W + x;
      const V fu = fm::load<V>(a.flow_u + i), fv = fm::load<V>(a.flow_v + i);
      const V px = lane + static_cast<float>(x), py = fm::splat<V>(static_cast<float>(y));
      V sum[3] = {V{}, V{}, V{}};
      for (int tap = 0; tap < a.taps; ++tap) {
        const float s = a.tap_s[tap];
        if (s == 0.f) {
          for (int k = 0; k < 3; ++k) sum[k] += fm::load<V>(c[k] + i);
          continue;
        }
        const V ix = fm::vclamp(px - s * fu, 0.f, a.W - 1.f), iy = fm::vclamp(py - s * fv, 0.f, a.H - 1.f);
        const I x0 = __builtin_convertvector(ix, I), y0 = __builtin_convertvector(iy, I);
        const I x1 = (x0 + one < w_max) ? x0 + one : w_max, y1 = (y0 + one < h_max) ? y0 + one : h_max;
        const V wx = ix - __builtin_convertvector(x0, V), wy = iy - __builtin_convertvector(y0, V);
        const V w00 = (1.f - wx) * (1.f - wy), w01 = wx * (1.f - wy), w10 = (1.f - wx) * wy, w11 = wx * wy;
        const I i00 = y0 * a.W + x0, i01 = y0 * a.W + x1, i10 = y1 * a.W + x0, i11 = y1 * a.W + x1;
        for (int k = 0; k < 3; ++k) {
          V v00, v01, v10, v11;
          for (int q = 0; q < N; ++q) {
            v00[q] = c[k][i00[q]], v01[q] = c[k][i01[q]], v10[q] = c[k][i10[q]], v11[q] = c[k][i11[q]];
          }
          sum[k] += w00 * v00 + w01 * v01 + w10 * v10 + w11 * v11;
        }
      }
      for (int k = 0; k < 3; ++k) fm::store(a.out + k * n_px + i, sum[k] / static_cast<float>(a.taps));
    }
    for (; x < a.W; ++x) blurPixel(a, x, y);
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2"))) void blurTapsAvx2(const BlurArgs& a) { blurTapsT<fm::V8>(a); }
#endif

void blurTaps(const BlurArgs& a) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (fm::cpuHasAvx2()) return blurTapsAvx2(a);
#endif
  blurTapsT<fm::V4>(a);
}

}  // namespace

bool motionBlur(const CameraIntrinsics& cam, const ExposureMotion& m, int taps, const float* img, float* out) {
  const int W = cam.width, H = cam.height;
  const long n_px = static_cast<long>(W) * H;
  // the image motion is smooth except at depth edges: a sparse check (every 4th pixel) skips
  // the dense work on the many frames that move less than a third of a pixel
  float sparse_max = 0.f;
  for (int y = 0; y < H; y += 4)
    for (int x = 0; x < W; x += 4) {
      float fu, fv;
      flowAt(cam, m, x, y, fu, fv);
      sparse_max = std::max({sparse_max, std::fabs(fu), std::fabs(fv)});
    }
  if (!(sparse_max >= 0.25f)) return false;
  std::vector<float> flow_u(n_px), flow_v(n_px);
  const bool vec = cam.model != Distortion::kEquidistant;
  float dense_max = 0.f;
  for (int y = 0; y < H; ++y) {
    int x = 0;
    if (vec) {
      fm::V4 vmax4 = fm::splat(0.f);
      for (; x + 4 <= W; x += 4) {
        fm::V4 fu, fv;
        flowAt4(cam, m, x, y, fu, fv);
        fm::store4(&flow_u[static_cast<long>(y) * W + x], fu);
        fm::store4(&flow_v[static_cast<long>(y) * W + x], fv);
        vmax4 = fm::vmax(vmax4, fm::vmax(fm::vmax(fu, -fu), fm::vmax(fv, -fv)));
      }
      for (int q = 0; q < 4; ++q) dense_max = std::max(dense_max, vmax4[q]);
    }
    for (; x < W; ++x) {
      const long i = static_cast<long>(y) * W + x;
      flowAt(cam, m, x, y, flow_u[i], flow_v[i]);
      dense_max = std::max({dense_max, std::fabs(flow_u[i]), std::fabs(flow_v[i])});
    }
  }
  if (!(dense_max >= 0.35f)) return false;  // sub-pixel motion: no visible blur
  // per pixel, the taps in time order (the sum of the torch version, tap by tap, in one pass)
  std::vector<float> tap_s(taps);
  for (int tap = 0; tap < taps; ++tap) {
    // the pixel u at time tau sees what the mid-exposure image shows at u - flow(u, tau), flow
    // linear in time from -flow_end (start) to +flow_end (end)
    const float a = taps > 1 ? static_cast<float>(tap) / (taps - 1) : 0.f;
    tap_s[tap] = 2.f * a - 1.f;
  }
  const BlurArgs args{img, flow_u.data(), flow_v.data(), tap_s.data(), taps, W, H, out};
  blurTaps(args);
  return true;
}

void expose(const SensorParams& p, int width, int height, const float* radiance, const float* vignette,
            const float* noise, std::uint8_t* out) {
  using fm::V4;
  const GammaTable table(p.gamma);  // ~0.1 ms to build: per call, no shared state
  const long n_px = static_cast<long>(width) * height;
  const float read2 = p.read_noise * p.read_noise;
  const int C = p.colour ? 3 : 1;
  // shot (Poisson, variance ~ signal) and read noise are independent Gaussians: one draw of
  // their summed variance; then clip to the sensor's range
  auto signal = [&](V4 x, V4 nz) {
    x = fm::vmax(x, fm::splat(0.f));
    return fm::vclamp(x + fm::vsqrt(p.shot_noise * x + read2) * nz, 0.f, 1.f);
  };
  constexpr long kBlock = 4;
  long i = 0;
  for (; i + kBlock <= n_px; i += kBlock) {
    const V4 g = fm::load4(vignette + i) * p.gain;
    const V4 r = fm::load4(radiance + i) * g, gr = fm::load4(radiance + n_px + i) * g,
             b = fm::load4(radiance + 2 * n_px + i) * g;
    if (C == 3) {  // BGR for OpenCV
      const V4 sb = signal(b, fm::load4(noise + 2 * n_px + i)), sg = signal(gr, fm::load4(noise + n_px + i)),
               sr = signal(r, fm::load4(noise + i));
      for (int q = 0; q < 4; ++q) {
        out[3 * (i + q)] = table.level(sb[q]);
        out[3 * (i + q) + 1] = table.level(sg[q]);
        out[3 * (i + q) + 2] = table.level(sr[q]);
      }
    } else {  // mono sensor: luminance-weighted
      const V4 sy = signal(0.30f * r + 0.59f * gr + 0.11f * b, fm::load4(noise + i));
      for (int q = 0; q < 4; ++q) out[i + q] = table.level(sy[q]);
    }
  }
  for (; i < n_px; ++i) {  // the tail, pixel by pixel
    const float g = vignette[i] * p.gain;
    const float r = radiance[i] * g, gr = radiance[n_px + i] * g, b = radiance[2 * n_px + i] * g;
    auto one = [&](float x, float nz) {
      x = std::max(x, 0.f);
      return table.level(std::clamp(x + std::sqrt(p.shot_noise * x + read2) * nz, 0.f, 1.f));
    };
    if (C == 3) {
      out[3 * i] = one(b, noise[2 * n_px + i]);
      out[3 * i + 1] = one(gr, noise[n_px + i]);
      out[3 * i + 2] = one(r, noise[i]);
    } else {
      out[i] = one(0.30f * r + 0.59f * gr + 0.11f * b, noise[i]);
    }
  }
}

}  // namespace hvio::sim
