// One MADDPG update of every agent (paper Algorithm 1, design.md §2).
//
// One parallel region (par::Executor::for_each_task_in_order) over a fixed list of tasks, each
// writing only its own slots, handed to free threads in list order:
//   critic (agent i, block b), i-major: critic loss eq. 11-12 (eq. 13) and its block gradient.
//       The target actions a'_j of block b it needs are computed by the first critic task that
//       asks for them (a claim per (j, b)); in inferred mode the task computes its own agent's
//       a'_i and the target means of agent i's approximations (eq. 13) itself.
//   actor (i, b): actor loss eq. 10 through critic i once critic i's optimizer step is done.
//   approximation (i, j != i, b), inferred mode only: the fit step of mu_hat_j^i.
// matd3 (MADDPG with TD3's changes) keeps this graph: critic (i, b) computes and backpropagates
// both critics Q_i^1, Q_i^2 of agent i on block b, on one target y = r + gamma (1 - terminal)
// min(Q_i^1', Q_i^2') whose next actions carry the smoothing noise (target_smoothing_noise), and
// critic i's step is both critics' steps. On an update without an actor step (steps_actors) the
// list has no actor tasks, and the critic steps leave the critic targets where they are (Polyak
// with tau 0: 1 * target + 0 * param); the approximation fits run on every update.
// The task that finishes a network's last block also runs the network's optimizer step: it sums
// the block gradients in the fixed tree (par::tree_reduce_range: the same order of additions as
// par::tree_reduce_rows), clips, takes the Adam step and Polyak-averages the target.
// A task waits (spins) only for results of tasks before it in the list, which free threads took
// before it and are running or have finished, so waiting cannot deadlock; the results and their
// bits do not depend on which thread computes what, the thread count or the backend. The waits:
//   - a claim of a'_j held by another task: it is computing it right now (claim, compute, mark
//     done, no wait in between);
//   - actor (i, b) for critic i's step (it reads the updated critic), and in inferred mode for
//     a'_j of block b (distance metric);
//   - the step of approximation (i, j) for critic i's step, which comes after every target mean
//     of (i, j) of this update: its Polyak must not change the target they read.
// A phase boundary costs only the dependent work's own wait, not a barrier of every thread.
//
// A task keeps everything it computes and consumes itself (activations, deltas, critic inputs)
// in its worker's BlockScratch (workspaces.h), rows 0 .. n of one block; only results read by
// other tasks or summed over blocks live in the per-agent AgentWork arrays.

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>

#include "formation/core/fastmath.h"
#include "formation/core/optimizer_kernels.h"
#include "formation/lib/maddpg/maddpg.h"
#include "gaussian_tail.h"
#include "workspaces.h"

