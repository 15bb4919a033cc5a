// The schema of MaddpgConfig (formation/core/param_schema.h): the key, help and valid range of
// every hyperparameter a user sets. The fields the trainer derives from the environment and the
// run (num_agents, obs_dim, act_dim, action_scale, max_act_batch, seed) are not keys.
//
// Adding a hyperparameter: a field in MaddpgConfig (with its default) and one line here;
// cross-field rules go into MaddpgConfig::validate() (config.cpp).
#pragma once

#include <cstdint>

#include "formation/core/param_schema.h"
#include "formation/lib/maddpg/config.h"

namespace formation::maddpg {

template <class C, class Visit>  // C: MaddpgConfig or const MaddpgConfig
void for_each_param(C& c, Visit&& visit) {
  using schema::closed;
  using schema::Int;
  using schema::List;
  using schema::open;
  using S = schema::Real;
  constexpr long long count_max = std::int64_t{1} << 48;
  visit(schema::Choice<Algo>{"algo",
                             "centralized MADDPG, MATD3 (MADDPG with TD3's twin critics, "
                             "smoothing, delay) or independent DDPG",
                             algo_names},
        c.algo);
  visit(schema::Choice<PolicyKnowledge>{"policy-knowledge",
                                        "other agents' actions in the target: known actors or "
                                        "inferred",
                                        policy_knowledge_names},
        c.policy_knowledge);
  visit(List{"actor-hidden", "actor hidden layer widths (ReLU)", "", 1, 4096, 1, 8},
        c.actor_hidden);
  visit(List{"critic-hidden", "critic hidden layer widths (ReLU)", "", 1, 4096, 1, 8},
        c.critic_hidden);
  visit(List{"approx-hidden", "policy-approximation hidden widths (ReLU)", "", 1, 4096, 1, 8},
        c.approx_hidden);
  visit(S{"actor-lr", "Adam learning rate of the actors", "", 0, 1}, c.lr_actor);
  visit(S{"critic-lr", "Adam learning rate of the critics", "", 0, 1}, c.lr_critic);
  visit(S{"approx-lr", "Adam learning rate of the approximations", "", 0, 1}, c.lr_approx);
  visit(S{"gamma", "discount factor", "", 0, 1}, c.gamma);
  visit(Int{"n-step", "critic targets from n-step returns (1 = one-step)", "", 1, 64}, c.n_step);
  visit(S{"tau", "Polyak factor of the targets", "", 0, 1}, c.tau);
  visit(Int{"batch-size", "minibatch size", "", 1, 1 << 20}, c.batch_size);
  visit(Int{"block-size", "minibatch rows per gradient block (part of the bits)", "", 1, 1 << 20},
        c.block_size);
  visit(S{"grad-clip", "global gradient-norm clip per network (0 = off)", "", 0, 1e9}, c.grad_clip);
  visit(S{"noise-std-initial", "exploration noise std at the start", "", 0, 1e6},
        c.noise_std_initial);
  visit(S{"noise-std-final", "exploration noise std after the decay", "", 0, 1e6},
        c.noise_std_final);
  visit(Int{"noise-decay-steps",
            "iterations of the linear noise decay (absolute, not scaled by --iterations)", "", 0,
            count_max},
        c.noise_decay_steps);
  visit(S{"noise-scale-min",
          "per-formation noise factor: lower bound of its uniform draw (<= noise-scale-max)", "", 0,
          100},
        c.noise_scale_min);
  visit(S{"noise-scale-max", "per-formation noise factor: upper bound", "", 0, 100},
        c.noise_scale_max);
  visit(
      Int{"lr-decay-start", "update count where the learning-rate decay starts", "", 0, count_max},
      c.lr_decay_start);
  visit(Int{"lr-decay-end",
            "update count where the decay reaches lr-final-fraction (<= lr-decay-start: no decay)",
            "", 0, count_max},
        c.lr_decay_end);
  visit(S{"lr-final-fraction", "learning-rate factor at and after lr-decay-end", "", 0, 1},
        c.lr_final_fraction);
  visit(Int{"approx-window",
            "inferred mode: the approximations fit the newest this many transitions (0 = all)", "",
            0, 100000000},
        c.approx_window);
  visit(S{"entropy-lambda", "entropy bonus of the approximations (lambda)", "", 0, 1e3},
        c.entropy_lambda);
  visit(S{"approx-std-min", "lower squash bound of the approximations' std", "", 1e-6, 1e3},
        c.approx_std_min);
  visit(S{"approx-std-max", "upper squash bound of the approximations' std, > approx-std-min", "",
          0, 1e3, open, closed},
        c.approx_std_max);
  visit(S{"target-noise-std", "matd3: target-policy smoothing std, times action_scale (0 = off)",
          "", 0, 10},
        c.target_noise_std);
  visit(S{"target-noise-clip", "matd3: clip of the smoothing noise, times action_scale", "", 0, 10},
        c.target_noise_clip);
  visit(Int{"policy-delay", "matd3: updates per actor step and target Polyak", "", 1, 1000},
        c.policy_delay);
  visit(S{"smoothness-weight",
          "weight of the actors' smoothness term ||a(o) - a(o + eps)||^2 (0 = off)", "", 0, 1e4},
        c.smoothness_weight);
  visit(S{"smoothness-std", "std of the smoothness term's observation perturbation eps", "", 0,
          1e3, open, closed},
        c.smoothness_std);
  visit(schema::Flag{"approx-censored",
                     "inferred mode: actions clamped to the action box are censored samples"},
        c.approx_censored);
}

}  // namespace formation::maddpg
