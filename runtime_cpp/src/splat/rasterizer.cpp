// CPU 3D Gaussian splatting, forward and backward (see hvio/splat/rasterizer.h for the maths).
#include "hvio/splat/rasterizer.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <thread>

#include "hvio/core/errors.h"

namespace hvio::splat {
namespace {

int threadCount(int requested) {
  if (requested > 0) return requested;
  const unsigned hc = std::thread::hardware_concurrency();
  return hc == 0 ? 1 : static_cast<int>(hc);
}

// Runs body(thread_index, item) for items [0, n) on `threads` threads (items handed out one by
// one: tiles differ a lot in cost).
void parallelFor(int n, int threads, const std::function<void(int, int)>& body) {
  threads = std::max(1, std::min(threads, n));
  std::atomic<int> next{0};
  auto work = [&](int t) {
    for (int i = next++; i < n; i = next++) body(t, i);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (auto& th : pool) th.join();
}

// Rotation (row-major) of the unit quaternion (w, x, y, z).
void quatToRot(const double q[4], double R[9]) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  R[0] = 1 - 2 * (y * y + z * z), R[1] = 2 * (x * y - w * z), R[2] = 2 * (x * z + w * y);
  R[3] = 2 * (x * y + w * z), R[4] = 1 - 2 * (x * x + z * z), R[5] = 2 * (y * z - w * x);
  R[6] = 2 * (x * z - w * y), R[7] = 2 * (y * z + w * x), R[8] = 1 - 2 * (x * x + y * y);
}

// dL/dq (unit quaternion) from dL/dR.
void rotGradToQuat(const double q[4], const double dR[9], double dq[4]) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  dq[0] = 2 * (-z * dR[1] + y * dR[2] + z * dR[3] - x * dR[5] - y * dR[6] + x * dR[7]);
  dq[1] = 2 * (y * dR[1] + z * dR[2] + y * dR[3] - w * dR[5] + z * dR[6] + w * dR[7]) - 4 * x * (dR[4] + dR[8]);
  dq[2] = 2 * (x * dR[1] + w * dR[2] + x * dR[3] + z * dR[5] - w * dR[6] + z * dR[7]) - 4 * y * (dR[0] + dR[8]);
  dq[3] = 2 * (-w * dR[1] + x * dR[2] + w * dR[3] + y * dR[5] + x * dR[6] + y * dR[7]) - 4 * z * (dR[0] + dR[4]);
}

struct Projected {
  double p_c[3];
  double qn[4], qnorm;
  double Rq[9], s[3], Sigma[9], T[6];
};

// Camera-frame point, covariance and its image Jacobian of Gaussian i; false if behind the
// near plane.
bool project(const Gaussians& g, const Camera& cam, int i, Projected& pr) {
  const double* mu = g.means + 3 * i;
  for (int r = 0; r < 3; ++r)
    pr.p_c[r] = cam.R_cw[3 * r] * mu[0] + cam.R_cw[3 * r + 1] * mu[1] + cam.R_cw[3 * r + 2] * mu[2] + cam.t_cw[r];
  const double x = pr.p_c[0], y = pr.p_c[1], z = pr.p_c[2];
  if (!(z > kNearZ)) return false;
  const double* q = g.quats + 4 * i;
  pr.qnorm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(pr.qnorm > 0)) throw InputError("splat: Gaussian " + std::to_string(i) + " has a zero quaternion");
  for (int k = 0; k < 4; ++k) pr.qn[k] = q[k] / pr.qnorm;
  quatToRot(pr.qn, pr.Rq);
  for (int k = 0; k < 3; ++k) pr.s[k] = std::exp(g.log_scales[3 * i + k]);
  double M[9];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) M[3 * r + c] = pr.Rq[3 * r + c] * pr.s[c];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      pr.Sigma[3 * r + c] = M[3 * r] * M[3 * c] + M[3 * r + 1] * M[3 * c + 1] + M[3 * r + 2] * M[3 * c + 2];
  const double J[6] = {cam.fx / z, 0, -cam.fx * x / (z * z), 0, cam.fy / z, -cam.fy * y / (z * z)};
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c)
      pr.T[3 * r + c] = J[3 * r] * cam.R_cw[c] + J[3 * r + 1] * cam.R_cw[3 + c] + J[3 * r + 2] * cam.R_cw[6 + c];
  return true;
}

