// Hyperparameters of the MADDPG learner (paper Algorithm 1; defaults from design.md §2: the MADDPG
// paper's and its reference code's values, standing in for the missing Table I).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace formation::maddpg {

// How agent i gets the other agents' next actions a'_j in its critic target (eq. 12 vs eq. 13).
enum class PolicyKnowledge : std::uint8_t {
  known = 0,     // standard MADDPG: the other agents' target actors
  inferred = 1,  // the paper's eq. 13: agent i's own Gaussian approximations mu_hat_j^i
};
// maddpg: centralized critics Q_i(o_1..o_N, a_1..a_N); ddpg: independent local critics Q_i(o_i,
// a_i); matd3: MADDPG with TD3's twin centralized critics, target-policy smoothing and delayed
// actor updates (docs/learner.md, "MATD3"). Values are stored in checkpoints: never renumber.
enum class Algo : std::uint8_t { maddpg = 0, ddpg = 1, matd3 = 2 };

inline constexpr std::pair<std::string_view, PolicyKnowledge> policy_knowledge_names[] = {
    {"known", PolicyKnowledge::known}, {"inferred", PolicyKnowledge::inferred}};
inline constexpr std::pair<std::string_view, Algo> algo_names[] = {
    {"maddpg", Algo::maddpg}, {"ddpg", Algo::ddpg}, {"matd3", Algo::matd3}};
std::string_view to_string(PolicyKnowledge mode);
std::string_view to_string(Algo algo);

