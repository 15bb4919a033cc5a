// One MADDPG update of every agent (paper Algorithm 1, design.md §2).
//
// Phases, each one parallel region over independent tasks that write only their own slots:
//   1. target actions a'_j for every (agent, block); in inferred mode also the approximation
//      step of every (i, j != i, block) and its target means, written into agent i's x'.
//   2. reduce + Adam of the approximations.
//   3. critic loss eq. 11-12 and its gradient per (agent, block); reduce; clip + Adam.
//   4. actor loss eq. 10 (through the updated critic) per (agent, block); reduce; clip + Adam.
//   5. Polyak averaging per (agent, network).
// Gradients are block sums reduced in the fixed tree (par::tree_reduce_range on fixed chunks of
// parameters), so the result does not depend on the thread count or backend.
#include <cmath>
#include <stdexcept>
#include <string>

#include "formation/core/fastmath.h"
#include "formation/lib/maddpg/maddpg.h"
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

double tree_sum(const std::vector<double>& v) {
  return par::detail::bisection_sum<double>(
      0, static_cast<std::int64_t>(v.size()),
      [&](std::int64_t b) { return v[static_cast<std::size_t>(b)]; });
}

void reduce_chunks(const par::Executor& executor, const std::vector<ReduceChunk>& chunks,
                   std::int64_t num_blocks) {
  executor.for_each_block(static_cast<std::int64_t>(chunks.size()), [&](std::int64_t t) {
    const ReduceChunk& ch = chunks[static_cast<std::size_t>(t)];
    par::tree_reduce_range(ch.partials + ch.first, ch.stride, ch.count, 0, num_blocks);
  });
}

// Clip + Adam on the reduced gradient (row 0 of the block buffer). Returns the gradient norm.
double optimize(TrainedNet& net, float* grad, float lr, float clip) {
  const auto n = static_cast<std::int64_t>(net.params.size());
  const double norm = nn::clip_grad_norm(grad, n, static_cast<double>(clip));
  nn::AdamConfig adam;
  adam.lr = lr;
  nn::adam_step(adam, net.adam, net.params.data(), grad, n);
  return norm;
}

}  // namespace

