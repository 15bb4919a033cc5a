// Adam, gradient clipping and Polyak averaging against steps computed by hand, and the fused
// optimizer step of every kernel path against the separate steps.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "formation/core/optimizer_kernels.h"
#include "formation/core/rng.h"
#include "formation/lib/nn/adam.h"
#include "formation/par/parallel.h"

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

std::vector<float> normals(std::size_t n, std::uint32_t index, float scale) {
  rng::Lane lane(11, rng::Stream::test, index);
  std::vector<float> v(n);
  for (float& x : v) x = scale * lane.next_normal();
  return v;
}

::testing::AssertionResult same_bits(const std::vector<float>& want, const std::vector<float>& got,
                                     std::size_t n, const std::string& what) {
  for (std::size_t k = 0; k < n; ++k) {
    if (std::bit_cast<std::uint32_t>(want[k]) != std::bit_cast<std::uint32_t>(got[k])) {
      return ::testing::AssertionFailure() << what << ": element " << k << " is " << got[k]
                                           << ", the separate steps give " << want[k];
    }
  }
  return ::testing::AssertionSuccess();
}

// maddpg::update's optimizer step of one network (the block gradients' tree sum and norm on a
// kernel path, then scaled_adam_polyak_step on it) against par::tree_reduce_range,
// clip_grad_norm, adam_step and polyak_update in turn, three steps in a row: the same bits on
// every path, with clipping off, on and not reached.
TEST(ScaledAdamPolyakStep, EveryPathIsTheTreeSumClipAdamAndPolyakInTurn) {
  constexpr KernelIsa paths[] = {KernelIsa::baseline, KernelIsa::avx2, KernelIsa::avx512};
  AdamConfig config;
  config.lr = 3e-3F;
  constexpr float tau = 0.05F;
  std::uint32_t seed = 0;
  for (const KernelIsa isa : paths) {
    if (!kernel_isa_available(isa)) {
      std::printf("skipped %s: not available on this CPU or build\n", to_string(isa));
      continue;
    }
    for (const std::int64_t n : {1, 15, 17, 1000}) {
      for (const std::int64_t blocks : {1, 2, 3, 8}) {
        for (const double clip : {0.0, 0.05, 1e6}) {
          const auto size = static_cast<std::size_t>(n);
          std::vector<float> want_params = normals(size, seed++, 1.0F);
          std::vector<float> want_target = normals(size, seed++, 1.0F);
          AdamState want_state = make_adam_state(n);
          std::vector<float> got_params = want_params;
          std::vector<float> got_target = want_target;
          AdamState got_state = want_state;
          const std::string what = std::string(to_string(isa)) + " n " + std::to_string(n) +
                                   " blocks " + std::to_string(blocks) + " clip " +
                                   std::to_string(clip);
          for (int step = 0; step < 3; ++step) {
            const std::vector<float> rows =
                normals(size * static_cast<std::size_t>(blocks), seed++, 0.1F);
            std::vector<float> want_grad = rows;
            par::tree_reduce_range(want_grad.data(), n, n, 0, blocks);
            const double want_norm = clip_grad_norm(want_grad.data(), n, clip);
            adam_step(config, want_state, want_params.data(), want_grad.data(), n);
            polyak_update(want_target.data(), want_params.data(), n, tau);

            std::vector<float> got_grad = rows;
            const double got_norm = std::sqrt(
                optimizer_kernels(isa).sum_rows_and_squares(got_grad.data(), n, n, blocks));
            scaled_adam_polyak_step(config, got_state, got_params.data(), got_grad.data(), n,
                                    clip_scale(got_norm, clip), got_target.data(), tau, isa);

            const std::string at = what + " step " + std::to_string(step);
            EXPECT_EQ(std::bit_cast<std::uint64_t>(want_norm),
                      std::bit_cast<std::uint64_t>(got_norm))
                << at << ": norm " << got_norm << ", the separate steps give " << want_norm;
            EXPECT_TRUE(same_bits(want_grad, got_grad, size, at + ": clipped gradient"));
            EXPECT_TRUE(same_bits(want_params, got_params, size, at + ": params"));
            EXPECT_TRUE(same_bits(want_target, got_target, size, at + ": target"));
            EXPECT_TRUE(same_bits(want_state.m, got_state.m, size, at + ": m"));
            EXPECT_TRUE(same_bits(want_state.v, got_state.v, size, at + ": v"));
            EXPECT_EQ(want_state.step, got_state.step);
          }
        }
      }
    }
  }
}

}  // namespace
}  // namespace formation::nn
