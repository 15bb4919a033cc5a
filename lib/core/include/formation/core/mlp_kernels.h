// The matrix-product kernels of the networks (one MLP layer at a time), compiled for every
// instruction set of kernel_isa.h and picked at run time. Training (formation::lib), acting and
// the robots' MlpInference all go through them, so they share bits.
//
// The summation order of every output element is fixed by the shapes alone (docs/learner.md,
// "Matrix-product kernels"). With k a row (sample), i an input and o an output column:
//   forward       y[k,o] = act(((b[o] + x[k,0] w[0,o]) + x[k,1] w[1,o]) + ... + x[k,in-1]
//   w[in-1,o]) weight grad   g[i,o] = ((0 + x[0,i] d[0,o]) + x[1,i] d[1,o]) + ... + x[n-1,i]
//   d[n-1,o] bias grad     g_b[o] = ((0 + d[0,o]) + d[1,o]) + ... + d[n-1,o] input grad    e[k,i] =
//   act'(((0 + d[k,0] w[i,0]) + d[k,1] w[i,1]) + ... + d[k,out-1] w[i,out-1])
// every product rounded, then every sum, in that order (no fused multiply-add: the kernels are
// built with -mno-fma -ffp-contract=off). The vectors run across output elements (rows k in the
// forward, inputs i in the gradients, rows k in an input gradient of at most half a vector of
// columns below a linear layer), never along a sum, so a vector lane, a scalar tail, a
// 1-row call and row k of a 1024-row call compute each element the same way. Activations: relu
// y = z > 0 ? z : +0, tanh fastmath::tanh, linear y = z; their derivatives from the layer's
// output y: relu e = y > 0 ? s : +0, tanh e = s (1 - y y), linear e = s.
//
// Layouts: "column-major" (n x c, ld) holds element (k, j) at p[k + j ld], "row-major" at
// p[k ld + j]. Weights are mlp_shape.h's: w (in x out) column-major with ld = in, then b.
// Row-major buffers the gradient kernels read must have ld >= row_major_ld(c) and zero padding
// (what to_row_major writes): the kernels load whole vectors from them.
#pragma once

#include <cstddef>
#include <cstdint>

#include "formation/core/kernel_isa.h"
#include "formation/core/mlp_shape.h"

namespace formation {

struct MlpKernels {
  KernelIsa isa;  // the resolved path: baseline, avx2 or avx512

  // y (n x out, column-major, ld_y) = act(x w + 1 b^T) for x (n x in, column-major, ld_x).
  // y must not overlap x, w or b.
  void (*forward)(std::int64_t n, int in, int out, const float* x, std::int64_t ld_x,
                  const float* w, const float* b, Activation act, float* y, std::int64_t ld_y);

  // t (n x cols, row-major, ld_t >= row_major_ld(cols)) = a (n x cols, column-major, ld_a);
  // columns cols .. ld_t of t are set to +0.
  void (*to_row_major)(std::int64_t n, int cols, const float* a, std::int64_t ld_a, float* t,
                       std::int64_t ld_t);

  // g_w (in x out, column-major, ld = in) = x^T d and g_b (out) = 1^T d, for x (n x in) and d
  // (n x out) row-major and padded. Overwrites g_w and g_b.
  void (*weight_grad)(std::int64_t n, int in, int out, const float* x, std::int64_t ld_x,
                      const float* d, std::int64_t ld_d, float* g_w, float* g_b);

  // e (n x cols, row-major, ld_e >= row_major_ld(cols)) = act'(y) * (d w^T) for the weight rows
  // first .. first + cols - 1 only; d (n x out) row-major and padded; y (n x cols, row-major,
  // padded) is the output of the layer below (read unless act is linear; may be null then).
  // Padding columns of e are written with +0.
  void (*input_grad)(std::int64_t n, int in, int out, const float* d, std::int64_t ld_d,
                     const float* w, int first, int cols, const float* y, std::int64_t ld_y,
                     Activation act, float* e, std::int64_t ld_e);
};

// The kernels of `isa` (automatic: the widest this CPU runs). A path this CPU lacks throws
// std::invalid_argument (resolve_kernel_isa's message).
const MlpKernels& mlp_kernels(KernelIsa isa = KernelIsa::automatic);

// Layer `layer` of `shape` over the flat parameter vector `params` (param_count(shape) floats):
// y = act(x w + 1 b^T) for the n rows of x. The one forward every user of a network runs.
inline void forward_layer(const MlpKernels& kernels, const MlpShape& shape, const float* params,
                          int layer, std::int64_t n, const float* x, std::int64_t ld_x, float* y,
                          std::int64_t ld_y) {
  const auto l = static_cast<std::size_t>(layer);
  const int in = shape.sizes[l];
  const int out = shape.sizes[l + 1];
  const float* w = params + param_offset(shape, layer);
  kernels.forward(n, in, out, x, ld_x, w, w + static_cast<std::int64_t>(in) * out,
                  shape.activations[l], y, ld_y);
}

// The row pitch, in floats, of a padded row-major buffer of `cols` columns: a multiple of 16
// (the widest vector), so that every kernel reads whole vectors.
constexpr std::int64_t row_major_ld(int cols) {
  return (static_cast<std::int64_t>(cols) + 15) / 16 * 16;
}

}  // namespace formation
