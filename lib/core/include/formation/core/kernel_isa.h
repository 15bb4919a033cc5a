// Which compiled copy of the vector kernels runs: the environment's batched step
// (formation::envs) and the network kernels (mlp_kernels.h). Every copy computes the same bits
// (docs/envs.md "Runtime ISA dispatch", docs/learner.md "Matrix-product kernels"); they differ in
// vector width only. `automatic` picks the widest one this CPU supports.
#pragma once

#include <cstdint>
#include <string_view>
#include <utility>

namespace formation {

enum class KernelIsa : std::uint8_t {
  automatic,
  baseline,  // the build's -march (FORMATION_ISA; SSE2 for the default x86-64)
  avx2,      // 256-bit, -mavx2 -mno-fma (x86-64 builds only)
  avx512,    // 512-bit, -mavx512{f,vl,dq,bw} -mno-fma (x86-64 builds only)
};

inline constexpr std::pair<std::string_view, KernelIsa> kernel_isa_names[] = {
    {"automatic", KernelIsa::automatic},
    {"baseline", KernelIsa::baseline},
    {"avx2", KernelIsa::avx2},
    {"avx512", KernelIsa::avx512}};

// "automatic", "baseline", "avx2", "avx512".
const char* to_string(KernelIsa isa);
// True when this binary holds that copy and this CPU (and OS) can run it; automatic: true.
bool kernel_isa_available(KernelIsa isa);
// What `automatic` resolves to on this CPU.
KernelIsa best_kernel_isa();
// `isa` itself, or best_kernel_isa() for automatic. A path this CPU lacks throws
// std::invalid_argument: "kernel-isa: avx512 is not available on this CPU or build (available:
// automatic, baseline, avx2)".
KernelIsa resolve_kernel_isa(KernelIsa isa);

// The table of `isa`'s resolved path among a kernel family's tables, one per compiled path
// (avx2 and avx512 null in a build without them): the one run-time pick of every family.
template <class Table>
const Table& kernel_table(KernelIsa isa, const Table& baseline, const Table* avx2,
                          const Table* avx512) {
  switch (resolve_kernel_isa(isa)) {
    case KernelIsa::avx2:
      return avx2 != nullptr ? *avx2 : baseline;
    case KernelIsa::avx512:
      return avx512 != nullptr ? *avx512 : baseline;
    default:
      return baseline;
  }
}

}  // namespace formation