// Sigma2 = T Sigma T^T + dilation (2x2, stored A, B, C).
void cov2d(const Projected& pr, double& A, double& B, double& C) {
  double TS[6];
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c)
      TS[3 * r + c] = pr.T[3 * r] * pr.Sigma[c] + pr.T[3 * r + 1] * pr.Sigma[3 + c] + pr.T[3 * r + 2] * pr.Sigma[6 + c];
  A = TS[0] * pr.T[0] + TS[1] * pr.T[1] + TS[2] * pr.T[2] + kDilation;
  B = TS[0] * pr.T[3] + TS[1] * pr.T[4] + TS[2] * pr.T[5];
  C = TS[3] * pr.T[3] + TS[4] * pr.T[4] + TS[5] * pr.T[5] + kDilation;
}

void preprocess(const Gaussians& g, const Camera& cam, int threads, RenderState& st) {
  const int n = g.n;
  st.mean2d.assign(2 * n, 0.0), st.conic.assign(3 * n, 0.0), st.opacity.assign(n, 0.0), st.depth.assign(n, 0.0);
  st.radius.assign(n, 0);
  parallelFor(n, threads, [&](int, int i) {
    Projected pr;
    if (!project(g, cam, i, pr)) return;
    double A, B, C;
    cov2d(pr, A, B, C);
    const double det = A * C - B * B;
    if (!(det > 0)) return;
    const double mid = 0.5 * (A + C);
    const double lambda1 = mid + std::sqrt(std::max(0.1, mid * mid - det));
    const int r = static_cast<int>(std::ceil(3.0 * std::sqrt(lambda1)));
    const double z = pr.p_c[2];
    const double mx = cam.fx * pr.p_c[0] / z + cam.cx, my = cam.fy * pr.p_c[1] / z + cam.cy;
    const int x0 = std::min(st.tiles_x, std::max(0, static_cast<int>((mx - r) / kTile)));
    const int x1 = std::min(st.tiles_x, std::max(0, static_cast<int>((mx + r + kTile - 1) / kTile)));
    const int y0 = std::min(st.tiles_y, std::max(0, static_cast<int>((my - r) / kTile)));
    const int y1 = std::min(st.tiles_y, std::max(0, static_cast<int>((my + r + kTile - 1) / kTile)));
    if (x1 <= x0 || y1 <= y0) return;
    st.radius[i] = r;
    st.mean2d[2 * i] = mx, st.mean2d[2 * i + 1] = my;
    st.conic[3 * i] = C / det, st.conic[3 * i + 1] = -B / det, st.conic[3 * i + 2] = A / det;
    st.opacity[i] = 1.0 / (1.0 + std::exp(-g.opacity_logits[i]));
    st.depth[i] = z;
  });
}

// The tile rectangle of Gaussian i (same arithmetic as preprocess).
void tileRect(const RenderState& st, int i, int& x0, int& x1, int& y0, int& y1) {
  const double mx = st.mean2d[2 * i], my = st.mean2d[2 * i + 1];
  const int r = st.radius[i];
  x0 = std::min(st.tiles_x, std::max(0, static_cast<int>((mx - r) / kTile)));
  x1 = std::min(st.tiles_x, std::max(0, static_cast<int>((mx + r + kTile - 1) / kTile)));
  y0 = std::min(st.tiles_y, std::max(0, static_cast<int>((my - r) / kTile)));
  y1 = std::min(st.tiles_y, std::max(0, static_cast<int>((my + r + kTile - 1) / kTile)));
}

// Per tile, its Gaussians nearest first (ties by index).
void binAndSort(int n, RenderState& st) {
  struct Key {
    int tile;
    double depth;
    int id;
  };
  std::vector<Key> keys;
  for (int i = 0; i < n; ++i) {
    if (st.radius[i] == 0) continue;
    int x0, x1, y0, y1;
    tileRect(st, i, x0, x1, y0, y1);
    for (int ty = y0; ty < y1; ++ty)
      for (int tx = x0; tx < x1; ++tx) keys.push_back({ty * st.tiles_x + tx, st.depth[i], i});
  }
  std::sort(keys.begin(), keys.end(), [](const Key& a, const Key& b) {
    if (a.tile != b.tile) return a.tile < b.tile;
    if (a.depth != b.depth) return a.depth < b.depth;
    return a.id < b.id;
  });
  const int n_tiles = st.tiles_x * st.tiles_y;
  st.tile_begin.assign(n_tiles, 0), st.tile_end.assign(n_tiles, 0);
  st.sorted_ids.resize(keys.size());
  for (size_t k = 0; k < keys.size(); ++k) {
    st.sorted_ids[k] = keys[k].id;
    if (k == 0 || keys[k - 1].tile != keys[k].tile) st.tile_begin[keys[k].tile] = static_cast<int>(k);
    st.tile_end[keys[k].tile] = static_cast<int>(k + 1);
  }
}

