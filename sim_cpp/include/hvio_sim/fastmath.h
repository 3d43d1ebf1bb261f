// Float exp / log / acos with Cephes' polynomials (within ~2 ulp of libm), as scalars and as
// 4- or 8-lane vectors (GCC/Clang vector extensions: SSE2 or AVX2 on x86-64, NEON on aarch64). The shading
// loop needs ~15 of them per pixel; a libm call per value (scalar, not inlinable) was most of
// its time. The vector forms are explicit because the auto-vectoriser gives up on the clamps
// (it specialises the constant ends into branches).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace hvio::sim::fm {

#define HVIO_SIM_INLINE inline __attribute__((always_inline))

typedef float V4 __attribute__((vector_size(16)));
typedef std::int32_t I4 __attribute__((vector_size(16)));
typedef float V8 __attribute__((vector_size(32)));  // AVX2 lanes, used only where the CPU has them
typedef std::int32_t I8 __attribute__((vector_size(32)));

template <class V>
struct IntOf;
template <>
struct IntOf<V4> {
  typedef I4 type;
};
template <>
struct IntOf<V8> {
  typedef I8 type;
};
template <class V>
constexpr int kLanes = sizeof(V) / sizeof(float);

template <class V = V4>
HVIO_SIM_INLINE V splat(float x) {
  return V{} + x;
}
template <class V = V4>
HVIO_SIM_INLINE V load(const float* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <class V>
HVIO_SIM_INLINE void store(float* p, V v) {
  std::memcpy(p, &v, sizeof v);
}
HVIO_SIM_INLINE V4 load4(const float* p) { return load<V4>(p); }
HVIO_SIM_INLINE void store4(float* p, V4 v) { store(p, v); }
template <class V>
HVIO_SIM_INLINE V vmax(V a, V b) {
  return a > b ? a : b;
}
template <class V>
HVIO_SIM_INLINE V vmin(V a, V b) {
  return a < b ? a : b;
}
template <class V>
HVIO_SIM_INLINE V vclamp(V x, float lo, float hi) {
  return vmin(vmax(x, splat<V>(lo)), splat<V>(hi));
}
template <class V>
HVIO_SIM_INLINE V vsqrt(V x) {
  V r;
  for (int k = 0; k < kLanes<V>; ++k) r[k] = std::sqrt(x[k]);  // one sqrtps
  return r;
}

/// e^x per lane; below -87.3 gives ~1e-38 (exp(-inf) too), above 88.7 saturates.
template <class V>
HVIO_SIM_INLINE V exp(V x) {
  typedef typename IntOf<V>::type I;
  x = vclamp(x, -87.3f, 88.7f);
  const V z = x * 1.44269504089f + 0.5f;
  I n = __builtin_convertvector(z, I);  // trunc
  const V fn0 = __builtin_convertvector(n, V);
  n += (fn0 > z);  // floor: -1 where truncation went up
  const V fn = __builtin_convertvector(n, V);
  const V r = x - fn * 0.693359375f - fn * -2.12194440e-4f;
  V p = splat<V>(1.9875691500E-4f);
  p = p * r + 1.3981999507E-3f;
  p = p * r + 8.3334519073E-3f;
  p = p * r + 4.1665795894E-2f;
  p = p * r + 1.6666665459E-1f;
  p = p * r + 5.0000001201E-1f;
  p = p * r * r + r + 1.0f;
  return p * reinterpret_cast<V>((n + 127) << 23);
}

/// acos x per lane, x in [-1, 1].
template <class V>
HVIO_SIM_INLINE V acos(V x) {
  typedef typename IntOf<V>::type I;
  const V a = vmax(x, -x);
  const I big = a > 0.5f;
  const V zb = 0.5f * (1.0f - a);
  const V z = big ? zb : a * a;
  const V s = big ? vsqrt(zb) : a;
  V p = splat<V>(4.2163199048E-2f);
  p = p * z + 2.4181311049E-2f;
  p = p * z + 4.5470025998E-2f;
  p = p * z + 7.4953002686E-2f;
  p = p * z + 1.6666752422E-1f;
  p = p * z * s + s;  // asin(s)
  const V small_r = 1.57079632679f - (x < 0.f ? -p : p);
  const V big_r = x > 0.f ? 2.f * p : 3.14159265359f - 2.f * p;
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

/// Whether this CPU runs the kernels' AVX2 paths (x86-64 GCC/Clang builds; checked once, at
/// run time, so one binary serves every x86-64 CPU).
inline bool cpuHasAvx2() {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  return avx2;
#else
  return false;
#endif
}

}  // namespace hvio::sim::fm