UpdateMetrics update(MaddpgLearner& learner, const par::Executor& executor,
                     const MinibatchView& mb) {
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

  // ---- 1. target actions and the approximation step -------------------------------------------
  const float std_min = config.approx_std_min;
  const float std_half_range = 0.5F * (config.approx_std_max - config.approx_std_min);
  const float lambda = config.entropy_lambda;
  executor.for_each_block(n_agents * nb + num_pairs * nb, [&](std::int64_t task) {
    if (task < n_agents * nb) {
      const auto j = static_cast<int>(task / nb);
      const auto [row, n] = block_rows(task % nb);
      const TrainedNet& actor = learner.agents[static_cast<std::size_t>(j)].actor;
      AgentWork& w = work.agents[static_cast<std::size_t>(j)];
      nn::mlp_forward<float>(actor.shape, actor.target.data(), obs_of(mb.next_obs, j, row, n),
                             w.target_actor, row);
      nn::rows(w.target_action, row, n) = scale * nn::output_rows(w.target_actor, row, n);
      return;
    }
    const std::int64_t t = task - n_agents * nb;
    const auto [i, j] = work.approx_pairs[static_cast<std::size_t>(t / nb)];
    const std::int64_t b = t % nb;
    const auto [row, n] = block_rows(b);
    const auto si = static_cast<std::size_t>(i);
    const auto sj = static_cast<std::size_t>(j);
    const TrainedNet& net = learner.agents[si].approx[sj];
    AgentWork& w = work.agents[si];
    nn::MlpWorkspace<float>& ws = w.approx[sj];
    const nn::ConstMatrixView<float> x = obs_of(mb.obs, j, row, n);
    nn::mlp_forward<float>(net.shape, net.params.data(), x, ws, row);
    nn::MatrixView<float> head = nn::rows(w.approx_head[sj], row, n);
    head.array() = nn::output_rows(ws, row, n).array().tanh();
    nn::MatrixView<float> delta = nn::output_grad_rows(ws, row, n);
    double loss = 0.0;
    for (int c = 0; c < ad; ++c) {
      const float* a = mb.act + (static_cast<std::int64_t>(j) * ad + c) * ld + row;
      for (std::int64_t k = 0; k < n; ++k) {
        const float tm = head(k, c);
        const float ts = head(k, ad + c);
        const float mean = scale * tm;
        const float sigma = std_min + std_half_range * (ts + 1.0F);
        const float inv_sigma = 1.0F / sigma;
        const float u = (a[k] - mean) * inv_sigma;
        const float log_sigma = fastmath::log(sigma);
        loss += static_cast<double>(0.5F * u * u + (1.0F - lambda) * log_sigma);
        delta(k, c) = -(u * inv_sigma) * inv_batch * scale * (1.0F - tm * tm);
        delta(k, ad + c) =
            (1.0F - u * u - lambda) * inv_sigma * inv_batch * std_half_range * (1.0F - ts * ts);
      }
    }
    w.approx_loss[sj][static_cast<std::size_t>(b)] = loss;
    nn::mlp_backward<float>(
        net.shape, net.params.data(), x, ws, row, n,
        w.approx_grad[sj].data() + b * static_cast<std::int64_t>(net.params.size()));
    // Target means for a'_j in agent i's critic target (eq. 13).
    nn::mlp_forward<float>(net.shape, net.target.data(), obs_of(mb.next_obs, j, row, n),
                           w.target_approx[sj], row);
    nn::rows(w.critic_next_in, row, n).middleCols(layout.act_col(i, j), ad).array() =
        scale * nn::output_rows(w.target_approx[sj], row, n).leftCols(ad).array().tanh();
  });
  double approx_loss = 0.0;
  if (inferred && num_pairs > 0) {
    reduce_chunks(executor, work.approx_chunks, nb);
    executor.for_each_block(num_pairs, [&](std::int64_t p) {
      const auto [i, j] = work.approx_pairs[static_cast<std::size_t>(p)];
      optimize(
          learner.agents[static_cast<std::size_t>(i)].approx[static_cast<std::size_t>(j)],
          work.agents[static_cast<std::size_t>(i)].approx_grad[static_cast<std::size_t>(j)].data(),
          config.lr_approx, config.grad_clip);
    });
    for (const auto& [i, j] : work.approx_pairs) {
      approx_loss += tree_sum(
          work.agents[static_cast<std::size_t>(i)].approx_loss[static_cast<std::size_t>(j)]);
    }
    const double log_2pi = std::log(2.0 * 3.14159265358979323846);
    approx_loss = approx_loss / static_cast<double>(batch * num_pairs) +
                  ad * (0.5 * log_2pi - static_cast<double>(lambda) * 0.5 * (1.0 + log_2pi));
  }

  // ---- 2. critics (eq. 11, 12; eq. 13 in inferred mode)
  // ------------------------------------------
  const float gamma = config.gamma;
  executor.for_each_block(n_agents * nb, [&](std::int64_t task) {
    const auto i = static_cast<int>(task / nb);
    const std::int64_t b = task % nb;
    const auto [row, n] = block_rows(b);
    const auto si = static_cast<std::size_t>(i);
    AgentWork& w = work.agents[si];
    const TrainedNet& critic = learner.agents[si].critic;
    const std::int64_t cld = w.critic_in.rows();
    for (int j = 0; j < n_agents; ++j) {
      if (!layout.sees(i, j)) continue;
      copy_cols(mb.obs, ld, j * od, w.critic_in.data(), cld, layout.obs_col(i, j), od, row, n);
      copy_cols(mb.act, ld, j * ad, w.critic_in.data(), cld, layout.act_col(i, j), ad, row, n);
      copy_cols(mb.next_obs, ld, j * od, w.critic_next_in.data(), cld, layout.obs_col(i, j), od,
                row, n);
      if (!inferred || j == i) {
        const AgentWork& wj = work.agents[static_cast<std::size_t>(j)];
        copy_cols(wj.target_action.data(), batch, 0, w.critic_next_in.data(), cld,
                  layout.act_col(i, j), ad, row, n);
      }
    }
    nn::mlp_forward<float>(critic.shape, critic.target.data(),
                           nn::const_rows(w.critic_next_in, row, n), w.target_critic, row);
    const nn::ConstMatrixView<float> x = nn::const_rows(w.critic_in, row, n);
    nn::mlp_forward<float>(critic.shape, critic.params.data(), x, w.critic, row);
    const nn::ConstMatrixView<float> q_next = nn::output_rows(w.target_critic, row, n);
    const nn::ConstMatrixView<float> q = nn::output_rows(w.critic, row, n);
    nn::MatrixView<float> delta = nn::output_grad_rows(w.critic, row, n);
    const float* r = mb.reward + static_cast<std::int64_t>(i) * ld + row;
    const float* terminal = mb.terminal + row;
    double loss = 0.0;
    for (std::int64_t k = 0; k < n; ++k) {
      const float y = r[k] + gamma * (1.0F - terminal[k]) * q_next(k, 0);
      const float diff = q(k, 0) - y;
      loss += static_cast<double>(diff * diff);
      delta(k, 0) = 2.0F * diff * inv_batch;
    }
    w.critic_loss[static_cast<std::size_t>(b)] = loss;
    nn::mlp_backward<float>(
        critic.shape, critic.params.data(), x, w.critic, row, n,
        w.critic_grad.data() + b * static_cast<std::int64_t>(critic.params.size()));
  });
  reduce_chunks(executor, work.critic_chunks, nb);
  executor.for_each_block(n_agents, [&](std::int64_t i) {
    AgentWork& w = work.agents[static_cast<std::size_t>(i)];
    w.critic_norm = optimize(learner.agents[static_cast<std::size_t>(i)].critic,
                             w.critic_grad.data(), config.lr_critic, config.grad_clip);
  });

  // ---- 3. actors (eq. 10) through the updated critics
  // --------------------------------------------
  executor.for_each_block(n_agents * nb, [&](std::int64_t task) {
    const auto i = static_cast<int>(task / nb);
    const std::int64_t b = task % nb;
    const auto [row, n] = block_rows(b);
    const auto si = static_cast<std::size_t>(i);
    AgentWork& w = work.agents[si];
    const TrainedNet& actor = learner.agents[si].actor;
    const TrainedNet& critic = learner.agents[si].critic;
    const nn::ConstMatrixView<float> x = obs_of(mb.obs, i, row, n);
    nn::mlp_forward<float>(actor.shape, actor.params.data(), x, w.actor, row);
    const nn::ConstMatrixView<float> mu = nn::output_rows(w.actor, row, n);
    const int own_col = layout.act_col(i, i);
    nn::MatrixView<float> xa = nn::rows(w.actor_critic_in, row, n);
    xa = nn::const_rows(w.critic_in, row, n);
    xa.middleCols(own_col, ad) = scale * mu;
    const nn::ConstMatrixView<float> xa_const = nn::const_rows(w.actor_critic_in, row, n);
    nn::mlp_forward<float>(critic.shape, critic.params.data(), xa_const, w.critic_of_actor, row);
    const nn::ConstMatrixView<float> q = nn::output_rows(w.critic_of_actor, row, n);
    double loss = 0.0;
    for (std::int64_t k = 0; k < n; ++k) loss -= static_cast<double>(q(k, 0));
    w.actor_loss[static_cast<std::size_t>(b)] = loss;
    nn::output_grad_rows(w.critic_of_actor, row, n).setConstant(-inv_batch);
    nn::MatrixView<float> action_grad = nn::rows(w.action_grad, row, n);
    nn::mlp_backward<float>(critic.shape, critic.params.data(), xa_const, w.critic_of_actor, row, n,
                            nullptr, &action_grad, own_col);
    if (inferred) {
      // How far the other agents' approximations of agent i are from mu_i, on this block.
      double distance = 0.0;
      for (int j = 0; j < n_agents; ++j) {
        if (j == i) continue;
        const nn::Matrix<float>& head = work.agents[static_cast<std::size_t>(j)].approx_head[si];
        for (std::int64_t k = 0; k < n; ++k) {
          float sq = 0.0F;
          for (int c = 0; c < ad; ++c) {
            const float diff = scale * (head(row + k, c) - mu(k, c));
            sq += diff * diff;
          }
          distance += static_cast<double>(std::sqrt(sq));
        }
      }
      w.distance[static_cast<std::size_t>(b)] = distance;
    }
    nn::output_grad_rows(w.actor, row, n) = scale * action_grad;
    nn::mlp_backward<float>(
        actor.shape, actor.params.data(), x, w.actor, row, n,
        w.actor_grad.data() + b * static_cast<std::int64_t>(actor.params.size()));
  });
  reduce_chunks(executor, work.actor_chunks, nb);
  executor.for_each_block(n_agents, [&](std::int64_t i) {
    AgentWork& w = work.agents[static_cast<std::size_t>(i)];
    w.actor_norm = optimize(learner.agents[static_cast<std::size_t>(i)].actor, w.actor_grad.data(),
                            config.lr_actor, config.grad_clip);
  });

  // ---- 4. Polyak averaging of every target ------------------------------------------------------
  const std::int64_t nets_per_agent = 2 + n_agents;
  executor.for_each_block(n_agents * nets_per_agent, [&](std::int64_t task) {
    AgentNets& nets = learner.agents[static_cast<std::size_t>(task / nets_per_agent)];
    const std::int64_t which = task % nets_per_agent;
    TrainedNet& net = which == 0   ? nets.actor
                      : which == 1 ? nets.critic
                                   : nets.approx[static_cast<std::size_t>(which - 2)];
    if (net.params.empty()) return;
    nn::polyak_update(net.target.data(), net.params.data(),
                      static_cast<std::int64_t>(net.params.size()), config.tau);
  });

  // ---- metrics ----------------------------------------------------------------------------------
  UpdateMetrics metrics;
  double distance = 0.0;
  for (int i = 0; i < n_agents; ++i) {
    const auto si = static_cast<std::size_t>(i);
    const AgentWork& w = work.agents[si];
    AgentMetrics& am = learner.agent_metrics[si];
    am.critic_loss = tree_sum(w.critic_loss) / static_cast<double>(batch);
    am.actor_loss = tree_sum(w.actor_loss) / static_cast<double>(batch);
    am.critic_grad_norm = w.critic_norm;
    am.actor_grad_norm = w.actor_norm;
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
  learner.update_count += 1;
  return metrics;
}

}  // namespace formation::maddpg