// alpha of Gaussian id at pixel (px, py); 0 where skipped. Also returns d and G.
inline double alphaAt(const RenderState& st, int id, double px, double py, double& dx, double& dy, double& G) {
  dx = st.mean2d[2 * id] - px, dy = st.mean2d[2 * id + 1] - py;
  const double a = st.conic[3 * id], b = st.conic[3 * id + 1], c = st.conic[3 * id + 2];
  const double power = -0.5 * (a * dx * dx + c * dy * dy) - b * dx * dy;
  if (power > 0) return 0.0;
  G = std::exp(power);
  const double alpha = std::min(kAlphaMax, st.opacity[id] * G);
  return alpha < kAlphaMin ? 0.0 : alpha;
}

void checkInputs(const Gaussians& g, const Camera& cam) {
  if (cam.width <= 0 || cam.height <= 0 || !(cam.fx > 0) || !(cam.fy > 0))
    throw InputError("splat: camera " + std::to_string(cam.width) + "x" + std::to_string(cam.height) + " fx " +
                     std::to_string(cam.fx) + " fy " + std::to_string(cam.fy) + ": size and focal lengths must be > 0");
  if (g.n < 0) throw InputError("splat: negative Gaussian count");
}

}  // namespace

void GaussianGrads::resize(int n) {
  means.assign(3 * n, 0.0), log_scales.assign(3 * n, 0.0), quats.assign(4 * n, 0.0);
  opacity_logits.assign(n, 0.0), colours.assign(3 * n, 0.0), mean2d.assign(2 * n, 0.0);
}

void render(const Gaussians& g, const Camera& cam, const RenderOptions& opt, std::vector<double>& image,
            RenderState& st) {
  checkInputs(g, cam);
  const int threads = threadCount(opt.threads);
  st.tiles_x = (cam.width + kTile - 1) / kTile, st.tiles_y = (cam.height + kTile - 1) / kTile;
  preprocess(g, cam, threads, st);
  binAndSort(g.n, st);
  const int W = cam.width, H = cam.height;
  image.assign(3 * W * H, 0.0);
  st.final_T.assign(W * H, 1.0), st.n_walked.assign(W * H, 0);
  parallelFor(st.tiles_x * st.tiles_y, threads, [&](int, int tile) {
    const int tx = tile % st.tiles_x, ty = tile / st.tiles_x;
    for (int py = ty * kTile; py < std::min(H, (ty + 1) * kTile); ++py)
      for (int px = tx * kTile; px < std::min(W, (tx + 1) * kTile); ++px) {
        double T = 1.0, col[3] = {0, 0, 0}, dx, dy, G;
        int last = 0;
        for (int k = st.tile_begin[tile]; k < st.tile_end[tile]; ++k) {
          const int id = st.sorted_ids[k];
          const double alpha = alphaAt(st, id, px, py, dx, dy, G);
          if (alpha == 0.0) continue;
          const double test_T = T * (1 - alpha);
          if (test_T < kTMin) break;
          for (int ch = 0; ch < 3; ++ch) col[ch] += g.colours[3 * id + ch] * alpha * T;
          T = test_T;
          last = k - st.tile_begin[tile] + 1;
        }
        const int p = py * W + px;
        for (int ch = 0; ch < 3; ++ch) image[3 * p + ch] = col[ch] + T * opt.background[ch];
        st.final_T[p] = T, st.n_walked[p] = last;
      }
  });
}