// The keys a user sets, with their ranges: config_schema.h. The first six fields are derived by
// the caller from the environment and the run.
struct MaddpgConfig {
  int num_agents = 4;
  int obs_dim = 12;
  int act_dim = 2;
  float action_scale = 1.0F;  // actions lie in [-action_scale, action_scale]^act_dim (= v_max)
  std::vector<int> actor_hidden{64, 64};   // ReLU; tanh head scaled to action_scale
  std::vector<int> critic_hidden{64, 64};  // ReLU; linear head
  std::vector<int> approx_hidden{64, 64};  // inferred mode: ReLU; mean (tanh) and log-std heads
  float lr_actor = 1e-2F;
  float lr_critic = 1e-2F;
  float lr_approx = 1e-2F;
  float gamma = 0.95F;
  // Critic targets from n-step returns (replay::NStepReturn, gathered by the trainer): the sum
  // of the next n rewards of the sample's formation, bootstrapped with gamma^n Q'. 1 = the
  // paper's one-step target.
  int n_step = 1;
  float tau = 0.01F;
  int batch_size = 1024;
  // Rows per gradient block: gradients are sums over blocks of this many samples, reduced in a
  // fixed tree. Part of the numerics (changing it changes the bits), never the thread count.
  int block_size = 128;
  float grad_clip = 0.5F;  // global gradient-norm clip per network; 0 turns it off
  // Gaussian exploration noise std, linear from initial to final over decay_steps env steps.
  float noise_std_initial = 0.3F;
  float noise_std_final = 0.05F;
  std::int64_t noise_decay_steps = 100000;
  // Per-formation exploration: formation f's noise std is the schedule's times a factor drawn
  // once per formation, uniform in [noise_scale_min, noise_scale_max] (rng stream
  // exploration_scale): some formations explore widely while others act nearly on policy, the
  // data a precise policy near its slot needs. Equal bounds of 1 are the schedule alone.
  float noise_scale_min = 1.0F;
  float noise_scale_max = 1.0F;
  // Learning-rate decay over updates (absolute update counts, like the noise schedule, so a run
  // of K iterations is a prefix of one of 2K): every learning rate is multiplied by 1 up to
  // update lr_decay_start, then by a factor falling linearly to lr_final_fraction at update
  // lr_decay_end, constant after. lr_decay_end <= lr_decay_start turns the decay off. Late in a
  // run Adam at the full rate keeps moving every weight by about lr per step, which shows as a
  // policy that dithers around its slot and as approximations that cannot keep up.
  std::int64_t lr_decay_start = 0;
  std::int64_t lr_decay_end = 0;
  float lr_final_fraction = 1.0F;
  PolicyKnowledge policy_knowledge = PolicyKnowledge::known;
  Algo algo = Algo::maddpg;
  float entropy_lambda = 1e-3F;  // lambda of the approximations' entropy bonus
  // Inferred mode: the approximations are fitted to minibatches drawn from the newest
  // approx_window transitions of the replay buffer (the MADDPG paper's "latest samples": the
  // whole buffer holds mostly the actions of long-gone policies). 0 = the whole buffer. Used by
  // the trainer, which gathers those samples (MinibatchView::approx_obs).
  std::int64_t approx_window = 0;
  // The approximations' std is squashed into [approx_std_min, approx_std_max] (a tanh of the
  // network's std output), so no exp() is needed: libm's exp differs between CPUs.
  float approx_std_min = 1e-3F;
  float approx_std_max = 1.0F;
  // matd3 only. Target-policy smoothing: every next action a'_j in the critics' target gets
  // clip(eps, -c, c), eps ~ N(0, sigma^2), added and is clamped to the action box, with
  // sigma = target_noise_std * action_scale (0 = no smoothing) and c = target_noise_clip *
  // action_scale. The actors, and the Polyak averaging of every actor and critic target, step
  // on every policy_delay-th update only (update_count + 1 a multiple of it).
  float target_noise_std = 0.2F;
  float target_noise_clip = 0.5F;
  int policy_delay = 2;
  // Inferred mode: a stored action on the action box's bound (act() clamps the noisy action
  // there) enters the fit as a censored sample, log P(a_j beyond the bound | mean, std), not as
  // a Gaussian density at the bound: a policy at the bound then gets the bound as its mean
  // instead of a mean pulled inside by the clamped half of its noise.
  bool approx_censored = true;
  // The actors' spatial smoothness term (CAPS, Mysore et al. 2021): the actor loss gets
  // smoothness_weight * mean_k ||a(o_k) - a(o_k + eps_k)||^2, a = action_scale * mu_i, eps_k ~
  // N(0, smoothness_std^2 I) per observation entry, differentiated through both actions. It is a
  // penalty on the actor's local gain: a near-bang-bang actor overshoots its slot every step and
  // circles it at a few centimetres, which the critic's estimate is too coarse to resolve and a
  // robot's acceleration limits cannot follow. 0 = off (the update then has no extra pass).
  float smoothness_weight = 0.0F;
  float smoothness_std = 0.05F;
  // Derived by the caller from the environment, like obs_dim: entry f's noise has the std
  // smoothness_std * smoothness_input_scale[f] (empty: 1 for every entry). An observation field
  // that magnifies another by k (the env's near-error fields) gets k, so that its noise has the
  // same size in the other's units; with 1 the actor could gain k times the slope through the
  // magnified field at a k^2 times smaller penalty.
  std::vector<float> smoothness_input_scale;
  int max_act_batch = 1024;  // most formations act() is called with (workspaces are sized once)
  std::uint64_t seed = 1;

  // Throws std::invalid_argument: "<key>: <value> is outside the valid range <range>" (the
  // schema's ranges, then the derived fields and the rules across fields).
  void validate() const;
};

// The exploration std at env step `env_step`.
float noise_std(const MaddpgConfig& config, std::int64_t env_step);

// Formation `formation`'s factor of the exploration std (noise_scale_min/max above).
float noise_scale(const MaddpgConfig& config, std::int64_t formation);

// The factor of every learning rate at update `update_count` (the decay above).
float learning_rate_factor(const MaddpgConfig& config, std::int64_t update_count);

// Whether the update with counter `update_count` steps the actors and moves the actor and critic
// targets: always for maddpg and ddpg, every policy_delay-th update for matd3.
bool steps_actors(const MaddpgConfig& config, std::int64_t update_count);

// Which actor weights an export holds (export_actors in maddpg.h).
enum class ExportWeights : std::uint8_t { online = 0, target = 1 };

}  // namespace formation::maddpg
