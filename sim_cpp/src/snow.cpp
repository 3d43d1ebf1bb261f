#include "hvio_sim/snow.h"

#include <algorithm>
#include <cmath>

namespace hvio::sim {
namespace {

// Separable Gaussian (zero padding) of a planar [C, h, w] image, in place.
void gaussianBlur(std::vector<float>& img, int C, int h, int w, float sigma) {
  const int half = static_cast<int>(std::ceil(3 * sigma));
  std::vector<float> g(2 * half + 1);
  float sum = 0.f;
  for (int k = -half; k <= half; ++k) sum += g[k + half] = std::exp(-float(k * k) / (2 * sigma * sigma));
  for (float& v : g) v /= sum;
  std::vector<float> tmp(img.size());
  for (int c = 0; c < C; ++c) {
    const float* src = img.data() + static_cast<long>(c) * h * w;
    float* dst = tmp.data() + static_cast<long>(c) * h * w;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        float s = 0.f;
        for (int k = -half; k <= half; ++k)
          if (x + k >= 0 && x + k < w) s += g[k + half] * src[y * w + x + k];
        dst[y * w + x] = s;
      }
    float* back = img.data() + static_cast<long>(c) * h * w;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        float s = 0.f;
        for (int k = -half; k <= half; ++k)
          if (y + k >= 0 && y + k < h) s += g[k + half] * dst[(y + k) * w + x];
        back[y * w + x] = s;
      }
  }
}

// Source index and weights of torch's bilinear upsampling by `scale` (align_corners=False).
inline void upsampleIndex(int dst, int in_size, float scale, int& i0, int& i1, float& l1) {
  float src = (dst + 0.5f) / scale - 0.5f;
  if (src < 0.f) src = 0.f;
  i0 = static_cast<int>(src);
  i1 = i0 + (i0 < in_size - 1 ? 1 : 0);
  l1 = src - i0;
}

}  // namespace

