// The batched step of one block of formations, compiled once per instruction set (private to
// formation::envs). step_kernel_body.h holds the loops; step_kernel_<isa>.cpp compiles them with
// that ISA's flags; FormationBatch picks one entry point at construction (runtime dispatch).
//
// Why every entry point computes the same bits: the loops are elementwise over formations
// (float add/sub/mul/div/sqrt, compares and selects, float<->int conversions, our own
// fastmath), every translation unit is built with -ffp-contract=off -mno-fma and no fast-math,
// and the only reductions across formations are integer ones (non-finite counts, the any-end
// flag). IEEE-754 rounds each elementwise operation the same in an SSE, AVX or AVX-512 lane, so
// the vector width changes the speed, not the result. The tests run every path available on the
// CPU over the same batch and compare every output and state field bit for bit.
#pragma once

#include <cstdint>

#include "formation/envs/formation_batch.h"

namespace formation::envs::detail {

// Everything a block step reads or writes, as plain pointers into FormationBatch's buffers.
struct StepBlockData {
  const FormationModel* model = nullptr;
  std::int64_t num_formations = 0;
  std::int64_t block_size = 0;
  FormationState* state = nullptr;
  // s, the observations the actions answer (FormationBatch::observations()): the step reads each
  // robot's old heading cos/sin from its fields 2 and 3, their only home.
  const float* observations = nullptr;
  float* rewards = nullptr;
  // state->last_v / last_omega are written only when true; otherwise the twist lives in chunk
  // scratch (it is read back within the step only), which saves 2 x 4 B of stores and as many
  // write-allocate reads per robot-step.
  bool record_twist = false;
  std::uint8_t* episode_end = nullptr;
  float* formation_error = nullptr;
  std::int32_t* collision_pairs = nullptr;
  float* completed_return = nullptr;
  float* completed_final_error = nullptr;
  float* completed_final_axle_error = nullptr;
  float* completed_min_distance = nullptr;
  float* completed_time_to_formation = nullptr;
  std::uint8_t* completed_collided = nullptr;
  std::uint64_t* completed_episode_index = nullptr;
  std::uint64_t* block_nonfinite = nullptr;
  std::uint8_t* block_any_end = nullptr;
  // Deploy effects (DeployEffects): the keys of the pose-noise lanes, and N x B rows for the
  // measured poses of the observation being written (pose noise without a delay only; with a
  // delay the observation reads the state's pose history).
  std::uint64_t seed = 0;
  rng::Stream starts = rng::Stream::initial_state;
  float* measured_x = nullptr;
  float* measured_y = nullptr;
  float* measured_theta = nullptr;
};

// Entry points per compiled instruction set. step_block_*: one step of one block.
// observe_block_*: every observation field of one block from the state (after a reset of every
// formation of the block).
void step_block_baseline(const StepBlockData& d, std::int64_t block, const float* actions,
                         float* next_obs);
void observe_block_baseline(const StepBlockData& d, std::int64_t block, float* obs);
#if FORMATION_ENVS_X86_KERNELS
void step_block_avx2(const StepBlockData& d, std::int64_t block, const float* actions,
                     float* next_obs);
void step_block_avx512(const StepBlockData& d, std::int64_t block, const float* actions,
                       float* next_obs);
void observe_block_avx2(const StepBlockData& d, std::int64_t block, float* obs);
void observe_block_avx512(const StepBlockData& d, std::int64_t block, float* obs);
#endif

}  // namespace formation::envs::detail