namespace {

// Per-thread sums of the image-space gradients of each Gaussian.
struct ScreenGrads {
  std::vector<double> mean2d, conic, opacity, colour;
  explicit ScreenGrads(int n) : mean2d(2 * n, 0.0), conic(3 * n, 0.0), opacity(n, 0.0), colour(3 * n, 0.0) {}
  void add(const ScreenGrads& o) {
    for (size_t k = 0; k < mean2d.size(); ++k) mean2d[k] += o.mean2d[k];
    for (size_t k = 0; k < conic.size(); ++k) conic[k] += o.conic[k];
    for (size_t k = 0; k < opacity.size(); ++k) opacity[k] += o.opacity[k];
    for (size_t k = 0; k < colour.size(); ++k) colour[k] += o.colour[k];
  }
};

// Back to front over the Gaussians the forward pass composited at pixel (px, py).
void pixelBackward(const Gaussians& g, const RenderState& st, const RenderOptions& opt, int tile, int px, int py, int W,
                   const double* dL_dimage, ScreenGrads& sg) {
  const int p = py * W + px;
  const double* dC = dL_dimage + 3 * p;
  double T = st.final_T[p];
  double accum[3] = {opt.background[0], opt.background[1], opt.background[2]};  // what lies behind
  for (int k = st.tile_begin[tile] + st.n_walked[p] - 1; k >= st.tile_begin[tile]; --k) {
    const int id = st.sorted_ids[k];
    double dx, dy, G;
    const double alpha = alphaAt(st, id, px, py, dx, dy, G);
    if (alpha == 0.0) continue;
    T /= (1 - alpha);
    const double* c = g.colours + 3 * id;
    double dL_dalpha = 0;
    for (int ch = 0; ch < 3; ++ch) {
      sg.colour[3 * id + ch] += alpha * T * dC[ch];
      dL_dalpha += (c[ch] - accum[ch]) * T * dC[ch];
      accum[ch] = alpha * c[ch] + (1 - alpha) * accum[ch];
    }
    if (st.opacity[id] * G >= kAlphaMax) continue;  // clamped: alpha does not move
    sg.opacity[id] += G * dL_dalpha;
    const double dL_dpower = st.opacity[id] * G * dL_dalpha;
    const double a = st.conic[3 * id], b = st.conic[3 * id + 1], cc = st.conic[3 * id + 2];
    sg.mean2d[2 * id] += -dL_dpower * (a * dx + b * dy);
    sg.mean2d[2 * id + 1] += -dL_dpower * (b * dx + cc * dy);
    sg.conic[3 * id] += -0.5 * dL_dpower * dx * dx;
    sg.conic[3 * id + 1] += -dL_dpower * dx * dy;
    sg.conic[3 * id + 2] += -0.5 * dL_dpower * dy * dy;
  }
}

// Screen-space gradients of Gaussian i -> its parameters (chain through conic, 2D/3D
// covariance, projection, scale/rotation, normalised quaternion).
void gaussianBackward(const Gaussians& g, const Camera& cam, const RenderState& st, const ScreenGrads& sg, int i,
                      GaussianGrads& out) {
  for (int ch = 0; ch < 3; ++ch) out.colours[3 * i + ch] = sg.colour[3 * i + ch];
  out.mean2d[2 * i] = sg.mean2d[2 * i], out.mean2d[2 * i + 1] = sg.mean2d[2 * i + 1];
  if (st.radius[i] == 0) return;
  const double op = st.opacity[i];
  out.opacity_logits[i] = sg.opacity[i] * op * (1 - op);
  Projected pr;
  project(g, cam, i, pr);
  const double a = st.conic[3 * i], b = st.conic[3 * i + 1], c = st.conic[3 * i + 2];
  // dL/dQ (Q symmetric, b used twice) -> dL/dSigma2 = -Q G Q
  const double Ga = sg.conic[3 * i], Gb = 0.5 * sg.conic[3 * i + 1], Gc = sg.conic[3 * i + 2];
  const double QG00 = a * Ga + b * Gb, QG01 = a * Gb + b * Gc, QG10 = b * Ga + c * Gb, QG11 = b * Gb + c * Gc;
  const double dS2[4] = {-(QG00 * a + QG01 * b), -(QG00 * b + QG01 * c), -(QG10 * a + QG11 * b),
                         -(QG10 * b + QG11 * c)};
  // dL/dSigma3 = T^T dS2 T ; dL/dT = 2 dS2 T Sigma3
  double dS3[9], dT[6], S2T[6];
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 3; ++k) S2T[3 * r + k] = dS2[2 * r] * pr.T[k] + dS2[2 * r + 1] * pr.T[3 + k];
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) dS3[3 * r + k] = pr.T[r] * S2T[k] + pr.T[3 + r] * S2T[3 + k];
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 3; ++k)
      dT[3 * r + k] =
          2 * (S2T[3 * r] * pr.Sigma[k] + S2T[3 * r + 1] * pr.Sigma[3 + k] + S2T[3 * r + 2] * pr.Sigma[6 + k]);
  // dL/dJ = dT R_cw^T
  double dJ[6];
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 3; ++k)
      dJ[3 * r + k] =
          dT[3 * r] * cam.R_cw[3 * k] + dT[3 * r + 1] * cam.R_cw[3 * k + 1] + dT[3 * r + 2] * cam.R_cw[3 * k + 2];
  const double x = pr.p_c[0], y = pr.p_c[1], z = pr.p_c[2], z2 = z * z, z3 = z2 * z;
  const double fx = cam.fx, fy = cam.fy, dmx = sg.mean2d[2 * i], dmy = sg.mean2d[2 * i + 1];
  double dp[3];
  dp[0] = dJ[2] * (-fx / z2) + dmx * fx / z;
  dp[1] = dJ[5] * (-fy / z2) + dmy * fy / z;
  dp[2] = -dJ[0] * fx / z2 + dJ[2] * 2 * fx * x / z3 - dJ[4] * fy / z2 + dJ[5] * 2 * fy * y / z3 - dmx * fx * x / z2 -
          dmy * fy * y / z2;
  for (int k = 0; k < 3; ++k)
    out.means[3 * i + k] = cam.R_cw[k] * dp[0] + cam.R_cw[3 + k] * dp[1] + cam.R_cw[6 + k] * dp[2];
  // Sigma3 = M M^T, M = Rq diag(s): dM = 2 dS3 M
  double M[9], dM[9], dRq[9];
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) M[3 * r + k] = pr.Rq[3 * r + k] * pr.s[k];
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      dM[3 * r + k] = 2 * (dS3[3 * r] * M[k] + dS3[3 * r + 1] * M[3 + k] + dS3[3 * r + 2] * M[6 + k]);
  for (int k = 0; k < 3; ++k) {
    const double ds = dM[k] * pr.Rq[k] + dM[3 + k] * pr.Rq[3 + k] + dM[6 + k] * pr.Rq[6 + k];
    out.log_scales[3 * i + k] = ds * pr.s[k];
  }
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) dRq[3 * r + k] = dM[3 * r + k] * pr.s[k];
  double dqn[4];
  rotGradToQuat(pr.qn, dRq, dqn);
  const double dot = dqn[0] * pr.qn[0] + dqn[1] * pr.qn[1] + dqn[2] * pr.qn[2] + dqn[3] * pr.qn[3];
  for (int k = 0; k < 4; ++k) out.quats[4 * i + k] = (dqn[k] - pr.qn[k] * dot) / pr.qnorm;
}

}  // namespace

