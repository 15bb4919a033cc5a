// The learner's preallocated buffers and the column layout of the critics' inputs. Private to
// lib/src/maddpg.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "formation/lib/maddpg/maddpg.h"
#include "formation/lib/nn/mlp.h"

namespace formation::maddpg {

// Column layout of agent i's critic input. maddpg, matd3: [o_1 .. o_N, a_1 .. a_N]; ddpg:
// [o_i, a_i].
struct CriticLayout {
  int num_agents;
  int obs_dim;
  int act_dim;
  bool centralized;

  int input_size() const {
    return centralized ? num_agents * (obs_dim + act_dim) : obs_dim + act_dim;
  }
  bool sees(int i, int j) const { return centralized || i == j; }
  // First column of agent j's observation / action in agent i's critic input (sees(i, j)).
  int obs_col(int i, int j) const {
    (void)i;
    return centralized ? j * obs_dim : 0;
  }
  int act_col(int i, int j) const {
    (void)i;
    return centralized ? num_agents * obs_dim + j * act_dim : obs_dim;
  }
};

CriticLayout critic_layout(const MaddpgConfig& config);

// Per-agent arrays that outlive one task: results a later phase reads, block gradients, per-block
// sums. Sized for the whole minibatch.
// What a network's optimizer step reports: the gradient norm (before clipping) and whether the
// updated parameters are finite.
struct StepOutcome {
  double grad_norm = 0.0;
  bool weights_finite = true;
};

struct AgentWork {
  nn::Matrix<float> target_action;  // batch x act_dim: action_scale * target actor_i(o'_i)
  nn::MlpWorkspace<float> act;      // act(): max_act_batch rows, forward only
  std::vector<float> critic_grad;   // num_blocks x critic params, then row 0 = the sum
  std::vector<float> actor_grad;
  std::vector<double> critic_loss;  // per block
  std::vector<double> actor_loss;
  std::vector<double> distance;  // per block: sum over j != i of ||mu_hat_i^j - mu_i||
  StepOutcome critic_step;
  StepOutcome actor_step;
  // matd3: the twin critic's block gradients, per-block losses and norm (else empty, 0).
  std::vector<float> twin_critic_grad;
  std::vector<double> twin_critic_loss;
  StepOutcome twin_critic_step;
  // Inferred mode, indexed by the approximated agent j (entry i unused).
  std::vector<nn::Matrix<float>> target_approx_action;  // batch x act_dim: target means (eq. 13)
  std::vector<std::vector<float>> approx_grad;
  std::vector<std::vector<double>> approx_loss;  // per block
  std::vector<StepOutcome> approx_step;
};

// Everything one (agent, block) task computes and consumes within itself: network activations and
// deltas and the critics' inputs, for one block of rows (row 0 .. n). One per worker thread
// (par::Executor::worker_index), so the memory an update streams through is a few hundred KiB per
// thread that stays in its L2 cache, instead of full-batch buffers of every agent and network
// (~18 MB for 4 agents, refetched from L3 by every update). All agents' networks of one role have
// the same shape, so one workspace per role serves every agent.
struct BlockScratch {
  nn::Matrix<float> critic_in;              // block x critic input: o, stored a
  nn::Matrix<float> critic_next_in;         // block x critic input: o', target a'
  nn::Matrix<float> actor_critic_in;        // block x critic input: o, a with a_i = mu_i(o_i)
  nn::Matrix<float> action_grad;            // block x act_dim: dLoss/da_i in the actor update
  nn::MlpWorkspace<float> critic;           // critic update (with backward)
  nn::MlpWorkspace<float> target_critic;    // forward only
  nn::MlpWorkspace<float> actor;            // actor update (with backward)
  nn::MlpWorkspace<float> critic_of_actor;  // critic in the actor update (with backward)
  nn::MlpWorkspace<float> target_actor;     // forward only
  nn::MlpWorkspace<float> approx;           // inferred: with backward
  nn::MlpWorkspace<float> target_approx;    // inferred: forward only

  // matd3: the twin target critic (forward only; the online twin reuses `critic` after Q_i^1's
  // backward).
  nn::MlpWorkspace<float> twin_target_critic;
  std::vector<float> target_value;  // block: the critic target y of each row

  // smoothness_weight > 0: the actor on the perturbed observations (with backward), those
  // observations, a(o) - a(o + eps) per row, and that pass's parameter gradient.
  nn::MlpWorkspace<float> smooth_actor;
  nn::Matrix<float> smooth_obs;   // block x obs_dim
  nn::Matrix<float> smooth_diff;  // block x act_dim
  std::vector<float> smooth_grad;
};

BlockScratch make_block_scratch(const MaddpgConfig& config, const CriticLayout& layout,
                                const MlpShape& actor, const MlpShape& critic,
                                const MlpShape& approx, KernelIsa isa);

// One array of per-block results an update spread over ranks exchanges: block b's bytes start
// at base + b * bytes_per_block.
struct ExchangedRows {
  std::byte* base;
  std::int64_t bytes_per_block;
};

struct Workspaces {
  KernelIsa isa = KernelIsa::baseline;  // of every network workspace (resolved)
  int batch = 0;
  int block = 0;
  std::int64_t num_blocks = 0;
  CriticLayout layout{};
  std::vector<AgentWork> agents;
  std::vector<std::pair<int, int>> approx_pairs;  // (i, j), j != i, inferred mode
  // One per worker thread. make_learner makes one; update() adds more for an executor with more
  // threads on its first call (the only allocation an update can make: at the warm-up).
  std::vector<BlockScratch> scratch;
  // Task synchronization of one update (update.cpp), reset at its start. Blocks finished per
  // network: 2 * num_agents + pairs.
  std::vector<std::atomic<std::int64_t>> blocks_done;
  // Per agent: 1 once critic i's optimizer step of this update is done.
  std::vector<std::atomic<int>> critic_stepped;
  // Per (agent j, block b), at j * num_blocks + b: target action a'_j of block b is 0 not
  // claimed, 1 being computed by the task that claimed it, 2 stored in target_action.
  std::vector<std::atomic<int>> target_action_state;
  // An update spread over ranks (update.cpp): the arrays of one exchange and its staging bytes,
  // sized on the first such update.
  std::vector<ExchangedRows> exchanged_rows;
  std::vector<std::int64_t> exchange_counts;
  std::vector<std::byte> exchange_mine;
  std::vector<std::byte> exchange_all;
  MlpShape actor_shape;
  MlpShape critic_shape;
  MlpShape approx_shape;
};

}  // namespace formation::maddpg
