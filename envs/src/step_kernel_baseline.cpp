// The block step compiled for the baseline instruction set (flags in envs/CMakeLists.txt).
#include "step_kernel_body.h"

namespace formation::envs::detail {

[[gnu::flatten]] void step_block_baseline(const StepBlockData& io, std::int64_t block,
                                          const float* actions, float* next_obs) {
  step_block_body(io, block, actions, next_obs);
}

[[gnu::flatten]] void observe_block_baseline(const StepBlockData& io, std::int64_t block,
                                             float* obs) {
  observe_body(io, block, obs);
}

}  // namespace formation::envs::detail
