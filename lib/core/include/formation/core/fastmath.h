// The project's own float sin/cos/log/tanh: plain branch-free C++ that GCC vectorizes inside the
// environment's structure-of-arrays loops (libm calls are what keeps such loops scalar), and
// that gives the same bits on every machine of a build (glibc picks libm kernels by CPU at run
// time). Cephes-style range reduction and minimax polynomials; max error about 2 ulp on
// |x| <= 8192 for sincos, 1 ulp on log for normal positive inputs.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>

namespace formation::fastmath {

struct SinCos {
  float sin;
  float cos;
};

inline float sqrt(float x) { return std::sqrt(x); }  // IEEE correctly rounded: the same everywhere

// sin and cos of x (radians). Exact at 0; intended for |x| <= 8192.
inline SinCos sincos(float x) {
  constexpr float four_over_pi = 1.27323954473516F;
  // pi/4 split in three parts so that j * part is exact (Cody-Waite).
  constexpr float dp1 = 0.78515625F;
  constexpr float dp2 = 2.4187564849853515625e-4F;
  constexpr float dp3 = 3.77489497744594108e-8F;
  const float ax = std::fabs(x);
  // octant, rounded up to even so that the reduced argument lies in [-pi/4, pi/4]
  std::int32_t j = static_cast<std::int32_t>(ax * four_over_pi);
  j = (j + 1) & ~1;
  const float y = static_cast<float>(j);
  const float r = ((ax - y * dp1) - y * dp2) - y * dp3;
  const float z = r * r;
  const float sin_poly =
      ((-1.9515295891e-4F * z + 8.3321608736e-3F) * z - 1.6666654611e-1F) * z * r + r;
  const float cos_poly =
      ((2.443315711809948e-5F * z - 1.388731625493765e-3F) * z + 4.166664568298827e-2F) * z * z -
      0.5F * z + 1.0F;
  // quadrant q in 0..3 after the even rounding: j/2 mod 4
  const std::int32_t q = (j >> 1) & 3;
  const bool swap = (q & 1) != 0;
  float s = swap ? cos_poly : sin_poly;
  float c = swap ? sin_poly : cos_poly;
  // Signs as bit flips (exactly what negation does) rather than selects: sin is negative when
  // (q >= 2) != (x < 0), that is bit 2 of j xor x < 0; cos is negative when q is 1 or 2, that is
  // bit 1 of j xor bit 2 of j. Integer ops, so the loops that inline this spend fewer
  // compare-and-blend pairs (which share the multiplier pipes on the CPUs we have).
  const auto j_bits = static_cast<std::uint32_t>(j);
  const std::uint32_t x_negative = x < 0.0F ? 0x80000000U : 0U;
  const std::uint32_t sin_sign = ((j_bits << 29U) ^ x_negative) & 0x80000000U;
  const std::uint32_t cos_sign = ((j_bits << 30U) ^ (j_bits << 29U)) & 0x80000000U;
  s = std::bit_cast<float>(std::bit_cast<std::uint32_t>(s) ^ sin_sign);
  c = std::bit_cast<float>(std::bit_cast<std::uint32_t>(c) ^ cos_sign);
  return {s, c};
}

// Natural log for finite x > 0 (no special cases: callers pass values in (0, inf)).
inline float log(float x) {
  std::uint32_t bits = std::bit_cast<std::uint32_t>(x);
  std::int32_t e = static_cast<std::int32_t>((bits >> 23U) & 0xFFU) - 126;
  bits = (bits & 0x807FFFFFU) | 0x3F000000U;  // mantissa in [0.5, 1)
  float m = std::bit_cast<float>(bits);
  constexpr float sqrt_half = 0.707106781186547524F;
  if (m < sqrt_half) {
    e -= 1;
    m = m + m - 1.0F;
  } else {
    m = m - 1.0F;
  }
  const float z = m * m;
  float p = 7.0376836292e-2F;
  p = p * m - 1.1514610310e-1F;
  p = p * m + 1.1676998740e-1F;
  p = p * m - 1.2420140846e-1F;
  p = p * m + 1.4249322787e-1F;
  p = p * m - 1.6668057665e-1F;
  p = p * m + 2.0000714765e-1F;
  p = p * m - 2.4999993993e-1F;
  p = p * m + 3.3333331174e-1F;
  float y = p * m * z;
  const float fe = static_cast<float>(e);
  y += -2.12194440e-4F * fe;
  y += -0.5F * z;
  return (m + y) + 0.693359375F * fe;
}

// exp(x) for 0 <= x <= 19 (tanh's range below; no special cases): x = n ln 2 + r with ln 2 split
// in two parts (Cody-Waite, as log above), a degree-7 polynomial on |r| <= ln 2 / 2, 2^n from the
// exponent bits. About 1 ulp.
inline float exp_0_19(float x) {
  constexpr float log2e = 1.44269504088896341F;
  const auto n = static_cast<std::int32_t>(x * log2e + 0.5F);  // round to nearest: x >= 0
  const float fn = static_cast<float>(n);
  const float r = (x - fn * 0.693359375F) - fn * -2.12194440e-4F;
  float p = 1.9875691500e-4F;
  p = p * r + 1.3981999507e-3F;
  p = p * r + 8.3334519073e-3F;
  p = p * r + 4.1665795894e-2F;
  p = p * r + 1.6666665459e-1F;
  p = p * r + 5.0000001201e-1F;
  p = (p * (r * r) + r) + 1.0F;
  return p * std::bit_cast<float>(static_cast<std::uint32_t>(n + 127) << 23U);
}

// tanh(x), branch-free (GCC vectorizes loops over it): an odd polynomial for |x| < 0.625
// (Cephes' tanhf coefficients), 1 - 2 / (exp(2|x|) + 1) with the sign of x above (+-1 from
// |x| ~ 9.01 on, where that is the closest float; |x| is clamped to 9.5 so that exp stays
// finite). Within 2 ulp; tanh(-x) = -tanh(x); +-0 and NaN pass through. The networks' tanh
// layers use it, so every instruction set (and the robots) gets the same bits: libm's tanhf
// differs between CPUs.
inline float tanh(float x) {
  const float ax = std::fabs(x);
  const float z = x * x;
  float p = -5.70498872745e-3F;
  p = p * z + 2.06390887954e-2F;
  p = p * z - 5.37397155531e-2F;
  p = p * z + 1.33314422036e-1F;
  p = p * z - 3.33332819422e-1F;
  const float small = p * z * x + x;
  const float t = ax < 9.5F ? ax : 9.5F;  // NaN takes 9.5 here and is passed through below
  const float large = 1.0F - 2.0F / (exp_0_19(t + t) + 1.0F);
  const std::uint32_t sign = std::bit_cast<std::uint32_t>(x) & 0x80000000U;
  const float signed_large = std::bit_cast<float>(std::bit_cast<std::uint32_t>(large) | sign);
  const float r = ax < 0.625F ? small : signed_large;
  return x != x || x == 0.0F ? x : r;
}

// Wrap an angle to (-pi, pi]. Valid for |a| < 4 pi (one step of bounded turning from a wrapped
// angle, or a difference of two wrapped angles), branch-free so that loops vectorize.
inline float wrap_angle(float a) {
  constexpr float pi = 3.14159265358979323846F;
  constexpr float two_pi = 6.28318530717958647692F;
  a = a > pi ? a - two_pi : a;
  a = a > pi ? a - two_pi : a;
  a = a <= -pi ? a + two_pi : a;
  a = a <= -pi ? a + two_pi : a;
  return a;
}

// wrap_angle for |a| < 3 pi with one correction each way: the same bits as wrap_angle there,
// at half its cost (the environment's hottest loops wrap about 20 angles per formation-step).
// Why the same: for pi < a < 3 pi (float pi and 2 pi), a - 2 pi is exact (Sterbenz: a lies
// within a factor 2 of 2 pi) and lands in (-pi, pi), so wrap_angle's second subtraction and both
// additions do nothing; the same holds for -3 pi < a <= -pi. A difference of two wrapped angles,
// or a wrapped angle plus a turn of at most 2 rad, is such an a.
inline float wrap_angle_once(float a) {
  constexpr float pi = 3.14159265358979323846F;
  constexpr float two_pi = 6.28318530717958647692F;
  a = a > pi ? a - two_pi : a;
  a = a <= -pi ? a + two_pi : a;
  return a;
}

}  // namespace formation::fastmath
