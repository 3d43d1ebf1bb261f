// 3D Gaussian splatting on the CPU (method.md M9): project each Gaussian, bin into 16x16 tiles,
// sort by depth, alpha-composite front to back; and the hand-written backward pass for means,
// log-scales, quaternions (wxyz, normalised inside), opacity logits and colours.
//
// Per pixel p and Gaussian i (in depth order), with d = mean2d - p:
//   alpha_i = min(0.99, sigmoid(o_i) exp(-0.5 d^T Q_i d)),  Q_i = (J W Sigma_i W^T J^T + 0.3 I)^-1
//   C(p) = sum_i c_i alpha_i T_i + T_final bg,  T_i = prod_{j<i} (1 - alpha_j)
// Gaussians with alpha < 1/255 are skipped; a pixel stops once T would fall below 1e-4; a
// Gaussian touches only the tiles of its 3-sigma radius (the same rules as the 3DGS paper's
// CUDA rasteriser, so the Python twin hybrid_vio/splat/torch_ref.py can mirror them exactly).
// Double precision throughout: the parity tests compare with torch float64 at 1e-5 / 1e-4.
#pragma once

#include <cstdint>
#include <vector>

namespace hvio::splat {

constexpr int kTile = 16;
constexpr double kNearZ = 0.01;  // m: Gaussians closer than this to the camera are culled
constexpr double kAlphaMin = 1.0 / 255.0;
constexpr double kAlphaMax = 0.99;
constexpr double kTMin = 1e-4;
constexpr double kDilation = 0.3;  // px^2 added to the 2D covariance (anti-aliasing low-pass)

/// A pinhole camera: world -> camera p_c = R_cw p_w + t_cw; pixels u = fx x/z + cx.
struct Camera {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double R_cw[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major
  double t_cw[3] = {0, 0, 0};
};

/// Parameters of N Gaussians, each a row: means [N,3] m, log_scales [N,3], quats [N,4] wxyz
/// (any norm > 0), opacity_logits [N], colours [N,3] (linear RGB).
struct Gaussians {
  const double* means = nullptr;
  const double* log_scales = nullptr;
  const double* quats = nullptr;
  const double* opacity_logits = nullptr;
  const double* colours = nullptr;
  int n = 0;
};

/// Gradients of the same layout (written, not accumulated), and dL/d(pixel mean) [N,2] (what
/// the densification heuristic of the 3DGS paper accumulates).
struct GaussianGrads {
  std::vector<double> means, log_scales, quats, opacity_logits, colours, mean2d;
  void resize(int n);
};

/// What the forward pass keeps for the backward pass.
struct RenderState {
  // per Gaussian (after projection); radius 0 = culled
  std::vector<double> mean2d, conic, opacity, depth;  // [N,2], [N,3] (a, b, c), [N], [N]
  std::vector<int> radius;                            // px
  // per tile: [begin, end) into sorted_ids
  std::vector<int> tile_begin, tile_end, sorted_ids;
  // per pixel: the final transmittance and how many of the tile's Gaussians were walked
  std::vector<double> final_T;
  std::vector<int> n_walked;
  int tiles_x = 0, tiles_y = 0;
};

struct RenderOptions {
  double background[3] = {0, 0, 0};
  int threads = 0;  // 0: hardware concurrency
};

/// Renders image [H, W, 3] (row-major, linear) into `image`; fills `state`.
void render(const Gaussians& g, const Camera& cam, const RenderOptions& opt, std::vector<double>& image,
            RenderState& state);

/// Given dL/dimage [H, W, 3], writes dL/d(parameters) into `grads`.
void renderBackward(const Gaussians& g, const Camera& cam, const RenderOptions& opt, const RenderState& state,
                    const double* dL_dimage, GaussianGrads& grads);

}  // namespace hvio::splat
