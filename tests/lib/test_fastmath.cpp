#include "formation/core/fastmath.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>

namespace formation::fastmath {
namespace {

TEST(FastMath, SinCosMatchesLibmOverWideRange) {
  double worst = 0.0;
  for (int i = -2000000; i <= 2000000; ++i) {
    const float x = static_cast<float>(i) * 1e-5F;  // [-20, 20]
    const SinCos sc = sincos(x);
    worst =
        std::max(worst, std::fabs(static_cast<double>(sc.sin) - std::sin(static_cast<double>(x))));
    worst =
        std::max(worst, std::fabs(static_cast<double>(sc.cos) - std::cos(static_cast<double>(x))));
  }
  EXPECT_LT(worst, 3e-7);
}

TEST(FastMath, SinCosExactPoints) {
  EXPECT_EQ(sincos(0.0F).sin, 0.0F);
  EXPECT_EQ(sincos(0.0F).cos, 1.0F);
  EXPECT_NEAR(sincos(3.14159265F).cos, -1.0F, 1e-7F);
  EXPECT_NEAR(sincos(-1.5707963F).sin, -1.0F, 1e-7F);
}

TEST(FastMath, LogMatchesLibm) {
  double worst_rel = 0.0;
  for (int i = 1; i <= 1000000; ++i) {
    const float x = static_cast<float>(i) * 1e-6F;
    const double want = std::log(static_cast<double>(x));
    const double got = log(x);
    const double err = std::fabs(got - want) / std::max(1.0, std::fabs(want));
    worst_rel = std::max(worst_rel, err);
  }
  EXPECT_LT(worst_rel, 2e-7);
  EXPECT_NEAR(log(1e30F), std::log(1e30), 1e-5);
  EXPECT_EQ(log(1.0F), 0.0F);
}

TEST(FastMath, WrapAngle) {
  constexpr float pi = 3.14159265358979323846F;
  EXPECT_EQ(wrap_angle(pi), pi);
  EXPECT_EQ(wrap_angle(-pi), pi);
  EXPECT_NEAR(wrap_angle(3.0F * pi / 2.0F), -pi / 2.0F, 1e-6F);
  EXPECT_NEAR(wrap_angle(-3.5F * pi), pi / 2.0F, 1e-6F);
  for (int i = -1000; i <= 1000; ++i) {
    const float a = wrap_angle(static_cast<float>(i) * 0.0125F);
    EXPECT_GT(a, -pi);
    EXPECT_LE(a, pi);
  }
}

// wrap_angle_once promises wrap_angle's bits on |a| < 3 pi: checked on every float of that range
// whose bit pattern is a multiple of 5, and on every float within 2^16 ulps of each boundary
// where a correction starts or stops (+-pi, +-3 pi) and of +-2 pi.
TEST(FastMath, WrapAngleOnceEqualsWrapAngleBelowThreePi) {
  constexpr float pi = 3.14159265358979323846F;
  const auto bits_of = [](float x) { return std::bit_cast<std::uint32_t>(x); };
  const std::uint32_t limit = bits_of(std::nextafter(3.0F * pi, 0.0F));  // largest |a| < 3 pi
  std::uint64_t mismatches = 0;
  const auto check = [&](std::uint32_t magnitude_bits) {
    for (const std::uint32_t sign : {0U, 0x80000000U}) {
      const float a = std::bit_cast<float>(magnitude_bits | sign);
      mismatches += bits_of(wrap_angle_once(a)) != bits_of(wrap_angle(a)) ? 1 : 0;
    }
  };
  for (std::uint32_t m = 0; m <= limit; m += 5) check(m);
  for (const float edge : {pi, 2.0F * pi}) {
    for (std::uint32_t m = bits_of(edge) - 65536; m <= bits_of(edge) + 65536; ++m) check(m);
  }
  for (std::uint32_t m = limit - 65536; m <= limit; ++m) check(m);
  EXPECT_EQ(mismatches, 0U);
  EXPECT_EQ(wrap_angle_once(-pi), pi);
  EXPECT_EQ(wrap_angle_once(2.0F * pi), 0.0F);
}

// Error in ulps of the float result against tanh in double, on every 29th float of 0 <= x < 12
// (and the rest of the way to infinity at a coarser step; oddness is checked below): at most
// 2 ulp.
TEST(FastMath, TanhWithinTwoUlpOfDouble) {
  const auto ulps = [](float got, double want) {
    const auto w = static_cast<float>(want);
    const double ulp = std::nextafter(std::fabs(w), INFINITY) - std::fabs(w);
    return std::fabs(static_cast<double>(got) - want) / ulp;
  };
  double worst = 0.0;
  float worst_x = 0.0F;
  const std::uint32_t end = std::bit_cast<std::uint32_t>(12.0F);
  for (std::uint32_t m = 0; m < 0x7F800000U; m += m < end ? 29 : 4099) {
    const float x = std::bit_cast<float>(m);
    const double e = ulps(tanh(x), std::tanh(static_cast<double>(x)));
    if (e > worst) {
      worst = e;
      worst_x = x;
    }
  }
  EXPECT_LE(worst, 2.0) << "at x = " << worst_x;
  std::printf("fastmath::tanh: worst error %.2f ulp at x = %.9g\n", worst,
              static_cast<double>(worst_x));
}

TEST(FastMath, TanhSpecialValues) {
  const auto bits = [](float x) { return std::bit_cast<std::uint32_t>(x); };
  EXPECT_EQ(bits(tanh(0.0F)), bits(0.0F));
  EXPECT_EQ(bits(tanh(-0.0F)), bits(-0.0F));
  EXPECT_EQ(tanh(INFINITY), 1.0F);
  EXPECT_EQ(tanh(-INFINITY), -1.0F);
  EXPECT_EQ(tanh(9.1F), 1.0F);
  EXPECT_LT(tanh(8.9F), 1.0F);
  EXPECT_EQ(tanh(-100.0F), -1.0F);
  EXPECT_TRUE(std::isnan(tanh(NAN)));
  EXPECT_EQ(tanh(1e-30F), 1e-30F);
  // Odd, and never beyond +-1, on both sides of the switch between the two forms at 0.625.
  for (float x = 0.0F; x < 10.0F; x += 0.001F) {
    ASSERT_EQ(bits(tanh(-x)), bits(-tanh(x))) << x;
    ASSERT_LE(tanh(x), 1.0F) << x;
  }
  EXPECT_LT(tanh(std::nextafter(0.625F, 0.0F)), tanh(0.625F));
}

}  // namespace
}  // namespace formation::fastmath
