// The entry points of the matrix-product kernels per compiled instruction set (private to
// formation::core; mlp_kernels.cpp puts them in the MlpKernels tables).
#pragma once

#include <cstdint>

#include "formation/core/mlp_shape.h"

#define FORMATION_MLP_DECLARE_ENTRY_POINTS(isa)                                                  \
  void mlp_forward_##isa(std::int64_t n, int in, int out, const float* x, std::int64_t ld_x,     \
                         const float* w, const float* b, Activation act, float* y,               \
                         std::int64_t ld_y);                                                     \
  void mlp_to_row_major_##isa(std::int64_t n, int cols, const float* a, std::int64_t ld_a,       \
                              float* t, std::int64_t ld_t);                                      \
  void mlp_weight_grad_##isa(std::int64_t n, int in, int out, const float* x, std::int64_t ld_x, \
                             const float* d, std::int64_t ld_d, float* g_w, float* g_b);         \
  void mlp_input_grad_##isa(std::int64_t n, int in, int out, const float* d, std::int64_t ld_d,  \
                            const float* w, int first, int cols, const float* y,                 \
                            std::int64_t ld_y, Activation act, float* e, std::int64_t ld_e);

namespace formation::detail {
FORMATION_MLP_DECLARE_ENTRY_POINTS(baseline)
#if FORMATION_X86_KERNELS
FORMATION_MLP_DECLARE_ENTRY_POINTS(avx2)
FORMATION_MLP_DECLARE_ENTRY_POINTS(avx512)
#endif
}  // namespace formation::detail

#undef FORMATION_MLP_DECLARE_ENTRY_POINTS
