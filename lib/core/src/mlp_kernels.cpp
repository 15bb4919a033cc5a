// The MlpKernels table of each compiled instruction set and the run-time pick.
#include "formation/core/mlp_kernels.h"

#include "mlp_kernels_isa.h"

namespace formation {

namespace {

#define FORMATION_MLP_TABLE(isa)                                               \
  MlpKernels {                                                                 \
    KernelIsa::isa, detail::mlp_forward_##isa, detail::mlp_to_row_major_##isa, \
        detail::mlp_weight_grad_##isa, detail::mlp_input_grad_##isa            \
  }

constexpr MlpKernels baseline_kernels = FORMATION_MLP_TABLE(baseline);
#if FORMATION_X86_KERNELS
constexpr MlpKernels avx2_kernels = FORMATION_MLP_TABLE(avx2);
constexpr MlpKernels avx512_kernels = FORMATION_MLP_TABLE(avx512);
#endif

#undef FORMATION_MLP_TABLE

}  // namespace

const MlpKernels& mlp_kernels(KernelIsa isa) {
#if FORMATION_X86_KERNELS
  return kernel_table(isa, baseline_kernels, &avx2_kernels, &avx512_kernels);
#else
  return kernel_table<MlpKernels>(isa, baseline_kernels, nullptr, nullptr);
#endif
}

}  // namespace formation
