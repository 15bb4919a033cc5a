// The elementwise kernels of one network's optimizer step (nn::scaled_adam_polyak_step and the
// minibatch gradient of maddpg::update): the sum of the block gradients, the sum of squares of
// the gradient norm, and clip scaling + Adam + Polyak in one pass. Compiled for every
// instruction set of kernel_isa.h like mlp_kernels.h and picked at run time; every path computes
// the same bits (docs/learner.md, "Matrix-product kernels").
//
// The order of every result is fixed by the sizes alone:
//   block sum     g[k] = value(0, blocks) with value(b, b + 1) = row b's element k and
//                 value(b, e) = value(b, mid) + value(mid, e), mid = b + (e - b) / 2 (the tree
//                 of par::tree_reduce_range)
//   sum of squares s_j = ((0 + g[j]^2) + g[j + 16]^2) + ...  over k = j mod 16 in index order,
//                 j = 0 .. 15, each g[k]^2 = double(g[k]) * double(g[k]) (exact); the result is
//                 the same bisection tree over s_0 .. s_15: ((s_0 + s_1) + (s_2 + s_3)) + ...
//   Adam + Polyak per element, in this order (float, each operation rounded):
//                 g = grad * grad_scale;  m = beta1 m + one_minus_beta1 g;
//                 v = beta2 v + one_minus_beta2 (g g);
//                 p = p - step_size (m / (sqrt(v) inv_sqrt_correction2 + eps));
//                 target = keep target + tau p
// The vectors run across elements (and, for the sum of squares, across the 16 partial sums), so
// a lane and a scalar tail compute an element the same way: the translation units are built with
// -mno-fma -ffp-contract=off and no fast-math flag, and sqrt and division are correctly rounded.
#pragma once

#include <cstdint>

#include "formation/core/kernel_isa.h"

namespace formation {

// The constants of one Adam + Polyak step (nn::scaled_adam_polyak_step computes them).
struct AdamPolyakStep {
  float grad_scale;  // the clip factor
  float beta1;
  float beta2;
  float one_minus_beta1;
  float one_minus_beta2;
  float step_size;             // lr / (1 - beta1^t)
  float inv_sqrt_correction2;  // 1 / sqrt(1 - beta2^t)
  float eps;
  float tau;
  float keep;  // 1 - tau
};

struct OptimizerKernels {
  KernelIsa isa;  // the resolved path: baseline, avx2 or avx512

  // Row 0 of `rows` (1 <= num_rows < 2^32 rows of n floats, row b at rows + b stride, stride >=
  // n) = the block sum of the rows; the other rows are only read. Returns the sum of squares of
  // the result (n = 0: +0).
  double (*sum_rows_and_squares)(float* rows, std::int64_t n, std::int64_t stride,
                                 std::int64_t num_rows);

  // The Adam + Polyak step of n parameters: grad is scaled in place, m, v (the moments), params
  // and target are updated. The arrays must not overlap.
  void (*adam_polyak)(std::int64_t n, float* params, float* grad, float* m, float* v, float* target,
                      const AdamPolyakStep& step);
};

// The kernels of `isa` (automatic: the widest this CPU runs). A path this CPU lacks throws
// std::invalid_argument (resolve_kernel_isa's message).
const OptimizerKernels& optimizer_kernels(KernelIsa isa = KernelIsa::automatic);

}  // namespace formation
