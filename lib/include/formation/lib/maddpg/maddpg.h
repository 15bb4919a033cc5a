// The MADDPG learner (paper Algorithm 1, design.md §2) for N agents, in both policy-knowledge
// modes, the independent-DDPG baseline and MATD3 (MADDPG with TD3's twin critics, target-policy
// smoothing and delayed actor updates).
//
// Per agent i: actor mu_i(o_i) (tanh head scaled to action_scale), critic Q_i (centralized on all
// observations and actions, or local for ddpg; for matd3 a second, twin critic), target copies
// of each, Adam states, and in inferred mode Gaussian approximations mu_hat_j^i of every other
// agent j with target copies.
//
// Everything is allocated at construction (make_learner); act() and update() do no heap
// allocation. Parallel work is cut into tasks (agent, minibatch block), (agent, other agent,
// block) and one optimizer task per network; every task writes its own slots and all sums go
// through the fixed tree, so the weights have the same bits for any thread count and both
// backends. A learner is not thread-safe: call act() and update() from one thread at a time.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "formation/core/actor_export.h"
#include "formation/core/checkpoint_file.h"
#include "formation/core/kernel_isa.h"
#include "formation/core/mlp_shape.h"
#include "formation/lib/maddpg/config.h"
#include "formation/lib/nn/adam.h"
#include "formation/lib/nn/mlp.h"
#include "formation/lib/replay.h"
#include "formation/par/parallel.h"
#include "formation/par/rank_group.h"

namespace formation::maddpg {

// A network with its target copy and optimizer state.
struct TrainedNet {
  MlpShape shape;
  std::vector<float> params;
  std::vector<float> target;
  nn::AdamState adam;
};

struct AgentNets {
  TrainedNet actor;
  TrainedNet critic;
  // matd3: the twin critic Q_i^2, the shape of `critic` (Q_i^1); empty params otherwise.
  TrainedNet twin_critic;
  // Inferred mode: approx[j] is mu_hat_j^i, an MLP on o_j with a tanh output layer whose first
  // act_dim outputs t give the mean action_scale*t and the next act_dim give the std
  // approx_std_min + (approx_std_max - approx_std_min) * (t + 1) / 2. approx[i], and every
  // entry in known mode, have empty params.
  std::vector<TrainedNet> approx;
};

// A minibatch, `batch` rows, every array column-major with leading dimension `ld` (>= batch):
//   obs[(agent*obs_dim + f)*ld + k], act[(agent*act_dim + c)*ld + k],
//   reward[agent*ld + k], next_obs like obs, terminal[k] (1 = no bootstrap, else 0).
// This is the layout replay::Minibatch gathers into (minibatch_view below).
struct MinibatchView {
  int batch = 0;
  std::int64_t ld = 0;
  const float* obs = nullptr;
  const float* act = nullptr;
  const float* reward = nullptr;
  const float* next_obs = nullptr;
  const float* terminal = nullptr;
  // Per row: the factor of Q' in the critic target y = reward + discount (1 - terminal) Q', i.e.
  // gamma^m of an m-step return (replay::ReplayBuffer::gather_n_step). Null: gamma.
  const float* discount = nullptr;
  // Inferred mode: the samples the approximations mu_hat_j^i are fitted to (observations and
  // actions, `batch` rows, leading dimension approx_ld). The MADDPG paper fits them to "the
  // latest samples of each agent j from the replay buffer"; the trainer gathers these from the
  // newest approx_window transitions. Null: the approximations fit the minibatch itself.
  std::int64_t approx_ld = 0;
  const float* approx_obs = nullptr;
  const float* approx_act = nullptr;
};

// A view of io's owning minibatch (formation/lib/replay.h); throws std::invalid_argument if its
// arrays do not all have the same row count.
MinibatchView minibatch_view(const replay::Minibatch& minibatch);
// The same, with the approximations fitted to `approx_samples` (same row count).
MinibatchView minibatch_view(const replay::Minibatch& minibatch,
                             const replay::Minibatch& approx_samples);

// Means over the minibatch and agents of one update.
// matd3: the critic figures are the means over both critics of an agent; on an update without an
// actor step (policy_delay) the actor figures and approx_distance repeat those of the last update
// with one.
struct UpdateMetrics {
  double critic_loss = 0.0;       // mean (Q_i - y_i)^2
  double actor_loss = 0.0;        // mean -Q_i(x, a_-i, mu_i(o_i))
  double approx_loss = 0.0;       // inferred: mean -log mu_hat(a_j|o_j) - lambda H, per (i, j)
  double approx_distance = 0.0;   // inferred: mean ||mean of mu_hat_j^i(o_j) - mu_j(o_j)||
  double critic_grad_norm = 0.0;  // mean over agents, before clipping
  double actor_grad_norm = 0.0;
  // A diverged update: the first network (critic i, twin_critic i, actor i for each agent i,
  // then the approximations i->j) whose loss, gradient norm or updated weights are not finite,
  // e.g. "critic 2", "twin_critic 0", "actor 1", "approx 1->3", and which of the three ("loss",
  // "gradient", "weights"). Both empty when everything is finite.
  std::string non_finite_network;
  std::string non_finite_quantity;
};

// Per-agent figures of the last update (learner.agent_metrics, sized at construction).
struct AgentMetrics {
  double critic_loss = 0.0;
  double actor_loss = 0.0;
  double critic_grad_norm = 0.0;
  double actor_grad_norm = 0.0;
  // A diverged update: the first network (critic i, twin_critic i, actor i for each agent i,
  // then the approximations i->j) whose loss, gradient norm or updated weights are not finite,
  // e.g. "critic 2", "twin_critic 0", "actor 1", "approx 1->3", and which of the three ("loss",
  // "gradient", "weights"). Both empty when everything is finite.
  std::string non_finite_network;
  std::string non_finite_quantity;
};

struct Workspaces;  // preallocated buffers of act() and update(), defined in lib/src/maddpg

struct MaddpgLearner {
  MaddpgConfig config;
  std::vector<AgentNets> agents;
  std::int64_t update_count = 0;
  std::vector<AgentMetrics> agent_metrics;  // of the last update
  std::unique_ptr<Workspaces> work;         // not part of the state: rebuilt from config

