// Bilinear lookups in interleaved [rows, cols, C] float maps with the semantics of torch's
// grid_sample (align_corners=False, reflection or border padding), so the simulator's maps
// keep the meaning they had when they were sampled in torch.
#pragma once

#include <algorithm>
#include <cmath>

namespace hvio::sim {

/// A row-major [rows, cols, channels] float map: texel (r, c) channel k at data[(r*cols+c)*channels+k].
struct MapView {
  const float* data = nullptr;
  int rows = 0;
  int cols = 0;
  int channels = 0;
  bool empty() const { return data == nullptr || rows == 0 || cols == 0; }
};

/// torch reflect_coordinates(x, -1, 2 size - 1) followed by clipping to [0, size - 1].
inline float reflectCoord(float x, int size) {
  const float hi = static_cast<float>(size - 1);
  if (x >= 0.f && x <= hi) return x;  // the common case: inside, nothing to reflect
  const float lo = -0.5f, span = static_cast<float>(size);
  const float in = std::fabs(x - lo);
  const float extra = std::fmod(in, span);
  const int flips = static_cast<int>(std::floor(in / span));
  const float r = (flips % 2 == 0) ? extra + lo : span - extra + lo;
  return std::clamp(r, 0.f, hi);
}

inline float borderCoord(float x, int size) { return std::clamp(x, 0.f, static_cast<float>(size - 1)); }

/// Bilinear sample at (already padded) pixel coordinates ix (column), iy (row) in
/// [0, cols-1] x [0, rows-1]; writes `C` channels to out.
template <int C>
inline void bilinear(const MapView& m, float ix, float iy, float* out) {
  const int x0 = static_cast<int>(ix), y0 = static_cast<int>(iy);  // ix, iy >= 0
  const float wx = ix - x0, wy = iy - y0;
  const int x1 = std::min(x0 + 1, m.cols - 1), y1 = std::min(y0 + 1, m.rows - 1);
  const float* p00 = m.data + (static_cast<long>(y0) * m.cols + x0) * C;
  const float* p01 = m.data + (static_cast<long>(y0) * m.cols + x1) * C;
  const float* p10 = m.data + (static_cast<long>(y1) * m.cols + x0) * C;
  const float* p11 = m.data + (static_cast<long>(y1) * m.cols + x1) * C;
  const float w00 = (1.f - wx) * (1.f - wy), w01 = wx * (1.f - wy), w10 = (1.f - wx) * wy, w11 = wx * wy;
  for (int k = 0; k < C; ++k) out[k] = w00 * p00[k] + w01 * p01[k] + w10 * p10[k] + w11 * p11[k];
}

/// A map covering [0, size_x] x [0, size_y] metres (col = x, row = y), sampled at world (x, y)
/// as grid_sample(..., padding_mode="reflection", align_corners=False) does.
template <int C>
inline void sampleReflect(const MapView& m, float size_x, float size_y, float x, float y, float* out) {
  const float ix = reflectCoord(x / size_x * m.cols - 0.5f, m.cols);
  const float iy = reflectCoord(y / size_y * m.rows - 0.5f, m.rows);
  bilinear<C>(m, ix, iy, out);
}

}  // namespace hvio::sim
