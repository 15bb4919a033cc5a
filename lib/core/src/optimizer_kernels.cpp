// The OptimizerKernels table of each compiled instruction set and the run-time pick.
#include "formation/core/optimizer_kernels.h"

#include "optimizer_kernels_isa.h"

namespace formation {

namespace {

#define FORMATION_OPTIMIZER_TABLE(isa)                            \
  OptimizerKernels {                                              \
    KernelIsa::isa, detail::optimizer_sum_rows_and_squares_##isa, \
        detail::optimizer_adam_polyak_##isa                       \
  }

constexpr OptimizerKernels baseline_kernels = FORMATION_OPTIMIZER_TABLE(baseline);
#if FORMATION_X86_KERNELS
constexpr OptimizerKernels avx2_kernels = FORMATION_OPTIMIZER_TABLE(avx2);
constexpr OptimizerKernels avx512_kernels = FORMATION_OPTIMIZER_TABLE(avx512);
#endif

#undef FORMATION_OPTIMIZER_TABLE

}  // namespace

const OptimizerKernels& optimizer_kernels(KernelIsa isa) {
#if FORMATION_X86_KERNELS
  return kernel_table(isa, baseline_kernels, &avx2_kernels, &avx512_kernels);
#else
  return kernel_table<OptimizerKernels>(isa, baseline_kernels, nullptr, nullptr);
#endif
}

}  // namespace formation
