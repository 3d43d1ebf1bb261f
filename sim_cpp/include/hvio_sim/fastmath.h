// Float exp / log / acos with Cephes' polynomials (within ~2 ulp of libm), as scalars and as
// 4-lane vectors (GCC/Clang vector extensions: SSE2 on x86-64, NEON on aarch64). The shading
// loop needs ~15 of them per pixel; a libm call per value (scalar, not inlinable) was most of
// its time. The vector forms are explicit because the auto-vectoriser gives up on the clamps
// (it specialises the constant ends into branches).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace hvio::sim::fm {

typedef float V4 __attribute__((vector_size(16)));
typedef std::int32_t I4 __attribute__((vector_size(16)));

inline V4 splat(float x) { return V4{x, x, x, x}; }
inline V4 load4(const float* p) {
  V4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store4(float* p, V4 v) { std::memcpy(p, &v, sizeof v); }
inline V4 vmax(V4 a, V4 b) { return a > b ? a : b; }
inline V4 vmin(V4 a, V4 b) { return a < b ? a : b; }
inline V4 vclamp(V4 x, float lo, float hi) { return vmin(vmax(x, splat(lo)), splat(hi)); }
inline V4 vsqrt(V4 x) {
  V4 r;
  for (int k = 0; k < 4; ++k) r[k] = std::sqrt(x[k]);  // one sqrtps
  return r;
}

/// e^x per lane; below -87.3 gives ~1e-38 (exp(-inf) too), above 88.7 saturates.
inline V4 exp(V4 x) {
  x = vclamp(x, -87.3f, 88.7f);
  const V4 z = x * 1.44269504089f + 0.5f;
  I4 n = __builtin_convertvector(z, I4);  // trunc
  const V4 fn0 = __builtin_convertvector(n, V4);
  n += (fn0 > z);  // floor: -1 where truncation went up
  const V4 fn = __builtin_convertvector(n, V4);
  const V4 r = x - fn * 0.693359375f - fn * -2.12194440e-4f;
  V4 p = splat(1.9875691500E-4f);
  p = p * r + 1.3981999507E-3f;
  p = p * r + 8.3334519073E-3f;
  p = p * r + 4.1665795894E-2f;
  p = p * r + 1.6666665459E-1f;
  p = p * r + 5.0000001201E-1f;
  p = p * r * r + r + 1.0f;
  return p * reinterpret_cast<V4>((n + 127) << 23);
}

/// acos x per lane, x in [-1, 1].
inline V4 acos(V4 x) {
  const V4 a = vmax(x, -x);
  const I4 big = a > 0.5f;
  const V4 zb = 0.5f * (1.0f - a);
  const V4 z = big ? zb : a * a;
  const V4 s = big ? vsqrt(zb) : a;
  V4 p = splat(4.2163199048E-2f);
  p = p * z + 2.4181311049E-2f;
  p = p * z + 4.5470025998E-2f;
  p = p * z + 7.4953002686E-2f;
  p = p * z + 1.6666752422E-1f;
  p = p * z * s + s;  // asin(s)
  const V4 small_r = 1.57079632679f - (x < 0.f ? -p : p);
  const V4 big_r = x > 0.f ? 2.f * p : 3.14159265359f - 2.f * p;
  return big ? big_r : small_r;
}

/// ln x for finite x > 0 (scalar).
inline float log(float x) {
  std::int32_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  std::int32_t e = ((bits >> 23) & 0xff) - 126;
  const std::int32_t mbits = (bits & 0x007fffff) | 0x3f000000;
  float m;
  std::memcpy(&m, &mbits, sizeof m);  // [0.5, 1)
  if (m < 0.707106781186547524f) {
    e -= 1;
    m = m + m - 1.0f;
  } else {
    m = m - 1.0f;
  }
  const float z = m * m;
  float y = 7.0376836292E-2f;
  y = y * m - 1.1514610310E-1f;
  y = y * m + 1.1676998740E-1f;
  y = y * m - 1.2420140846E-1f;
  y = y * m + 1.4249322787E-1f;
  y = y * m - 1.6668057665E-1f;
  y = y * m + 2.0000714765E-1f;
  y = y * m - 2.4999993993E-1f;
  y = y * m + 3.3333331174E-1f;
  y = y * m * z;
  const float fe = static_cast<float>(e);
  y += fe * -2.12194440e-4f;
  y += -0.5f * z;
  return m + y + fe * 0.693359375f;
}

inline float log2(float x) { return fm::log(x) * 1.44269504088896341f; }

}  // namespace hvio::sim::fm
