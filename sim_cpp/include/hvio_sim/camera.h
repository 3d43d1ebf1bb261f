// Projection with the rig's distortion (none, radtan, equidistant): the same formulas as
// hybrid_vio/sim/camera.py (_distort) and the runtime's CameraModel.
#pragma once

#include <cmath>

namespace hvio::sim {

enum class Distortion { kNone = 0, kRadtan = 1, kEquidistant = 2 };

struct CameraIntrinsics {
  int width = 0, height = 0;
  double fx = 1, fy = 1, cx = 0, cy = 0;
  Distortion model = Distortion::kNone;
  double k[4] = {0, 0, 0, 0};  // radtan: k1 k2 p1 p2; equidistant: k1..k4
};

/// Normalised undistorted (x, y) -> pixel (u, v).
template <typename T>
inline void distortToPixel(const CameraIntrinsics& cam, T x, T y, T& u, T& v) {
  T xd = x, yd = y;
  if (cam.model == Distortion::kRadtan) {
    const T k1 = T(cam.k[0]), k2 = T(cam.k[1]), p1 = T(cam.k[2]), p2 = T(cam.k[3]);
    const T r2 = x * x + y * y;
    const T radial = T(1) + k1 * r2 + k2 * r2 * r2;
    xd = x * radial + T(2) * p1 * x * y + p2 * (r2 + T(2) * x * x);
    yd = y * radial + p1 * (r2 + T(2) * y * y) + T(2) * p2 * x * y;
  } else if (cam.model == Distortion::kEquidistant) {
    const T r = std::sqrt(x * x + y * y);
    if (r > T(1e-12)) {
      const T th = std::atan(r), th2 = th * th;
      const T thd = th * (T(1) + th2 * (T(cam.k[0]) + th2 * (T(cam.k[1]) + th2 * (T(cam.k[2]) + th2 * T(cam.k[3])))));
      const T s = thd / r;
      xd = x * s;
      yd = y * s;
    }
  }
  u = T(cam.fx) * xd + T(cam.cx);
  v = T(cam.fy) * yd + T(cam.cy);
}

}  // namespace hvio::sim
