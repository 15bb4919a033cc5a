// The matrix-product kernels (formation/core/mlp_kernels.h) of every instruction set this CPU
// runs against the definition written as plain scalar loops, bit for bit: the summation order of
// each output element is the documented one, whatever the vector width, the tile, a scalar tail
// or the chunking of long sums. Shapes are picked to hit every tail (rows, inputs and outputs not
// multiples of 4, 8, 16 or of the tiles, 1-row calls, more than 128 outputs), and the inputs carry
// -0, huge values (products overflow to inf, inf - inf is NaN) and exact zeros.
#include "formation/core/mlp_kernels.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "formation/core/fastmath.h"
#include "formation/core/rng.h"
#include "kernel_test_values.h"

namespace formation {
namespace {

constexpr KernelIsa kPaths[] = {KernelIsa::baseline, KernelIsa::avx2, KernelIsa::avx512};

std::vector<float> values(std::size_t n, std::uint32_t index) {
  return testing::edge_case_values(n, 3, index);
}

// Same bits, with every NaN taken as equal (a NaN's payload is not part of the promise).
::testing::AssertionResult same_bits(const std::vector<float>& want, const std::vector<float>& got,
                                     const std::string& what) {
  for (std::size_t k = 0; k < want.size(); ++k) {
    const bool both_nan = std::isnan(want[k]) && std::isnan(got[k]);
    if (!both_nan &&
        std::bit_cast<std::uint32_t>(want[k]) != std::bit_cast<std::uint32_t>(got[k])) {
      return ::testing::AssertionFailure() << what << ": element " << k << " is " << got[k]
                                           << ", the definition gives " << want[k];
    }
  }
  return ::testing::AssertionSuccess();
}

float activate(Activation act, float z) {
  switch (act) {
    case Activation::relu:
      return z > 0.0F ? z : 0.0F;
    case Activation::tanh:
      return fastmath::tanh(z);
    case Activation::linear:
      break;
  }
  return z;
}

float derivative(Activation act, float s, float y) {
  switch (act) {
    case Activation::relu:
      return y > 0.0F ? s : 0.0F;
    case Activation::tanh:
      return s * (1.0F - y * y);
    case Activation::linear:
      break;
  }
  return s;
}

struct Shape {
  std::int64_t n;
  int in;
  int out;
};

constexpr Shape kShapes[] = {{1, 12, 64},    {1, 64, 2},   {3, 5, 7},    {16, 16, 16},
                             {17, 65, 33},   {64, 56, 64}, {128, 64, 1}, {130, 12, 4},
                             {200, 19, 130}, {37, 3, 300}};

TEST(MlpKernels, ForwardIsTheDefinition) {
  for (KernelIsa isa : kPaths) {
    if (!kernel_isa_available(isa)) {
      std::printf("skipped %s: not available on this CPU or build\n", to_string(isa));
      continue;
    }
    const MlpKernels& k = mlp_kernels(isa);
    for (const Shape& s : kShapes) {
      // A strided block of a larger matrix, and one whose columns lie far apart (the kernel
      // copies such row tiles into one piece first).
      for (const std::int64_t ld_x : {s.n + 3, s.n + 1021}) {
        for (Activation act : {Activation::linear, Activation::relu, Activation::tanh}) {
          const std::vector<float> x = values(static_cast<std::size_t>(ld_x * s.in), 1);
          const std::vector<float> w = values(static_cast<std::size_t>(s.in * s.out + s.out), 2);
          const float* b = w.data() + s.in * s.out;
          std::vector<float> want(static_cast<std::size_t>(s.n * s.out));
          for (std::int64_t r = 0; r < s.n; ++r) {
            for (int o = 0; o < s.out; ++o) {
              float z = b[o];
              for (int i = 0; i < s.in; ++i) z = z + x[r + i * ld_x] * w[i + o * s.in];
              want[r + o * s.n] = activate(act, z);
            }
          }
          std::vector<float> got(want.size(), 7.0F);
          k.forward(s.n, s.in, s.out, x.data(), ld_x, w.data(), b, act, got.data(), s.n);
          EXPECT_TRUE(same_bits(want, got,
                                std::string(to_string(isa)) + " forward " + std::to_string(s.n) +
                                    "x" + std::to_string(s.in) + "x" + std::to_string(s.out) +
                                    " ld " + std::to_string(ld_x)));
        }
      }
    }
  }
}

TEST(MlpKernels, ToRowMajorTransposesAndZeroPads) {
  for (KernelIsa isa : kPaths) {
    if (!kernel_isa_available(isa)) continue;
    for (const Shape& s : kShapes) {
      const std::int64_t ld_a = s.n + 1;
      const std::vector<float> a = values(static_cast<std::size_t>(ld_a * s.out), 3);
      const std::int64_t ld_t = row_major_ld(s.out);
      std::vector<float> want(static_cast<std::size_t>(s.n * ld_t), 0.0F);
      for (std::int64_t r = 0; r < s.n; ++r) {
        for (int c = 0; c < s.out; ++c) want[r * ld_t + c] = a[r + c * ld_a];
      }
      std::vector<float> got(want.size(), 7.0F);
      mlp_kernels(isa).to_row_major(s.n, s.out, a.data(), ld_a, got.data(), ld_t);
      EXPECT_TRUE(same_bits(want, got, std::string(to_string(isa)) + " to_row_major"));
    }
  }
}

TEST(MlpKernels, WeightGradientIsTheDefinition) {
  for (KernelIsa isa : kPaths) {
    if (!kernel_isa_available(isa)) continue;
    const MlpKernels& k = mlp_kernels(isa);
    for (const Shape& s : kShapes) {
      const std::int64_t ld_x = row_major_ld(s.in);
      const std::int64_t ld_d = row_major_ld(s.out) + 16;
      std::vector<float> x = values(static_cast<std::size_t>(s.n * ld_x), 4);
      std::vector<float> d = values(static_cast<std::size_t>(s.n * ld_d), 5);
      for (std::int64_t r = 0; r < s.n; ++r) {  // the padding to_row_major writes
        for (std::int64_t c = s.in; c < ld_x; ++c) x[r * ld_x + c] = 0.0F;
      }
      std::vector<float> want_w(static_cast<std::size_t>(s.in * s.out));
      std::vector<float> want_b(static_cast<std::size_t>(s.out));
      for (int o = 0; o < s.out; ++o) {
        for (int i = 0; i < s.in; ++i) {
          float g = 0.0F;
          for (std::int64_t r = 0; r < s.n; ++r) g = g + x[r * ld_x + i] * d[r * ld_d + o];
          want_w[i + o * s.in] = g;
        }
        float gb = 0.0F;
        for (std::int64_t r = 0; r < s.n; ++r) gb = gb + d[r * ld_d + o];
        want_b[o] = gb;
      }
      std::vector<float> got_w(want_w.size(), 7.0F);
      std::vector<float> got_b(want_b.size(), 7.0F);
      k.weight_grad(s.n, s.in, s.out, x.data(), ld_x, d.data(), ld_d, got_w.data(), got_b.data());
      const std::string at = std::string(to_string(isa)) + " " + std::to_string(s.n) + "x" +
                             std::to_string(s.in) + "x" + std::to_string(s.out);
      EXPECT_TRUE(same_bits(want_w, got_w, at + " weight gradient"));
      EXPECT_TRUE(same_bits(want_b, got_b, at + " bias gradient"));
    }
  }
}

TEST(MlpKernels, InputGradientIsTheDefinition) {
  for (KernelIsa isa : kPaths) {
    if (!kernel_isa_available(isa)) continue;
    const MlpKernels& k = mlp_kernels(isa);
    for (const Shape& s : kShapes) {
      // Every column, then a few from the middle (the critic's action columns of an actor update):
      // 1 to 8 columns, which the kernels compute with rows in the vector lanes when they fill
      // at most half a vector (a linear layer below), in full vectors of rows and a row tail.
      const int first_of[] = {0, s.in / 3, s.in / 3, s.in / 4, 0};
      const int cols_of[] = {s.in, std::min(2, s.in - s.in / 3), 1, std::min(5, s.in - s.in / 4),
                             std::min(8, s.in)};
      for (int pick = 0; pick < 5; ++pick) {
        const int first = first_of[pick];
        const int cols = cols_of[pick];
        for (Activation act : {Activation::linear, Activation::relu, Activation::tanh}) {
          const std::int64_t ld_d = row_major_ld(s.out);
          const std::int64_t ld = row_major_ld(cols);
          std::vector<float> d = values(static_cast<std::size_t>(s.n * ld_d), 6);
          const std::vector<float> w = values(static_cast<std::size_t>(s.in * s.out), 7);
          std::vector<float> y = values(static_cast<std::size_t>(s.n * ld), 8);
          if (act == Activation::tanh) {
            for (float& v : y) v = fastmath::tanh(v);
          }
          for (std::int64_t r = 0; r < s.n; ++r) {
            for (std::int64_t c = cols; c < ld; ++c) y[r * ld + c] = 0.0F;
          }
          std::vector<float> want(static_cast<std::size_t>(s.n * ld), 0.0F);
          for (std::int64_t r = 0; r < s.n; ++r) {
            for (int c = 0; c < cols; ++c) {
              float e = 0.0F;
              for (int o = 0; o < s.out; ++o) e = e + d[r * ld_d + o] * w[first + c + o * s.in];
              want[r * ld + c] = derivative(act, e, y[r * ld + c]);
            }
          }
          std::vector<float> got(want.size(), 7.0F);
          k.input_grad(s.n, s.in, s.out, d.data(), ld_d, w.data(), first, cols,
                       act == Activation::linear ? nullptr : y.data(), ld, act, got.data(), ld);
          EXPECT_TRUE(same_bits(want, got,
                                std::string(to_string(isa)) + " input gradient " +
                                    std::to_string(s.n) + "x" + std::to_string(s.in) + "x" +
                                    std::to_string(s.out) + " columns " + std::to_string(first) +
                                    "+" + std::to_string(cols)));
        }
      }
    }
  }
}

TEST(MlpKernels, AutomaticIsTheBestPathAndAMissingPathIsAClearError) {
  EXPECT_EQ(mlp_kernels().isa, best_kernel_isa());
  EXPECT_EQ(mlp_kernels(KernelIsa::baseline).isa, KernelIsa::baseline);
  for (KernelIsa isa : {KernelIsa::avx2, KernelIsa::avx512}) {
    if (kernel_isa_available(isa)) {
      EXPECT_EQ(mlp_kernels(isa).isa, isa);
      continue;
    }
    try {
      (void)mlp_kernels(isa);
      ADD_FAILURE() << to_string(isa) << " is not available yet did not throw";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("kernel-isa: ") + to_string(isa) +
                                           " is not available on this CPU or build"),
                std::string::npos)
          << e.what();
    }
  }
}

}  // namespace
}  // namespace formation