void renderBackward(const Gaussians& g, const Camera& cam, const RenderOptions& opt, const RenderState& st,
                    const double* dL_dimage, GaussianGrads& grads) {
  checkInputs(g, cam);
  if (static_cast<int>(st.radius.size()) != g.n || st.final_T.size() != size_t(cam.width) * cam.height)
    throw InputError("splat: backward called with a render state of another scene or camera");
  const int threads = threadCount(opt.threads);
  const int n_tiles = st.tiles_x * st.tiles_y;
  const int used = std::max(1, std::min(threads, n_tiles));
  std::vector<ScreenGrads> per_thread(used, ScreenGrads(g.n));
  const int W = cam.width, H = cam.height;
  parallelFor(n_tiles, used, [&](int t, int tile) {
    const int tx = tile % st.tiles_x, ty = tile / st.tiles_x;
    for (int py = ty * kTile; py < std::min(H, (ty + 1) * kTile); ++py)
      for (int px = tx * kTile; px < std::min(W, (tx + 1) * kTile); ++px)
        pixelBackward(g, st, opt, tile, px, py, W, dL_dimage, per_thread[t]);
  });
  for (int t = 1; t < used; ++t) per_thread[0].add(per_thread[t]);
  grads.resize(g.n);
  parallelFor(g.n, threads, [&](int, int i) { gaussianBackward(g, cam, st, per_thread[0], i, grads); });
}

}  // namespace hvio::splat
