// -log Q(z) and its slope for z >= 0, Q(z) = P(Z >= z) the standard normal's upper tail: the
// log-likelihood of an action the action box clamped (a censored Gaussian sample). Plain float
// arithmetic and fastmath::log, so every CPU gets the same bits (libm's erfc differs by CPU).
#pragma once

#include "formation/core/fastmath.h"

namespace formation::maddpg {

struct GaussianTail {
  float neg_log;  // -log Q(z)
  float slope;    // d(-log Q)/dz = phi(z) / Q(z), the inverse Mills ratio (> 0)
};

// Q(z) = erfc(x) / 2, x = z / sqrt 2, with erfc(x) = t exp(-x^2 + P(t)), t = 1 / (1 + x / 2)
// (Numerical Recipes' erfcc, relative error < 1.2e-7 for every x >= 0), so
// -log Q = log 2 - log t + x^2 - P(t); the slope is that expression's exact derivative
// (dt/dx = -t^2 / 2), so the gradient is the one of the loss actually computed.
inline GaussianTail gaussian_tail(float z) {
  constexpr float inv_sqrt2 = 0.70710678118654752F;
  constexpr float log2 = 0.69314718055994531F;
  constexpr float c[10] = {-1.26551223F, 1.00002368F,  0.37409196F, 0.09678418F,  -0.18628806F,
                           0.27886807F,  -1.13520398F, 1.48851587F, -0.82215223F, 0.17087277F};
  const float x = z * inv_sqrt2;
  const float t = 1.0F / (1.0F + 0.5F * x);
  float p = c[9];
  float dp = 0.0F;
  for (int k = 8; k >= 0; --k) {
    dp = dp * t + p;  // Horner for P'(t) alongside P(t)
    p = p * t + c[k];
  }
  const float neg_log = log2 - fastmath::log(t) + x * x - p;
  const float slope = inv_sqrt2 * (0.5F * t + 2.0F * x + 0.5F * t * t * dp);
  return {neg_log, slope};
}

}  // namespace formation::maddpg
