// Construction of the learner: shapes, seeded initialization, every workspace.
#include <algorithm>
#include <stdexcept>
#include <string>

#include "formation/lib/maddpg/maddpg.h"
#include "workspaces.h"

namespace formation::maddpg {

MaddpgLearner::MaddpgLearner() = default;
MaddpgLearner::~MaddpgLearner() = default;
MaddpgLearner::MaddpgLearner(MaddpgLearner&&) noexcept = default;
MaddpgLearner& MaddpgLearner::operator=(MaddpgLearner&&) noexcept = default;

CriticLayout critic_layout(const MaddpgConfig& config) {
  return {config.num_agents, config.obs_dim, config.act_dim, config.algo != Algo::ddpg};
}

namespace {

// Final layers start small (DDPG's +-3e-3) so fresh actors are not saturated and fresh critics
// are near zero.
constexpr float final_layer_range = 3e-3F;

TrainedNet make_net(const MlpShape& shape, std::uint64_t seed, std::uint32_t net_id) {
  TrainedNet net;
  net.shape = shape;
  const std::int64_t n = param_count(shape);
  net.params.assign(static_cast<std::size_t>(n), 0.0F);
  nn::init_params(shape, seed, net_id, final_layer_range, net.params.data());
  net.target = net.params;
  net.adam = nn::make_adam_state(n);
  return net;
}

}  // namespace

MaddpgLearner make_learner(const MaddpgConfig& config, KernelIsa isa) {
  config.validate();
  isa = resolve_kernel_isa(isa);
  MaddpgLearner learner;
  learner.config = config;
  const int n_agents = config.num_agents;
  const CriticLayout layout = critic_layout(config);
  const bool inferred = config.policy_knowledge == PolicyKnowledge::inferred;
  const MlpShape actor = nn::make_shape(config.obs_dim, config.actor_hidden, config.act_dim,
                                        Activation::relu, Activation::tanh);
  const MlpShape critic = nn::make_shape(layout.input_size(), config.critic_hidden, 1,
                                         Activation::relu, Activation::linear);
  const MlpShape approx = nn::make_shape(config.obs_dim, config.approx_hidden, 2 * config.act_dim,
                                         Activation::relu, Activation::tanh);
  const bool twin = config.algo == Algo::matd3;
  // Network ids for Stream::net_init: agent i owns ids i*(N+2) .. i*(N+2)+N+1, and its twin
  // critic N*(N+2)+i, after all of those (so the other networks keep their maddpg ids).
  for (int i = 0; i < n_agents; ++i) {
    const auto base = static_cast<std::uint32_t>(i * (n_agents + 2));
    AgentNets nets;
    nets.actor = make_net(actor, config.seed, base);
    nets.critic = make_net(critic, config.seed, base + 1);
    if (twin) {
      nets.twin_critic =
          make_net(critic, config.seed, static_cast<std::uint32_t>(n_agents * (n_agents + 2) + i));
    }
    nets.approx.resize(static_cast<std::size_t>(n_agents));
    if (inferred) {
      for (int j = 0; j < n_agents; ++j) {
        if (j == i) continue;
        nets.approx[static_cast<std::size_t>(j)] =
            make_net(approx, config.seed, base + 2 + static_cast<std::uint32_t>(j));
      }
    }
    learner.agents.push_back(std::move(nets));
  }

  auto work = std::make_unique<Workspaces>();
  work->isa = isa;
  const int batch = config.batch_size;
  work->batch = batch;
  work->block = config.block_size;
  work->num_blocks = par::num_blocks_for(batch, config.block_size);
  work->layout = layout;
  const auto blocks = static_cast<std::size_t>(work->num_blocks);
  work->agents.resize(static_cast<std::size_t>(n_agents));
  for (int i = 0; i < n_agents; ++i) {
    AgentWork& w = work->agents[static_cast<std::size_t>(i)];
    w.target_action = nn::Matrix<float>::Zero(batch, config.act_dim);
    w.act = nn::make_workspace<float>(actor, config.max_act_batch, false, isa);
    w.critic_grad.assign(blocks * static_cast<std::size_t>(param_count(critic)), 0.0F);
    w.actor_grad.assign(blocks * static_cast<std::size_t>(param_count(actor)), 0.0F);
    w.critic_loss.assign(blocks, 0.0);
    w.actor_loss.assign(blocks, 0.0);
    w.distance.assign(blocks, 0.0);
    if (twin) {
      w.twin_critic_grad.assign(blocks * static_cast<std::size_t>(param_count(critic)), 0.0F);
      w.twin_critic_loss.assign(blocks, 0.0);
    }
    if (inferred) {
      w.target_approx_action.resize(static_cast<std::size_t>(n_agents));
      w.approx_grad.resize(static_cast<std::size_t>(n_agents));
      w.approx_loss.resize(static_cast<std::size_t>(n_agents));
      w.approx_step.resize(static_cast<std::size_t>(n_agents));
      for (int j = 0; j < n_agents; ++j) {
        if (j == i) continue;
        const auto sj = static_cast<std::size_t>(j);
        w.target_approx_action[sj] = nn::Matrix<float>::Zero(batch, config.act_dim);
        w.approx_grad[sj].assign(blocks * static_cast<std::size_t>(param_count(approx)), 0.0F);
        w.approx_loss[sj].assign(blocks, 0.0);
        work->approx_pairs.emplace_back(i, j);
      }
    }
  }
  work->actor_shape = actor;
  work->critic_shape = critic;
  work->approx_shape = approx;
  work->scratch.push_back(make_block_scratch(config, layout, actor, critic, approx, isa));
  work->blocks_done = std::vector<std::atomic<std::int64_t>>(
      static_cast<std::size_t>(2 * n_agents) + work->approx_pairs.size());
  work->critic_stepped = std::vector<std::atomic<int>>(static_cast<std::size_t>(n_agents));
  work->target_action_state =
      std::vector<std::atomic<int>>(static_cast<std::size_t>(n_agents) * blocks);
  learner.agent_metrics.assign(static_cast<std::size_t>(n_agents), AgentMetrics{});
  learner.work = std::move(work);
  return learner;
}

BlockScratch make_block_scratch(const MaddpgConfig& config, const CriticLayout& layout,
                                const MlpShape& actor, const MlpShape& critic,
                                const MlpShape& approx, KernelIsa isa) {
  const int rows = std::min(config.block_size, config.batch_size);
  BlockScratch s;
  s.critic_in = nn::Matrix<float>::Zero(rows, layout.input_size());
  s.critic_next_in = nn::Matrix<float>::Zero(rows, layout.input_size());
  s.actor_critic_in = nn::Matrix<float>::Zero(rows, layout.input_size());
  s.action_grad = nn::Matrix<float>::Zero(rows, config.act_dim);
  s.critic = nn::make_workspace<float>(critic, rows, true, isa);
  s.target_critic = nn::make_workspace<float>(critic, rows, false, isa);
  if (config.algo == Algo::matd3) {
    s.twin_target_critic = nn::make_workspace<float>(critic, rows, false, isa);
  }
  s.target_value.assign(static_cast<std::size_t>(rows), 0.0F);
  s.actor = nn::make_workspace<float>(actor, rows, true, isa);
  s.critic_of_actor = nn::make_workspace<float>(critic, rows, true, isa);
  s.target_actor = nn::make_workspace<float>(actor, rows, false, isa);
  if (config.smoothness_weight > 0.0F) {
    s.smooth_actor = nn::make_workspace<float>(actor, rows, true, isa);
    s.smooth_obs = nn::Matrix<float>::Zero(rows, config.obs_dim);
    s.smooth_diff = nn::Matrix<float>::Zero(rows, config.act_dim);
    s.smooth_grad.assign(static_cast<std::size_t>(param_count(actor)), 0.0F);
  }
  if (config.policy_knowledge == PolicyKnowledge::inferred && config.num_agents > 1) {
    s.approx = nn::make_workspace<float>(approx, rows, true, isa);
    s.target_approx = nn::make_workspace<float>(approx, rows, false, isa);
  }
  return s;
}

KernelIsa kernel_isa(const MaddpgLearner& learner) { return learner.work->isa; }

const MlpShape& actor_shape(const MaddpgLearner& learner, int agent) {
  return learner.agents.at(static_cast<std::size_t>(agent)).actor.shape;
}

const std::vector<float>& actor_params(const MaddpgLearner& learner, int agent) {
  return learner.agents.at(static_cast<std::size_t>(agent)).actor.params;
}

ActorExport export_actors(const MaddpgLearner& learner, ExportWeights weights) {
  ActorExport out;
  out.num_robots = learner.config.num_agents;
  out.observation_dim = learner.config.obs_dim;
  for (const AgentNets& nets : learner.agents) {
    out.shapes.push_back(nets.actor.shape);
    out.params.push_back(weights == ExportWeights::target ? nets.actor.target : nets.actor.params);
    out.action_scale.push_back(learner.config.action_scale);
  }
  out.seed = learner.config.seed;
  return out;
}

std::span<const float> last_gradient(const MaddpgLearner& learner, int agent, NetRole role,
                                     int other) {
  const AgentNets& nets = learner.agents.at(static_cast<std::size_t>(agent));
  const AgentWork& w = learner.work->agents.at(static_cast<std::size_t>(agent));
  switch (role) {
    case NetRole::actor:
      return {w.actor_grad.data(), nets.actor.params.size()};
    case NetRole::critic:
      return {w.critic_grad.data(), nets.critic.params.size()};
    case NetRole::twin_critic:
      if (learner.config.algo != Algo::matd3) {
        throw std::invalid_argument("last_gradient: agent " + std::to_string(agent) +
                                    " has no twin critic (algo " +
                                    std::string(to_string(learner.config.algo)) + ")");
      }
      return {w.twin_critic_grad.data(), nets.twin_critic.params.size()};
    case NetRole::approx:
      if (other < 0 || other >= learner.config.num_agents || other == agent ||
          learner.config.policy_knowledge != PolicyKnowledge::inferred) {
        throw std::invalid_argument("last_gradient: agent " + std::to_string(agent) +
                                    " has no approximation of agent " + std::to_string(other));
      }
      return {w.approx_grad[static_cast<std::size_t>(other)].data(),
              nets.approx[static_cast<std::size_t>(other)].params.size()};
  }
  throw std::invalid_argument("last_gradient: unknown role");
}

MinibatchView minibatch_view(const replay::Minibatch& m) {
  const auto rows = m.obs.rows();
  if (m.act.rows() != rows || m.rew.rows() != rows || m.next_obs.rows() != rows ||
      m.terminal.rows() != rows) {
    throw std::invalid_argument("minibatch: arrays have different row counts");
  }
  MinibatchView v;
  v.batch = static_cast<int>(rows);
  v.ld = rows;
  v.obs = m.obs.data();
  v.act = m.act.data();
  v.reward = m.rew.data();
  v.next_obs = m.next_obs.data();
  v.terminal = m.terminal.data();
  return v;  // discount: set by a caller that gathered n-step returns
}

MinibatchView minibatch_view(const replay::Minibatch& m, const replay::Minibatch& approx_samples) {
  MinibatchView v = minibatch_view(m);
  if (approx_samples.obs.rows() != m.obs.rows() || approx_samples.act.rows() != m.obs.rows()) {
    throw std::invalid_argument("minibatch: the approximations' samples have " +
                                std::to_string(approx_samples.obs.rows()) + " rows, expected " +
                                std::to_string(m.obs.rows()));
  }
  v.approx_ld = approx_samples.obs.rows();
  v.approx_obs = approx_samples.obs.data();
  v.approx_act = approx_samples.act.data();
  return v;
}

}  // namespace formation::maddpg