namespace formation::maddpg {

namespace {

// Copies `cols` columns of `n` rows starting at `row`.
void copy_cols(const float* src, std::int64_t src_ld, int src_col, float* dst, std::int64_t dst_ld,
               int dst_col, int cols, std::int64_t row, std::int64_t n) {
  for (int c = 0; c < cols; ++c) {
    const float* s = src + (src_col + c) * src_ld + row;
    float* d = dst + (dst_col + c) * dst_ld + row;
    for (std::int64_t k = 0; k < n; ++k) d[k] = s[k];
  }
}

// Spins until flag == value: a few pauses, then yields (the machine may have more runnable
// threads than cores, and the awaited task may be one of them).
void wait_for(const std::atomic<int>& flag, int value) {
  for (int spins = 0; flag.load(std::memory_order_acquire) != value; ++spins) {
    if (spins < 64) {
#if defined(__x86_64__) || defined(__i386__)
      __builtin_ia32_pause();
#endif
    } else {
      std::this_thread::yield();
    }
  }
}

double tree_sum(const std::vector<double>& v) {
  return par::detail::bisection_sum<double>(
      0, static_cast<std::int64_t>(v.size()),
      [&](std::int64_t b) { return v[static_cast<std::size_t>(b)]; });
}

// Whether every value is finite: the largest magnitude's bits below the exponent's all-ones
// pattern (inf, NaN). Integer max over the bits, which vectorizes: a pass over the just-updated
// parameters (still in cache) that costs little next to the gradient.
bool all_finite(const float* v, std::int64_t n) {
  std::uint32_t largest = 0;
  for (std::int64_t k = 0; k < n; ++k) {
    std::uint32_t bits = 0;
    std::memcpy(&bits, v + k, sizeof bits);
    largest = std::max(largest, bits & 0x7FFFFFFFU);
  }
  return largest < 0x7F800000U;
}

// The minibatch gradient (the block gradients summed into row 0 in par::tree_reduce_range's
// tree), its norm, clip, Adam, then Polyak of the target: one task per network, so the whole
// optimizer step costs no extra parallel region. Two passes on kernel path `isa` (the learner's,
// core/optimizer_kernels.h): the block sum with the norm's sum of squares, then clipping, Adam and
// Polyak; the same bits on every path.
// Returns the gradient norm and whether the updated parameters are finite (the Adam step of a
// finite gradient can still overflow). The target is a convex combination of finite parameters
// and its own finite values, so it needs no check of its own.
StepOutcome reduce_and_step(TrainedNet& net, float* block_grads, std::int64_t num_blocks, float lr,
                            float clip, float tau, KernelIsa isa) {
  const auto n = static_cast<std::int64_t>(net.params.size());
  const double norm =
      std::sqrt(optimizer_kernels(isa).sum_rows_and_squares(block_grads, n, n, num_blocks));
  nn::AdamConfig adam;
  adam.lr = lr;
  nn::scaled_adam_polyak_step(adam, net.adam, net.params.data(), block_grads, n,
                              nn::clip_scale(norm, static_cast<double>(clip)), net.target.data(),
                              tau, isa);
  return {norm, all_finite(net.params.data(), n)};
}

// The first network of the update, in the order critic i, twin_critic i, actor i (when the
// actors stepped) for each agent i, then the approximations i->j, whose loss sum, gradient norm
// or updated weights are not finite (a NaN or inf anywhere in a sum or a norm makes it
// non-finite), into metrics. Runs after the parallel region: the tasks only record.
void find_non_finite(const MaddpgLearner& learner, bool actor_step, UpdateMetrics& metrics) {
  const Workspaces& work = *learner.work;
  // The network's name is built only for the one reported (no string work on a healthy update).
  const auto check = [&](const char* role, int i, int j, const std::vector<double>& block_losses,
                         const StepOutcome& step) {
    if (!metrics.non_finite_network.empty()) return;
    const char* quantity = !std::isfinite(tree_sum(block_losses)) ? "loss"
                           : !std::isfinite(step.grad_norm)       ? "gradient"
                           : !step.weights_finite                 ? "weights"
                                                                  : nullptr;
    if (quantity == nullptr) return;
    metrics.non_finite_network =
        std::string(role) + " " + std::to_string(i) + (j >= 0 ? "->" + std::to_string(j) : "");
    metrics.non_finite_quantity = quantity;
  };
  const bool twin = learner.config.algo == Algo::matd3;
  for (int i = 0; i < learner.config.num_agents; ++i) {
    const AgentWork& w = work.agents[static_cast<std::size_t>(i)];
    check("critic", i, -1, w.critic_loss, w.critic_step);
    if (twin) check("twin_critic", i, -1, w.twin_critic_loss, w.twin_critic_step);
    if (actor_step) check("actor", i, -1, w.actor_loss, w.actor_step);
  }
  for (const auto& [i, j] : work.approx_pairs) {
    const AgentWork& w = work.agents[static_cast<std::size_t>(i)];
    check("approx", i, j, w.approx_loss[static_cast<std::size_t>(j)],
          w.approx_step[static_cast<std::size_t>(j)]);
  }
}

}  // namespace

UpdateMetrics update(MaddpgLearner& learner, const par::Executor& executor, const MinibatchView& mb,
                     const par::RankGroup* ranks) {
  const MaddpgConfig& config = learner.config;
  Workspaces& work = *learner.work;
  if (mb.batch != config.batch_size || mb.ld < mb.batch || mb.obs == nullptr || mb.act == nullptr ||
      mb.reward == nullptr || mb.next_obs == nullptr || mb.terminal == nullptr) {
    throw std::invalid_argument("maddpg.update: minibatch of " + std::to_string(mb.batch) +
                                " rows (ld " + std::to_string(mb.ld) +
                                ") does not match batch_size " + std::to_string(config.batch_size) +
                                " or has a null array");
  }
  const int n_agents = config.num_agents;
  const int od = config.obs_dim;
  const int ad = config.act_dim;
  const std::int64_t ld = mb.ld;
  const std::int64_t batch = mb.batch;
  const std::int64_t block = work.block;
  const std::int64_t nb = work.num_blocks;
  const CriticLayout& layout = work.layout;
  const bool inferred = config.policy_knowledge == PolicyKnowledge::inferred;
  const float scale = config.action_scale;
  const auto inv_batch = static_cast<float>(1.0 / static_cast<double>(batch));
  const auto num_pairs = static_cast<std::int64_t>(work.approx_pairs.size());
  const auto block_rows = [&](std::int64_t b) {
    return std::pair<std::int64_t, std::int64_t>{b * block, std::min(block, batch - b * block)};
  };
  const auto obs_of = [&](const float* base, int agent, std::int64_t row, std::int64_t n) {
    return nn::const_rows(base + static_cast<std::int64_t>(agent) * od * ld, ld, row, n, od);
  };

  // Per-worker scratch (workspaces.h): grown here once for an executor with more threads.
  while (work.scratch.size() < static_cast<std::size_t>(executor.threads())) {
    work.scratch.push_back(make_block_scratch(config, layout, work.actor_shape, work.critic_shape,
                                              work.approx_shape, work.isa));
  }
  // worker_index() < threads() <= scratch.size(). Nothing in a task throws: a task that ended
  // early would leave the tasks waiting for it spinning.
  const auto scratch = [&]() -> BlockScratch& {
    return work.scratch[static_cast<std::size_t>(executor.worker_index())];
  };

  // Per-task synchronization (workspaces.h), reset before the region starts (its fork
  // publishes the stores). Blocks done per network: critic i, actor n_agents + i, pair
  // 2 n_agents + p.
  for (auto& done : work.blocks_done) done.store(0, std::memory_order_relaxed);
  for (auto& ready : work.critic_stepped) ready.store(0, std::memory_order_relaxed);
  for (auto& state : work.target_action_state) state.store(0, std::memory_order_relaxed);
  const auto finishes_network = [&](std::int64_t counter) {
    return work.blocks_done[static_cast<std::size_t>(counter)].fetch_add(
               1, std::memory_order_acq_rel) +
               1 ==
           nb;
  };
  const auto critic_stepped = [&](int i) -> std::atomic<int>& {
    return work.critic_stepped[static_cast<std::size_t>(i)];
  };
  const auto target_action_state = [&](int j, std::int64_t b) -> std::atomic<int>& {
    return work.target_action_state[static_cast<std::size_t>(j * nb + b)];
  };

  const bool own_fit_samples = mb.approx_obs != nullptr && mb.approx_act != nullptr;
  if (own_fit_samples && mb.approx_ld < batch) {
    throw std::invalid_argument("maddpg.update: approximation samples have leading dimension " +
                                std::to_string(mb.approx_ld) + " < batch " + std::to_string(batch));
  }
  const float* fit_obs = own_fit_samples ? mb.approx_obs : mb.obs;
  const float* fit_act = own_fit_samples ? mb.approx_act : mb.act;
  const std::int64_t fit_ld = own_fit_samples ? mb.approx_ld : ld;
  const float lr_factor = learning_rate_factor(config, learner.update_count);
  const float std_min = config.approx_std_min;
  const float std_half_range = 0.5F * (config.approx_std_max - config.approx_std_min);
  const float lambda = config.entropy_lambda;
  const bool censored = config.approx_censored;
  const double half_log_2pi = 0.5 * std::log(2.0 * 3.14159265358979323846);
  const float gamma = config.gamma;
  const bool local_critics = !layout.centralized;
  // Spread over ranks, the optimizer steps run between phases (below), not in the tasks.
  const bool spread = ranks != nullptr && ranks->size() > 1;
  // matd3: twin critics, target-policy smoothing, and the actors (with the Polyak of the actor
  // and critic targets, as TD3) only every policy_delay-th update. Always an actor step for
  // maddpg and ddpg, whose bits this leaves as they were.
  const bool twin = config.algo == Algo::matd3;
  const bool smoothing = twin && config.target_noise_std > 0.0F;
  const bool smoothness = config.smoothness_weight > 0.0F;
  const bool actor_step = steps_actors(config, learner.update_count);
  const float critic_tau = actor_step ? config.tau : 0.0F;
  const auto step_critics = [&](int i) {
    const auto si = static_cast<std::size_t>(i);
    AgentWork& w = work.agents[si];
    const float lr = lr_factor * config.lr_critic;
    w.critic_step = reduce_and_step(learner.agents[si].critic, w.critic_grad.data(), nb, lr,
                                    config.grad_clip, critic_tau, work.isa);
    if (twin) {
      w.twin_critic_step =
          reduce_and_step(learner.agents[si].twin_critic, w.twin_critic_grad.data(), nb, lr,
                          config.grad_clip, critic_tau, work.isa);
    }
  };

  // a'_j = action_scale * target actor_j(o'_j) on block b, into agent j's target_action rows,
  // by the task that claims (j, b) (state 0 free -> 1 being computed -> 2 done). A claim may be
  // awaited by a task earlier in the list than the claimer, which is safe only because nothing
  // between claim and publish waits: keep it so.
  const auto claim_target_action = [&](int j, std::int64_t b, BlockScratch& s) {
    std::atomic<int>& state = target_action_state(j, b);
    int expected = 0;
    if (state.load(std::memory_order_relaxed) != 0 ||
        !state.compare_exchange_strong(expected, 1, std::memory_order_relaxed)) {
      return;
    }
    const auto [row, n] = block_rows(b);
    const TrainedNet& actor = learner.agents[static_cast<std::size_t>(j)].actor;
    nn::mlp_forward<float>(actor.shape, actor.target.data(), obs_of(mb.next_obs, j, row, n),
                           s.target_actor, 0);
    nn::rows(work.agents[static_cast<std::size_t>(j)].target_action, row, n) =
        scale * nn::output_rows(s.target_actor, 0, n);
    state.store(2, std::memory_order_release);
  };

  // ---- critic (i, b): eq. 11, 12 (eq. 13 in inferred mode)
  const auto critic_task = [&](int i, std::int64_t b, BlockScratch& s) {
    const auto [row, n] = block_rows(b);
    const auto si = static_cast<std::size_t>(i);
    AgentWork& w = work.agents[si];
    const TrainedNet& critic = learner.agents[si].critic;
    const std::int64_t cld = s.critic_in.rows();
    if (!local_critics) {
      // Every agent's a'_j (known) or only the own one (inferred: the others' come from the
      // approximations), starting at the own agent so that tasks of one block running at the
      // same time claim different ones; then wait for those another task is computing.
      for (int k = 0; k < n_agents; ++k) {
        const int j = (i + k) % n_agents;
        if (!inferred || j == i) claim_target_action(j, b, s);
      }
      for (int j = 0; j < n_agents; ++j) {
        if (!inferred || j == i) wait_for(target_action_state(j, b), 2);
      }
      if (inferred) {
        // Target means of agent i's approximations for a'_j (eq. 13), with the targets of
        // before this update (their Polyak waits for critic i's step).
        for (int j = 0; j < n_agents; ++j) {
          if (j == i) continue;
          const auto sj = static_cast<std::size_t>(j);
          const TrainedNet& net = learner.agents[si].approx[sj];
          nn::mlp_forward<float>(net.shape, net.target.data(), obs_of(mb.next_obs, j, row, n),
                                 s.target_approx, 0);
          nn::rows(w.target_approx_action[sj], row, n) =
              scale * nn::output_rows(s.target_approx, 0, n).leftCols(ad);
        }
      }
    }
    for (int j = 0; j < n_agents; ++j) {
      if (!layout.sees(i, j)) continue;
      copy_cols(mb.obs + row, ld, j * od, s.critic_in.data(), cld, layout.obs_col(i, j), od, 0, n);
      copy_cols(mb.act + row, ld, j * ad, s.critic_in.data(), cld, layout.act_col(i, j), ad, 0, n);
      copy_cols(mb.next_obs + row, ld, j * od, s.critic_next_in.data(), cld, layout.obs_col(i, j),
                od, 0, n);
      if (local_critics) {
        // Only the own target action: computed here, never stored.
        const TrainedNet& actor = learner.agents[si].actor;
        nn::mlp_forward<float>(actor.shape, actor.target.data(), obs_of(mb.next_obs, i, row, n),
                               s.target_actor, 0);
        nn::rows(s.critic_next_in, 0, n).middleCols(layout.act_col(i, i), ad) =
            scale * nn::output_rows(s.target_actor, 0, n);
        continue;
      }
      const nn::Matrix<float>& next_action =
          inferred && j != i ? w.target_approx_action[static_cast<std::size_t>(j)]
                             : work.agents[static_cast<std::size_t>(j)].target_action;
      copy_cols(next_action.data() + row, batch, 0, s.critic_next_in.data(), cld,
                layout.act_col(i, j), ad, 0, n);
    }
    if (smoothing) {
      // Every next action, known or inferred, the own one too: a'_j + clipped noise, clamped to
      // the action box. The noise is keyed by (row, j), so every critic i sees the same.
      std::array<float, 64> noise{};  // act_dim <= 64 (validate)
      for (int j = 0; j < n_agents; ++j) {
        const int col = layout.act_col(i, j);
        for (std::int64_t k = 0; k < n; ++k) {
          target_smoothing_noise(config, learner.update_count, j, row + k, noise);
          for (int c = 0; c < ad; ++c) {
            float& a = s.critic_next_in(k, col + c);
            a = std::clamp(a + noise[static_cast<std::size_t>(c)], -scale, scale);
          }
        }
      }
    }
    const nn::ConstMatrixView<float> next_in = nn::const_rows(s.critic_next_in, 0, n);
    nn::mlp_forward<float>(critic.shape, critic.target.data(), next_in, s.target_critic, 0);
    const nn::ConstMatrixView<float> q_next = nn::output_rows(s.target_critic, 0, n);
    const float* r = mb.reward + static_cast<std::int64_t>(i) * ld + row;
    const float* terminal = mb.terminal + row;
    const float* discount = mb.discount != nullptr ? mb.discount + row : nullptr;
    float* y = s.target_value.data();
    if (twin) {
      const TrainedNet& twin_critic = learner.agents[si].twin_critic;
      nn::mlp_forward<float>(twin_critic.shape, twin_critic.target.data(), next_in,
                             s.twin_target_critic, 0);
      const nn::ConstMatrixView<float> twin_q_next = nn::output_rows(s.twin_target_critic, 0, n);
      for (std::int64_t k = 0; k < n; ++k) {
        const float factor = discount != nullptr ? discount[k] : gamma;
        y[k] = r[k] + factor * (1.0F - terminal[k]) * std::min(q_next(k, 0), twin_q_next(k, 0));
      }
    } else {
      for (std::int64_t k = 0; k < n; ++k) {
        const float factor = discount != nullptr ? discount[k] : gamma;
        y[k] = r[k] + factor * (1.0F - terminal[k]) * q_next(k, 0);
      }
    }
    // Loss and block gradient of one critic against y (Q_i^1, then matd3's Q_i^2 in the same
    // workspace).
    const nn::ConstMatrixView<float> x = nn::const_rows(s.critic_in, 0, n);
    // A copy of the block's row count: Clang 14 cannot capture a structured binding.
    const std::int64_t rows = n;
    const auto fit_critic = [&](const TrainedNet& net, std::vector<float>& grad,
                                std::vector<double>& block_loss) {
      nn::mlp_forward<float>(net.shape, net.params.data(), x, s.critic, 0);
      const nn::ConstMatrixView<float> q = nn::output_rows(s.critic, 0, rows);
      nn::MatrixView<float> delta = nn::output_grad_rows(s.critic, 0, rows);
      double loss = 0.0;
      for (std::int64_t k = 0; k < rows; ++k) {
        const float diff = q(k, 0) - y[k];
        loss += static_cast<double>(diff * diff);
        delta(k, 0) = 2.0F * diff * inv_batch;
      }
      block_loss[static_cast<std::size_t>(b)] = loss;
      nn::mlp_backward<float>(net.shape, net.params.data(), x, s.critic, 0, rows,
                              grad.data() + b * static_cast<std::int64_t>(net.params.size()));
    };
    fit_critic(critic, w.critic_grad, w.critic_loss);
    if (twin) fit_critic(learner.agents[si].twin_critic, w.twin_critic_grad, w.twin_critic_loss);
    if (!spread && finishes_network(i)) {
      step_critics(i);
      critic_stepped(i).store(1, std::memory_order_release);
    }
  };

  // ---- actor (i, b): eq. 10 through the updated critic i
  const auto actor_task = [&](int i, std::int64_t b, BlockScratch& s) {
    const auto [row, n] = block_rows(b);
    const auto si = static_cast<std::size_t>(i);
    AgentWork& w = work.agents[si];
    const TrainedNet& actor = learner.agents[si].actor;
    const TrainedNet& critic = learner.agents[si].critic;
    const nn::ConstMatrixView<float> x = obs_of(mb.obs, i, row, n);
    nn::mlp_forward<float>(actor.shape, actor.params.data(), x, s.actor, 0);
    const nn::ConstMatrixView<float> mu = nn::output_rows(s.actor, 0, n);
    const int own_col = layout.act_col(i, i);
    // Critic input (o, a) as in the critic task, with a_i = mu_i(o_i).
    const std::int64_t cld = s.actor_critic_in.rows();
    for (int j = 0; j < n_agents; ++j) {
      if (!layout.sees(i, j)) continue;
      copy_cols(mb.obs + row, ld, j * od, s.actor_critic_in.data(), cld, layout.obs_col(i, j), od,
                0, n);
      if (j != i) {
        copy_cols(mb.act + row, ld, j * ad, s.actor_critic_in.data(), cld, layout.act_col(i, j), ad,
                  0, n);
      }
    }
    nn::MatrixView<float> xa = nn::rows(s.actor_critic_in, 0, n);
    xa.middleCols(own_col, ad) = scale * mu;
    const nn::ConstMatrixView<float> xa_const = nn::const_rows(s.actor_critic_in, 0, n);
    wait_for(critic_stepped(i), 1);
    nn::mlp_forward<float>(critic.shape, critic.params.data(), xa_const, s.critic_of_actor, 0);
    const nn::ConstMatrixView<float> q = nn::output_rows(s.critic_of_actor, 0, n);
    double loss = 0.0;
    for (std::int64_t k = 0; k < n; ++k) loss -= static_cast<double>(q(k, 0));
    w.actor_loss[static_cast<std::size_t>(b)] = loss;
    nn::output_grad_rows(s.critic_of_actor, 0, n).setConstant(-inv_batch);
    nn::MatrixView<float> action_grad = nn::rows(s.action_grad, 0, n);
    nn::mlp_backward<float>(critic.shape, critic.params.data(), xa_const, s.critic_of_actor, 0, n,
                            nullptr, &action_grad, own_col);
    if (inferred) {
      // How far agent i's inferred next actions of the others (the target means that entered
      // its critic target, eq. 13) are from their target actors' actions, on this block.
      double distance = 0.0;
      for (int j = 0; j < n_agents; ++j) {
        if (j == i || !layout.sees(i, j)) continue;
        wait_for(target_action_state(j, b), 2);
        const nn::Matrix<float>& inferred_next =
            w.target_approx_action[static_cast<std::size_t>(j)];
        const nn::Matrix<float>& true_next = work.agents[static_cast<std::size_t>(j)].target_action;
        for (std::int64_t k = 0; k < n; ++k) {
          float sq = 0.0F;
          for (int c = 0; c < ad; ++c) {
            const float diff = inferred_next(row + k, c) - true_next(row + k, c);
            sq += diff * diff;
          }
          distance += static_cast<double>(std::sqrt(sq));
        }
      }
      w.distance[static_cast<std::size_t>(b)] = distance;
    }
    nn::output_grad_rows(s.actor, 0, n) = scale * action_grad;
    float* block_grad = w.actor_grad.data() + b * static_cast<std::int64_t>(actor.params.size());
    if (smoothness) {
      // The smoothness term on the actions a = scale * mu: d/dmu(o) of
      // weight/batch * ||a(o) - a(o + eps)||^2 is +g, d/dmu(o + eps) is -g, with
      // g = 2 weight scale^2 / batch * (mu(o) - mu(o + eps)).
      std::array<float, 4096> noise{};
      for (std::int64_t k = 0; k < n; ++k) {
        smoothness_noise(config, learner.update_count, i, row + k,
                         std::span<float>(noise.data(), static_cast<std::size_t>(od)));
        for (int c = 0; c < od; ++c) {
          s.smooth_obs(k, c) = x(k, c) + noise[static_cast<std::size_t>(c)];
        }
      }
      const nn::ConstMatrixView<float> x_smooth = nn::const_rows(s.smooth_obs, 0, n);
      nn::mlp_forward<float>(actor.shape, actor.params.data(), x_smooth, s.smooth_actor, 0);
      const float g = 2.0F * config.smoothness_weight * scale * scale * inv_batch;
      nn::rows(s.smooth_diff, 0, n) = g * (mu - nn::output_rows(s.smooth_actor, 0, n));
      nn::output_grad_rows(s.actor, 0, n) += nn::rows(s.smooth_diff, 0, n);
      nn::output_grad_rows(s.smooth_actor, 0, n) = -nn::rows(s.smooth_diff, 0, n);
      nn::mlp_backward<float>(actor.shape, actor.params.data(), x_smooth, s.smooth_actor, 0, n,
                              s.smooth_grad.data());
    }
    nn::mlp_backward<float>(actor.shape, actor.params.data(), x, s.actor, 0, n, block_grad);
    if (smoothness) {
      for (std::size_t p = 0; p < s.smooth_grad.size(); ++p) block_grad[p] += s.smooth_grad[p];
    }
    if (!spread && finishes_network(n_agents + i)) {
      w.actor_step =
          reduce_and_step(learner.agents[si].actor, w.actor_grad.data(), nb,
                          lr_factor * config.lr_actor, config.grad_clip, config.tau, work.isa);
    }
  };

  // ---- approximation (i, j, b): one fit step of mu_hat_j^i, -log N(a_j | mean, std) - lambda H
  // (with approx_censored, -log P(beyond the bound) for an action on the action box's bound)
  const auto approx_task = [&](std::int64_t p, std::int64_t b, BlockScratch& s) {
    const auto [i, j] = work.approx_pairs[static_cast<std::size_t>(p)];
    const auto [row, n] = block_rows(b);
    const auto si = static_cast<std::size_t>(i);
    const auto sj = static_cast<std::size_t>(j);
    const TrainedNet& net = learner.agents[si].approx[sj];
    AgentWork& w = work.agents[si];
    nn::MlpWorkspace<float>& ws = s.approx;
    // Fitted to the latest samples when the trainer provides them (MinibatchView::approx_obs).
    const nn::ConstMatrixView<float> x =
        nn::const_rows(fit_obs + static_cast<std::int64_t>(j) * od * fit_ld, fit_ld, row, n, od);
    nn::mlp_forward<float>(net.shape, net.params.data(), x, ws, 0);
    // The tanh head (its derivative 1 - t^2 is applied by mlp_backward).
    const nn::ConstMatrixView<float> head = nn::output_rows(ws, 0, n);
    nn::MatrixView<float> delta = nn::output_grad_rows(ws, 0, n);
    double loss = 0.0;
    for (int c = 0; c < ad; ++c) {
      const float* a = fit_act + (static_cast<std::int64_t>(j) * ad + c) * fit_ld + row;
      for (std::int64_t k = 0; k < n; ++k) {
        const float tm = head(k, c);
        const float ts = head(k, ad + c);
        const float mean = scale * tm;
        const float sigma = std_min + std_half_range * (ts + 1.0F);
        const float inv_sigma = 1.0F / sigma;
        const float log_sigma = fastmath::log(sigma);
        const float side = a[k] >= scale ? 1.0F : (a[k] <= -scale ? -1.0F : 0.0F);
        if (censored && side != 0.0F) {
          // -log Q(z), z = (scale - side mean) / sigma >= 0: the mass beyond the bound.
          const float z = (scale - side * mean) * inv_sigma;
          const GaussianTail tail = gaussian_tail(z);
          // Minus the 1/2 log 2 pi the metric below adds back for every sample.
          loss += static_cast<double>(tail.neg_log - lambda * log_sigma) - half_log_2pi;
          delta(k, c) = -(side * tail.slope * inv_sigma) * inv_batch * scale;
          delta(k, ad + c) = (-tail.slope * z - lambda) * inv_sigma * inv_batch * std_half_range;
          continue;
        }
        const float u = (a[k] - mean) * inv_sigma;
        loss += static_cast<double>(0.5F * u * u + (1.0F - lambda) * log_sigma);
        delta(k, c) = -(u * inv_sigma) * inv_batch * scale;
        delta(k, ad + c) = (1.0F - u * u - lambda) * inv_sigma * inv_batch * std_half_range;
      }
    }
    w.approx_loss[sj][static_cast<std::size_t>(b)] = loss;
    nn::mlp_backward<float>(
        net.shape, net.params.data(), x, ws, 0, n,
        w.approx_grad[sj].data() + b * static_cast<std::int64_t>(net.params.size()));
    if (!spread && finishes_network(2 * n_agents + p)) {
      // Critic i's step comes after every critic (i, b) task, so after every target mean of
      // (i, j) this update: only then may the Polyak move the target.
      wait_for(critic_stepped(i), 1);
      w.approx_step[sj] =
          reduce_and_step(learner.agents[si].approx[sj], w.approx_grad[sj].data(), nb,
                          lr_factor * config.lr_approx, config.grad_clip, config.tau, work.isa);
    }
  };

  // ---- spread over ranks: two phases, each followed by an exchange of the block results
  // (gradients, losses, distances) and the optimizer steps. Every rank runs the tasks of its own
  // blocks only; after the exchange every rank holds every block's results, byte for byte what
  // one process computes, and runs the same optimizer steps on them. The phases are one valid
  // order of the dependencies listed at the top, so the bits are those of one process.
  const auto update_phases_over_ranks = [&] {
    const int num_ranks = ranks->size();
    const par::BlockRange mine = par::block_range_of_rank(nb, ranks->rank(), num_ranks);
    const std::int64_t own = mine.size();
    std::vector<ExchangedRows>& rows = work.exchanged_rows;
    const auto add_rows = [&](void* base, std::size_t bytes_per_block) {
      rows.push_back({static_cast<std::byte*>(base), static_cast<std::int64_t>(bytes_per_block)});
    };
    const auto exchange = [&] {
      std::int64_t per_block = 0;
      for (const ExchangedRows& r : rows) per_block += r.bytes_per_block;
      work.exchange_counts.resize(static_cast<std::size_t>(num_ranks));
      for (int r = 0; r < num_ranks; ++r) {
        work.exchange_counts[static_cast<std::size_t>(r)] =
            par::block_range_of_rank(nb, r, num_ranks).size() * per_block;
      }
      work.exchange_mine.resize(static_cast<std::size_t>(own * per_block));
      work.exchange_all.resize(static_cast<std::size_t>(nb * per_block));
      std::byte* to = work.exchange_mine.data();
      for (const ExchangedRows& r : rows) {
        const std::int64_t n = own * r.bytes_per_block;
        if (n > 0)
          std::memcpy(to, r.base + mine.begin * r.bytes_per_block, static_cast<std::size_t>(n));
        to += n;
      }
      ranks->allgather(work.exchange_mine, work.exchange_all, work.exchange_counts);
      const std::byte* from = work.exchange_all.data();
      for (int rank = 0; rank < num_ranks; ++rank) {
        const par::BlockRange theirs = par::block_range_of_rank(nb, rank, num_ranks);
        for (const ExchangedRows& r : rows) {
          const std::int64_t n = theirs.size() * r.bytes_per_block;
          if (n > 0) {
            std::memcpy(r.base + theirs.begin * r.bytes_per_block, from,
                        static_cast<std::size_t>(n));
          }
          from += n;
        }
      }
      rows.clear();
    };
    const auto own_tasks = [&](std::int64_t networks, const auto& task) {
      if (own == 0) return;
      executor.for_each_task_in_order(networks * own, [&](std::int64_t t) noexcept {
        task(t / own, mine.begin + t % own, scratch());
      });
    };

    // Phase 1: critics and approximations (an approximation task reads only its own network's
    // parameters and the fit samples; its step moves the target the critic tasks read, so it
    // comes after all of them, here after the exchange).
    own_tasks(n_agents + num_pairs, [&](std::int64_t net, std::int64_t b, BlockScratch& s) {
      if (net < n_agents) {
        critic_task(static_cast<int>(net), b, s);
      } else {
        approx_task(net - n_agents, b, s);
      }
    });
    for (int i = 0; i < n_agents; ++i) {
      AgentWork& w = work.agents[static_cast<std::size_t>(i)];
      add_rows(w.critic_grad.data(),
               learner.agents[static_cast<std::size_t>(i)].critic.params.size() * sizeof(float));
      add_rows(w.critic_loss.data(), sizeof(double));
      if (twin) {
        add_rows(
            w.twin_critic_grad.data(),
            learner.agents[static_cast<std::size_t>(i)].twin_critic.params.size() * sizeof(float));
        add_rows(w.twin_critic_loss.data(), sizeof(double));
      }
    }
    for (const auto& [i, j] : work.approx_pairs) {
      AgentWork& w = work.agents[static_cast<std::size_t>(i)];
      add_rows(w.approx_grad[static_cast<std::size_t>(j)].data(),
               learner.agents[static_cast<std::size_t>(i)]
                       .approx[static_cast<std::size_t>(j)]
                       .params.size() *
                   sizeof(float));
      add_rows(w.approx_loss[static_cast<std::size_t>(j)].data(), sizeof(double));
    }
    exchange();
    executor.for_each_block(n_agents + num_pairs, [&](std::int64_t net) {
      if (net < n_agents) {
        step_critics(static_cast<int>(net));
        critic_stepped(static_cast<int>(net)).store(1, std::memory_order_release);
        return;
      }
      const auto [i, j] = work.approx_pairs[static_cast<std::size_t>(net - n_agents)];
      const auto si = static_cast<std::size_t>(i);
      const auto sj = static_cast<std::size_t>(j);
      work.agents[si].approx_step[sj] =
          reduce_and_step(learner.agents[si].approx[sj], work.agents[si].approx_grad[sj].data(), nb,
                          lr_factor * config.lr_approx, config.grad_clip, config.tau, work.isa);
    });

    // Phase 2: actors, through the stepped critics (matd3: not on every update).
    if (!actor_step) return;
    own_tasks(n_agents, [&](std::int64_t i, std::int64_t b, BlockScratch& s) {
      actor_task(static_cast<int>(i), b, s);
    });
    for (int i = 0; i < n_agents; ++i) {
      AgentWork& w = work.agents[static_cast<std::size_t>(i)];
      add_rows(w.actor_grad.data(),
               learner.agents[static_cast<std::size_t>(i)].actor.params.size() * sizeof(float));
      add_rows(w.actor_loss.data(), sizeof(double));
      if (inferred) add_rows(w.distance.data(), sizeof(double));
    }
    exchange();
    executor.for_each_block(n_agents, [&](std::int64_t i) {
      const auto si = static_cast<std::size_t>(i);
      work.agents[si].actor_step =
          reduce_and_step(learner.agents[si].actor, work.agents[si].actor_grad.data(), nb,
                          lr_factor * config.lr_actor, config.grad_clip, config.tau, work.isa);
    });
  };

  // The task list: critics, actors (none on an update without an actor step), approximations,
  // each network's blocks consecutive (a network finishes early and its step overlaps with later
  // tasks; the small approximation tasks last keep the region's tail short).
  const std::int64_t agent_tasks = n_agents * nb;
  const std::int64_t actor_tasks = actor_step ? agent_tasks : 0;
  const std::int64_t first_approx_task = agent_tasks + actor_tasks;
  // noexcept: a task that threw would leave the tasks waiting for it spinning (TBB cancels the
  // region, the waiters never see the flag); terminating names the exception instead.
  if (!spread) {
    executor.for_each_task_in_order(
        first_approx_task + num_pairs * nb, [&](std::int64_t task) noexcept {
          BlockScratch& s = scratch();
          if (task < agent_tasks) {
            critic_task(static_cast<int>(task / nb), task % nb, s);
          } else if (task < first_approx_task) {
            actor_task(static_cast<int>((task - agent_tasks) / nb), (task - agent_tasks) % nb, s);
          } else {
            approx_task((task - first_approx_task) / nb, (task - first_approx_task) % nb, s);
          }
        });
  } else {
    update_phases_over_ranks();
  }

  double approx_loss = 0.0;
  if (inferred && num_pairs > 0) {
    for (const auto& [i, j] : work.approx_pairs) {
      approx_loss += tree_sum(
          work.agents[static_cast<std::size_t>(i)].approx_loss[static_cast<std::size_t>(j)]);
    }
    const double log_2pi = std::log(2.0 * 3.14159265358979323846);
    approx_loss = approx_loss / static_cast<double>(batch * num_pairs) +
                  ad * (0.5 * log_2pi - static_cast<double>(lambda) * 0.5 * (1.0 + log_2pi));
  }

  // ---- metrics
  UpdateMetrics metrics;
  double distance = 0.0;
  for (int i = 0; i < n_agents; ++i) {
    const auto si = static_cast<std::size_t>(i);
    const AgentWork& w = work.agents[si];
    AgentMetrics& am = learner.agent_metrics[si];
    if (twin) {
      am.critic_loss = 0.5 * (tree_sum(w.critic_loss) + tree_sum(w.twin_critic_loss)) /
                       static_cast<double>(batch);
      am.critic_grad_norm = 0.5 * (w.critic_step.grad_norm + w.twin_critic_step.grad_norm);
    } else {
      am.critic_loss = tree_sum(w.critic_loss) / static_cast<double>(batch);
      am.critic_grad_norm = w.critic_step.grad_norm;
    }
    am.actor_loss = tree_sum(w.actor_loss) / static_cast<double>(batch);
    am.actor_grad_norm = w.actor_step.grad_norm;
    metrics.critic_loss += am.critic_loss / n_agents;
    metrics.actor_loss += am.actor_loss / n_agents;
    metrics.critic_grad_norm += am.critic_grad_norm / n_agents;
    metrics.actor_grad_norm += am.actor_grad_norm / n_agents;
    if (inferred) distance += tree_sum(w.distance);
  }
  if (inferred && num_pairs > 0) {
    metrics.approx_loss = approx_loss;
    metrics.approx_distance = distance / static_cast<double>(batch * num_pairs);
  }
  find_non_finite(learner, actor_step, metrics);
  learner.update_count += 1;
  return metrics;
}

}  // namespace formation::maddpg
