// Adam, gradient clipping and Polyak averaging against steps computed by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "formation/lib/nn/adam.h"

namespace formation::nn {
namespace {

TEST(Adam, TwoStepsMatchTheFormulaComputedByHand) {
  AdamConfig config;
  config.lr = 0.01F;
  AdamState state = make_adam_state(3);
  std::vector<float> p = {1.0F, -2.0F, 0.5F};
  const std::vector<float> g1 = {0.3F, -1.5F, 0.0F};
  const std::vector<float> g2 = {-0.2F, -0.5F, 2.0F};
  adam_step(config, state, p.data(), g1.data(), 3);
  // Step 1: m_hat = g, v_hat = g^2, so each parameter moves by lr * g / (|g| + eps).
  EXPECT_NEAR(p[0], 1.0 - 0.01 * 0.3 / (0.3 + 1e-8), 1e-6);
  EXPECT_NEAR(p[1], -2.0 + 0.01 * 1.5 / (1.5 + 1e-8), 1e-6);
  EXPECT_FLOAT_EQ(p[2], 0.5F);
  adam_step(config, state, p.data(), g2.data(), 3);
  EXPECT_EQ(state.step, 2);
  const double want_start[3] = {1.0 - 0.01, -2.0 + 0.01, 0.5};
  for (int k = 0; k < 3; ++k) {
    const double a = g1[static_cast<std::size_t>(k)];
    const double b = g2[static_cast<std::size_t>(k)];
    const double m = 0.9 * (0.1 * a) + 0.1 * b;
    const double v = 0.999 * (0.001 * a * a) + 0.001 * b * b;
    const double m_hat = m / (1 - 0.9 * 0.9);
    const double v_hat = v / (1 - 0.999 * 0.999);
    const double want = want_start[k] - 0.01 * m_hat / (std::sqrt(v_hat) + 1e-8);
    EXPECT_NEAR(p[static_cast<std::size_t>(k)], want, 2e-6) << k;
    // 0.999F is not 0.999: the float moments agree to float rounding of the betas.
    EXPECT_NEAR(state.m[static_cast<std::size_t>(k)], m, 1e-5 * std::abs(m));
    EXPECT_NEAR(state.v[static_cast<std::size_t>(k)], v, 1e-4 * v);
  }
}

TEST(ClipGradNorm, ScalesDownOnlyAboveTheLimit) {
  std::vector<float> g = {3.0F, 4.0F};
  EXPECT_DOUBLE_EQ(clip_grad_norm(g.data(), 2, 0.5), 5.0);
  EXPECT_NEAR(g[0], 0.3F, 1e-7);
  EXPECT_NEAR(g[1], 0.4F, 1e-7);
  std::vector<float> small = {0.1F, 0.2F};
  clip_grad_norm(small.data(), 2, 0.5);
  EXPECT_EQ(small, (std::vector<float>{0.1F, 0.2F}));
  std::vector<float> off = {30.0F, 40.0F};
  clip_grad_norm(off.data(), 2, 0.0);
  EXPECT_EQ(off, (std::vector<float>{30.0F, 40.0F}));
}

TEST(Polyak, MovesTheTargetByTau) {
  std::vector<float> target = {1.0F, 0.0F};
  const std::vector<float> source = {3.0F, -1.0F};
  polyak_update(target.data(), source.data(), 2, 0.25F);
  EXPECT_FLOAT_EQ(target[0], 1.5F);
  EXPECT_FLOAT_EQ(target[1], -0.25F);
}

}  // namespace
}  // namespace formation::nn