  MaddpgLearner();
  ~MaddpgLearner();
  MaddpgLearner(MaddpgLearner&&) noexcept;
  MaddpgLearner& operator=(MaddpgLearner&&) noexcept;
};

// Validates the config, builds and initializes every network (seeded, Stream::net_init) and
// allocates every workspace. `isa` picks the network kernels of act() and update() (the same bits
// on each; a path this CPU lacks throws std::invalid_argument).
MaddpgLearner make_learner(const MaddpgConfig& config, KernelIsa isa = KernelIsa::automatic);

// The kernel path the learner's act() and update() run (automatic resolved).
KernelIsa kernel_isa(const MaddpgLearner& learner);

// Deterministic actions for `num_formations` formations (<= config.max_act_batch) from the env's
// SoA observations obs[(agent*obs_dim + f)*num_formations + k], written to
// act[(agent*act_dim + c)*num_formations + k]. With explore, adds Gaussian noise of std
// noise_std(config, env_step) keyed by (seed, Stream::exploration, formation k, counter =
// ((env_step*num_agents + agent) << 8)) and clips to the action box.
void act(MaddpgLearner& learner, const par::Executor& executor, const float* obs,
         int num_formations, std::int64_t env_step, bool explore, float* actions);

// One update of every agent from one minibatch (batch == config.batch_size): in inferred mode
// the approximation step first, then critics (eq. 11-12 / 13), actors (eq. 10), Polyak targets
// (matd3: the actors and the actor and critic targets only if steps_actors(config,
// update_count)).
// With a group of several ranks (every rank calls update with the same learner state and
// minibatch), each rank computes the gradient blocks of its block range
// (par::block_range_of_rank) and the ranks exchange them: the result on every rank has the bits
// of the update without ranks.
UpdateMetrics update(MaddpgLearner& learner, const par::Executor& executor,
                     const MinibatchView& minibatch, const par::RankGroup* ranks = nullptr);

// Which of agent i's trained networks.
enum class NetRole : std::uint8_t { actor = 0, critic = 1, approx = 2, twin_critic = 3 };
// The minibatch gradient of the last update (after clipping) of agent i's actor, critic or, in
// inferred mode, approximation of agent `other`. For diagnostics and tests.
std::span<const float> last_gradient(const MaddpgLearner& learner, int agent, NetRole role,
                                     int other = -1);

// The smoothness term's perturbation eps of agent i's observation in minibatch row `row` of the
// update with counter `update_count`, written to noise[0 .. obs_dim): smoothness_std * z, z ~
// N(0, 1) per entry (counter-keyed, as target_smoothing_noise).
void smoothness_noise(const MaddpgConfig& config, std::int64_t update_count, int agent,
                      std::int64_t row, std::span<float> noise);

// matd3's target-policy smoothing noise of agent j's next action a'_j in minibatch row `row` of
// the update with counter `update_count`, written to noise[0 .. act_dim): clip(sigma z, -c, c)
// with sigma = target_noise_std * action_scale, c = target_noise_clip * action_scale and z
// standard normals keyed by (seed, Stream::target_smoothing, index = row, counter =
// (update_count * num_agents + j) << 8), in pairs as act()'s noise. So the draw depends on
// the sample and the agent, never on the block, thread or rank that asks; every critic i sees the
// same noise on a'_j. update() adds it to every a'_j of its critic targets (also the
// approximations' means in inferred mode) and clamps the sum to the action box.
void target_smoothing_noise(const MaddpgConfig& config, std::int64_t update_count, int agent,
                            std::int64_t row, std::span<float> noise);

// Actor parameters as the robots use them: shape and flat params of agent i's actor (the tanh
// head's output is multiplied by config.action_scale).
const MlpShape& actor_shape(const MaddpgLearner& learner, int agent);
const std::vector<float>& actor_params(const MaddpgLearner& learner, int agent);

// The actors as an ActorExport (formation/core/actor_export.h): num_robots, observation_dim,
// shapes, params and action_scale are filled; the caller adds observation_layout, env_params,
// build_fingerprint, seed and iteration. `weights` picks the online actors or their
// Polyak-averaged targets (an exponential average over about 1/tau updates: it smooths out the
// last updates' chatter around the slots, docs/trainer.md).
ActorExport export_actors(const MaddpgLearner& learner,
                          ExportWeights weights = ExportWeights::online);

// The learner's whole state (every net, target, Adam moments and step counts, approximations,
// update_count) as sections "learner.meta" and "learner.agent.<i>" of a learner_state
// checkpoint, for matd3 also "learner.twin_critic.<i>" (so a maddpg or ddpg file has no trace of
// it). The replay buffer is saved by replay::ReplayBuffer::save into the same writer.
void save_learner(const MaddpgLearner& learner, CheckpointWriter& writer);
// Restores into a learner made from the same config (the stored config must match in every key
// that shapes the state; CheckpointError names the key otherwise). Reads into the existing
// memory: sizes are checked before anything is read.
void load_learner(MaddpgLearner& learner, const CheckpointReader& reader);

// A whole learner_state file of the learner plus its replay buffer (sections "learner.*" and
// "replay.*"), written atomically; and back. Errors throw CheckpointError (reading) or
// FileWriteError (writing) naming the file.
void save_checkpoint(const std::filesystem::path& path, const MaddpgLearner& learner,
                     const replay::ReplayBuffer& buffer);
void load_checkpoint(const std::filesystem::path& path, MaddpgLearner& learner,
                     replay::ReplayBuffer& buffer);

}  // namespace formation::maddpg