int addMarineSnow(const SnowParticles& p, const CameraIntrinsics& cam, const double T_w_c[16], const SnowLight& light,
                  const float* depth_m, float* out) {
  const int W = cam.width, H = cam.height;
  const long n_px = static_cast<long>(W) * H;
  constexpr int kPool = 4;  // defocused layer at quarter resolution
  const int w4 = (W + kPool - 1) / kPool, h4 = (H + kPool - 1) / kPool;
  std::vector<float> soft;
  const double cell = p.cell_m;
  const double pw[3] = {T_w_c[3], T_w_c[7], T_w_c[11]};
  double base[3];
  for (int k = 0; k < 3; ++k) base[k] = std::floor(pw[k] / cell) * cell;
  const int n_lamps = static_cast<int>(light.lamps.size() / 6);
  int drawn = 0;
  for (int oi = -1; oi <= 1; ++oi)
    for (int oj = -1; oj <= 1; ++oj)
      for (int ok = -1; ok <= 1; ++ok) {
        const double off[3] = {base[0] + oi * cell, base[1] + oj * cell, base[2] + ok * cell};
        for (int j = 0; j < p.n; ++j) {
          double rel[3];
          for (int k = 0; k < 3; ++k) rel[k] = p.p_cell[3 * j + k] + off[k] - pw[k];
          if (!(std::sqrt(rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2]) < cell)) continue;
          double pc[3];  // camera frame: R^T (p - t)
          for (int k = 0; k < 3; ++k) pc[k] = T_w_c[k] * rel[0] + T_w_c[4 + k] * rel[1] + T_w_c[8 + k] * rel[2];
          const double z = pc[2];
          if (!(z > 0.12)) continue;
          double u, v;
          distortToPixel<double>(cam, pc[0] / z, pc[1] / z, u, v);
          const double uf = std::floor(u), vf = std::floor(v);
          if (!(uf >= 0 && uf < W && vf >= 0 && vf < H)) continue;
          const int ui = static_cast<int>(uf), vi = static_cast<int>(vf);
          if (!(z < depth_m[static_cast<long>(vi) * W + ui])) continue;  // behind the scene
          const double r = std::sqrt(pc[0] * pc[0] + pc[1] * pc[1] + z * z);
          double E[3];
          for (int k = 0; k < 3; ++k) E[k] = light.ambient_on * 0.6 * light.ambient_rgb[k];
          for (int l = 0; l < n_lamps; ++l) {
            const double* lp = &light.lamps[6 * l];
            const double L[3] = {pc[0] - lp[0], pc[1] - lp[1], pc[2] - lp[2]};
            const double rl = std::sqrt(L[0] * L[0] + L[1] * L[1] + L[2] * L[2]);
            const double cosang = std::clamp((L[0] * lp[3] + L[1] * lp[4] + L[2] * lp[5]) / rl, -1.0, 1.0);
            const double a = std::acos(cosang) / light.cone_half_angle_rad;
            const double sp = std::exp(-a * a);
            for (int k = 0; k < 3; ++k)
              E[k] += light.lamps_on * light.intensity * (sp / (rl * rl)) * std::exp(-light.beta_per_m[k] * rl);
          }
          // radiance scales with the particle's solid angle over the pixel's
          const double s_px = p.size_m[j] * cam.fx / z, px_area = s_px * s_px;
          double energy[3];
          for (int k = 0; k < 3; ++k)
            energy[k] = E[k] * p.brightness[j] * 0.6 * std::min(px_area, 1.0) * std::exp(-light.beta_per_m[k] * r) *
                        std::max(px_area, 1.0);
          // bilinear splat; pixel centres at integer coordinates (as in project())
          const double fu = u - ui, fv = v - vi;
          const double wts[4] = {(1 - fu) * (1 - fv), fu * (1 - fv), (1 - fu) * fv, fu * fv};
          const int dus[4] = {0, 1, 0, 1}, dvs[4] = {0, 0, 1, 1};
          const bool defocused = z < 0.5;
          if (defocused && soft.empty()) soft.assign(3 * static_cast<size_t>(w4) * h4, 0.f);
          for (int q = 0; q < 4; ++q) {
            const int uu = std::min(ui + dus[q], W - 1), vv = std::min(vi + dvs[q], H - 1);
            for (int k = 0; k < 3; ++k) {
              const float e = static_cast<float>(energy[k] * wts[q]);
              if (defocused) {  // pooled: the 4x4 block's mean
                const int bx = uu / kPool, by = vv / kPool;
                const int cnt =
                    (std::min(W, (bx + 1) * kPool) - bx * kPool) * (std::min(H, (by + 1) * kPool) - by * kPool);
                soft[(static_cast<long>(k) * h4 + by) * w4 + bx] += e / cnt;
              } else {
                out[k * n_px + static_cast<long>(vv) * W + uu] += e;
              }
            }
          }
          ++drawn;
        }
      }
  if (!soft.empty()) {
    // defocus near the lens: blur at quarter resolution, upsample bilinearly (energy kept)
    gaussianBlur(soft, 3, h4, w4, 0.75f);
    for (int y = 0; y < H; ++y) {
      int y0, y1;
      float ly;
      upsampleIndex(y, h4, float(kPool), y0, y1, ly);
      for (int x = 0; x < W; ++x) {
        int x0, x1;
        float lx;
        upsampleIndex(x, w4, float(kPool), x0, x1, lx);
        for (int k = 0; k < 3; ++k) {
          const float* s = soft.data() + static_cast<long>(k) * h4 * w4;
          const float v = (1.f - ly) * ((1.f - lx) * s[y0 * w4 + x0] + lx * s[y0 * w4 + x1]) +
                          ly * ((1.f - lx) * s[y1 * w4 + x0] + lx * s[y1 * w4 + x1]);
          out[k * n_px + static_cast<long>(y) * W + x] += v;
        }
      }
    }
  }
  return drawn;
}

}  // namespace hvio::sim
