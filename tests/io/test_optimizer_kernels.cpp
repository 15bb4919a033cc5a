// The optimizer kernels (formation/core/optimizer_kernels.h) of every instruction set this CPU
// runs against the definition written as plain scalar loops, bit for bit: the block sum in the
// bisection tree, the sum of squares in 16 partial sums by index mod 16 combined in their tree,
// and the Adam + Polyak step element by element. Sizes hit every tail (1, 15, 17 elements, past
// the kernel's chunks of 256, not a multiple of 4, 8 or 16); the data carry -0, exact zeros and
// values whose sums overflow to inf (inf - inf is NaN).
#include "formation/core/optimizer_kernels.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/core/rng.h"
#include "kernel_test_values.h"

namespace formation {
namespace {

constexpr KernelIsa kPaths[] = {KernelIsa::baseline, KernelIsa::avx2, KernelIsa::avx512};
constexpr std::int64_t kSizes[] = {1, 15, 16, 17, 100, 255, 256, 257, 1000, 1043};

std::vector<float> values(std::size_t n, std::uint32_t index) {
  return testing::edge_case_values(n, 5, index);
}

bool same_value(float want, float got) {
  return (std::isnan(want) && std::isnan(got)) ||
         std::bit_cast<std::uint32_t>(want) == std::bit_cast<std::uint32_t>(got);
}
bool same_value(double want, double got) {
  return (std::isnan(want) && std::isnan(got)) ||
         std::bit_cast<std::uint64_t>(want) == std::bit_cast<std::uint64_t>(got);
}

// Same bits, with every NaN taken as equal (a NaN's payload is not part of the promise).
::testing::AssertionResult same_bits(const float* want, const float* got, std::int64_t n,
                                     const std::string& what) {
  for (std::int64_t k = 0; k < n; ++k) {
    if (!same_value(want[k], got[k])) {
      return ::testing::AssertionFailure() << what << ": element " << k << " is " << got[k]
                                           << ", the definition gives " << want[k];
    }
  }
  return ::testing::AssertionSuccess();
}

// value(begin, end) of element k: the rows' bisection tree.
float tree_value(const std::vector<float>& rows, std::int64_t stride, std::int64_t k,
                 std::int64_t begin, std::int64_t end) {
  if (end - begin == 1) return rows[static_cast<std::size_t>(begin * stride + k)];
  const std::int64_t mid = begin + (end - begin) / 2;
  return tree_value(rows, stride, k, begin, mid) + tree_value(rows, stride, k, mid, end);
}

double sum_of_squares(const std::vector<float>& g, std::int64_t n) {
  double partial[16] = {};
  for (std::int64_t k = 0; k < n; ++k) {
    const auto d = static_cast<double>(g[static_cast<std::size_t>(k)]);
    partial[k % 16] = partial[k % 16] + d * d;
  }
  const auto node = [&](auto&& self, int begin, int end) -> double {
    if (end - begin == 1) return partial[begin];
    const int mid = begin + (end - begin) / 2;
    return self(self, begin, mid) + self(self, mid, end);
  };
  return node(node, 0, 16);
}

TEST(OptimizerKernels, BlockSumAndSumOfSquaresAreTheDefinition) {
  std::uint32_t seed = 0;
  for (const KernelIsa isa : kPaths) {
    if (!kernel_isa_available(isa)) {
      std::printf("skipped %s: not available on this CPU or build\n", to_string(isa));
      continue;
    }
    const OptimizerKernels& kernels = optimizer_kernels(isa);
    EXPECT_EQ(kernels.isa, isa);
    for (const std::int64_t n : kSizes) {
      for (const std::int64_t num_rows : {1, 2, 3, 5, 8, 13}) {
        for (const std::int64_t pad : {0, 3}) {
          const std::int64_t stride = n + pad;
          const std::vector<float> rows = values(static_cast<std::size_t>(num_rows * stride), seed);
          ++seed;
          std::vector<float> want(static_cast<std::size_t>(n));
          for (std::int64_t k = 0; k < n; ++k) {
            want[static_cast<std::size_t>(k)] = tree_value(rows, stride, k, 0, num_rows);
          }
          std::vector<float> got = rows;
          const double squares = kernels.sum_rows_and_squares(got.data(), n, stride, num_rows);
          const std::string what = std::string(to_string(isa)) + " n " + std::to_string(n) +
                                   " rows " + std::to_string(num_rows) + " stride " +
                                   std::to_string(stride);
          EXPECT_TRUE(same_bits(want.data(), got.data(), n, what + ": block sum"));
          const double want_squares = sum_of_squares(want, n);
          EXPECT_TRUE(same_value(want_squares, squares))
              << what << ": sum of squares " << squares << ", the definition gives "
              << want_squares;
          // Row 0's padding and the other rows are only read.
          EXPECT_TRUE(same_bits(rows.data() + n, got.data() + n,
                                static_cast<std::int64_t>(rows.size()) - n, what + ": other rows"));
        }
      }
    }
  }
}

TEST(OptimizerKernels, SumOfSquaresOfNothingIsZero) {
  float unused = 1.0F;
  for (const KernelIsa isa : kPaths) {
    if (!kernel_isa_available(isa)) continue;
    const double s = optimizer_kernels(isa).sum_rows_and_squares(&unused, 0, 0, 1);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(s), 0U) << to_string(isa);
    EXPECT_EQ(unused, 1.0F);
  }
}

TEST(OptimizerKernels, AdamPolyakIsTheDefinition) {
  std::uint32_t seed = 1000;
  for (const KernelIsa isa : kPaths) {
    if (!kernel_isa_available(isa)) continue;
    const OptimizerKernels& kernels = optimizer_kernels(isa);
    for (const std::int64_t n : kSizes) {
      for (const float grad_scale : {1.0F, 0.37F}) {
        const auto size = static_cast<std::size_t>(n);
        const std::vector<float> params = values(size, seed++);
        const std::vector<float> grad = values(size, seed++);
        const std::vector<float> target = values(size, seed++);
        const std::vector<float> m = values(size, seed++);
        std::vector<float> v = values(size, seed++);
        for (float& x : v) x = std::abs(x) * 1e-3F;  // a second moment is >= 0
        // The constants of a late step (t = 50) of lr 1e-3, the default betas and eps.
        AdamPolyakStep step{};
        step.grad_scale = grad_scale;
        step.beta1 = 0.9F;
        step.beta2 = 0.999F;
        step.one_minus_beta1 = 1.0F - step.beta1;
        step.one_minus_beta2 = 1.0F - step.beta2;
        step.step_size = static_cast<float>(1e-3 / (1.0 - std::pow(0.9, 50)));
        step.inv_sqrt_correction2 = static_cast<float>(1.0 / std::sqrt(1.0 - std::pow(0.999, 50)));
        step.eps = 1e-8F;
        step.tau = 0.01F;
        step.keep = 1.0F - step.tau;

        std::vector<float> want_params = params;
        std::vector<float> want_grad = grad;
        std::vector<float> want_target = target;
        std::vector<float> want_m = m;
        std::vector<float> want_v = v;
        for (std::size_t k = 0; k < size; ++k) {
          const float g = want_grad[k] * step.grad_scale;
          want_grad[k] = g;
          want_m[k] = step.beta1 * want_m[k] + step.one_minus_beta1 * g;
          want_v[k] = step.beta2 * want_v[k] + step.one_minus_beta2 * (g * g);
          const float denom = std::sqrt(want_v[k]) * step.inv_sqrt_correction2 + step.eps;
          want_params[k] = want_params[k] - step.step_size * (want_m[k] / denom);
          want_target[k] = step.keep * want_target[k] + step.tau * want_params[k];
        }

        std::vector<float> got_params = params;
        std::vector<float> got_grad = grad;
        std::vector<float> got_target = target;
        std::vector<float> got_m = m;
        std::vector<float> got_v = v;
        kernels.adam_polyak(n, got_params.data(), got_grad.data(), got_m.data(), got_v.data(),
                            got_target.data(), step);
        const std::string what = std::string(to_string(isa)) + " n " + std::to_string(n) +
                                 " scale " + std::to_string(grad_scale);
        EXPECT_TRUE(same_bits(want_grad.data(), got_grad.data(), n, what + ": grad"));
        EXPECT_TRUE(same_bits(want_m.data(), got_m.data(), n, what + ": m"));
        EXPECT_TRUE(same_bits(want_v.data(), got_v.data(), n, what + ": v"));
        EXPECT_TRUE(same_bits(want_params.data(), got_params.data(), n, what + ": params"));
        EXPECT_TRUE(same_bits(want_target.data(), got_target.data(), n, what + ": target"));
      }
    }
  }
}

TEST(OptimizerKernels, AMissingPathIsAClearError) {
  EXPECT_EQ(optimizer_kernels().isa, best_kernel_isa());
  for (const KernelIsa isa : kPaths) {
    if (kernel_isa_available(isa)) continue;
    try {
      optimizer_kernels(isa);
      ADD_FAILURE() << to_string(isa) << " is not available yet did not throw";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("is not available on this CPU or build"),
                std::string::npos)
          << e.what();
    }
  }
}

}  // namespace
}  // namespace formation
