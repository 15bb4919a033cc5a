// The entry points of the optimizer kernels per compiled instruction set (private to
// formation::core; optimizer_kernels.cpp puts them in the OptimizerKernels tables).
#pragma once

#include <cstdint>

#include "formation/core/optimizer_kernels.h"

#define FORMATION_OPTIMIZER_DECLARE_ENTRY_POINTS(isa)                                              \
  double optimizer_sum_rows_and_squares_##isa(float* rows, std::int64_t n, std::int64_t stride,    \
                                              std::int64_t num_rows);                              \
  void optimizer_adam_polyak_##isa(std::int64_t n, float* params, float* grad, float* m, float* v, \
                                   float* target, const AdamPolyakStep& step);

namespace formation::detail {
FORMATION_OPTIMIZER_DECLARE_ENTRY_POINTS(baseline)
#if FORMATION_X86_KERNELS
FORMATION_OPTIMIZER_DECLARE_ENTRY_POINTS(avx2)
FORMATION_OPTIMIZER_DECLARE_ENTRY_POINTS(avx512)
#endif
}  // namespace formation::detail

#undef FORMATION_OPTIMIZER_DECLARE_ENTRY_POINTS
