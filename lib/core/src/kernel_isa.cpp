#include "formation/core/kernel_isa.h"

#include <stdexcept>
#include <string>

namespace formation {

const char* to_string(KernelIsa isa) {
  switch (isa) {
    case KernelIsa::automatic:
      return "automatic";
    case KernelIsa::baseline:
      return "baseline";
    case KernelIsa::avx2:
      return "avx2";
    case KernelIsa::avx512:
      return "avx512";
  }
  return "unknown";
}

bool kernel_isa_available(KernelIsa isa) {
  switch (isa) {
    case KernelIsa::automatic:
    case KernelIsa::baseline:
      return true;
#if FORMATION_X86_KERNELS
    // libgcc's CPU model also checks that the OS saves the YMM/ZMM state (XGETBV).
    case KernelIsa::avx2:
      __builtin_cpu_init();
      return __builtin_cpu_supports("avx2") != 0;
    case KernelIsa::avx512:
      __builtin_cpu_init();
      return __builtin_cpu_supports("avx512f") != 0 && __builtin_cpu_supports("avx512vl") != 0 &&
             __builtin_cpu_supports("avx512dq") != 0 && __builtin_cpu_supports("avx512bw") != 0;
#else
    case KernelIsa::avx2:
    case KernelIsa::avx512:
      return false;
#endif
  }
  return false;
}

KernelIsa best_kernel_isa() {
  for (KernelIsa isa : {KernelIsa::avx512, KernelIsa::avx2}) {
    if (kernel_isa_available(isa)) return isa;
  }
  return KernelIsa::baseline;
}

KernelIsa resolve_kernel_isa(KernelIsa isa) {
  if (!kernel_isa_available(isa)) {
    std::string available = "automatic, baseline";
    for (KernelIsa other : {KernelIsa::avx2, KernelIsa::avx512}) {
      if (kernel_isa_available(other)) available += std::string(", ") + to_string(other);
    }
    throw std::invalid_argument(std::string("kernel-isa: ") + to_string(isa) +
                                " is not available on this CPU or build (available: " + available +
                                ")");
  }
  return isa == KernelIsa::automatic ? best_kernel_isa() : isa;
}

}  // namespace formation
