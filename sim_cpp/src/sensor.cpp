#include "hvio_sim/sensor.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace hvio::sim {
namespace {

inline void flowAt(const CameraIntrinsics& cam, const ExposureMotion& m, long i, float& fu, float& fv) {
  const float* r = m.rays_c + 3 * i;
  const float d = std::isfinite(m.depth_m[i]) ? m.depth_m[i] : 20.f;  // open water: far
  const float X[3] = {r[0] * d, r[1] * d, r[2] * d};
  const float* R = m.R_end_mid;
  const float Y[3] = {R[0] * X[0] + R[1] * X[1] + R[2] * X[2] + m.t_end_mid[0],
                      R[3] * X[0] + R[4] * X[1] + R[5] * X[2] + m.t_end_mid[1],
                      R[6] * X[0] + R[7] * X[1] + R[8] * X[2] + m.t_end_mid[2]};
  float u0, v0, u1, v1;
  const float z0 = std::max(X[2], 0.01f), z1 = std::max(Y[2], 0.01f);
  distortToPixel<float>(cam, X[0] / z0, X[1] / z0, u0, v0);
  distortToPixel<float>(cam, Y[0] / z1, Y[1] / z1, u1, v1);
  fu = u1 - u0;
  fv = v1 - v0;
}

// thresholds[q] = ((q - 0.5) / 255)^gamma: the 8-bit level of x is the number of thresholds
// q = 1..255 at or below x (= floor(x^(1/gamma) * 255 + 0.5)); a coarse table gives the start.
struct GammaTable {
  std::array<float, 257> thr;
  static constexpr int kBins = 4096;
  std::array<std::uint8_t, kBins> start;
  void build(float g) {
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
      flowAt(cam, m, static_cast<long>(y) * W + x, fu, fv);
      sparse_max = std::max({sparse_max, std::fabs(fu), std::fabs(fv)});
    }
  if (!(sparse_max >= 0.25f)) return false;
  std::vector<float> flow(2 * n_px);
  float dense_max = 0.f;
  for (long i = 0; i < n_px; ++i) {
    flowAt(cam, m, i, flow[2 * i], flow[2 * i + 1]);
    dense_max = std::max({dense_max, std::fabs(flow[2 * i]), std::fabs(flow[2 * i + 1])});
  }
  if (!(dense_max >= 0.35f)) return false;  // sub-pixel motion: no visible blur
  std::vector<float> acc(3 * n_px, 0.f);
  for (int tap = 0; tap < taps; ++tap) {
    // the pixel u at time tau sees what the mid-exposure image shows at u - flow(u, tau),
    // flow linear in time from -flow_end (start) to +flow_end (end)
    const float a = taps > 1 ? static_cast<float>(tap) / (taps - 1) : 0.f;
    const float s = 2.f * a - 1.f;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const long i = static_cast<long>(y) * W + x;
        const float ix = std::clamp(x - s * flow[2 * i], 0.f, W - 1.f);  // border padding
        const float iy = std::clamp(y - s * flow[2 * i + 1], 0.f, H - 1.f);
        const int x0 = static_cast<int>(ix), y0 = static_cast<int>(iy);
        const int x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, H - 1);
        const float wx = ix - x0, wy = iy - y0;
        const float w00 = (1 - wx) * (1 - wy), w01 = wx * (1 - wy), w10 = (1 - wx) * wy, w11 = wx * wy;
        const long i00 = static_cast<long>(y0) * W + x0, i01 = static_cast<long>(y0) * W + x1;
        const long i10 = static_cast<long>(y1) * W + x0, i11 = static_cast<long>(y1) * W + x1;
        for (int k = 0; k < 3; ++k) {
          const float* c = img + k * n_px;
          acc[k * n_px + i] += w00 * c[i00] + w01 * c[i01] + w10 * c[i10] + w11 * c[i11];
        }
      }
  }
  for (long i = 0; i < 3 * n_px; ++i) out[i] = acc[i] / static_cast<float>(taps);
  return true;
}

void expose(const SensorParams& p, int width, int height, const float* radiance, const float* vignette,
            const float* noise, std::uint8_t* out) {
  GammaTable table;  // ~10 us to build: per call, no shared state
  table.build(p.gamma);
  const long n_px = static_cast<long>(width) * height;
  const float read2 = p.read_noise * p.read_noise;
  auto level = [&](float x, float nz) {
    x = std::max(x, 0.f);
    // shot (Poisson, variance ~ signal) and read noise: one draw of their summed variance
    x = x + std::sqrt(p.shot_noise * x + read2) * nz;
    return table.level(std::clamp(x, 0.f, 1.f));
  };
  for (long i = 0; i < n_px; ++i) {
    const float g = vignette[i] * p.gain;
    const float r = radiance[i] * g, gr = radiance[n_px + i] * g, b = radiance[2 * n_px + i] * g;
    if (p.colour) {  // BGR for OpenCV
      out[3 * i] = level(b, noise[2 * n_px + i]);
      out[3 * i + 1] = level(gr, noise[n_px + i]);
      out[3 * i + 2] = level(r, noise[i]);
    } else {  // mono sensor: luminance-weighted
      out[i] = level(0.30f * r + 0.59f * gr + 0.11f * b, noise[i]);
    }
  }
}

}  // namespace hvio::sim
