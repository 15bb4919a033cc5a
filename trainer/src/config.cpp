#include "formation/trainer/config.h"

#include <stdexcept>

#include "formation/envs/robot_model.h"
#include "formation/trainer/errors.h"

namespace formation::trainer {

envs::FormationParams TrainConfig::default_env() {
  envs::FormationParams e;
  e.r_safe = 1.5F;
  // Training and held-out starts keep pairs 1.5 m apart, as in every tuning run
  // (docs/trainer.md); `formation eval --set initial-min-distance=0.6` evaluates on design.md's.
  e.initial_min_distance = 1.5F;
  e.collision_weight = 5.0F;
  // A steeper error slope inside 0.3 m of the slot (docs/trainer.md, tuning): without it a
  // learned policy sees Q differences near its slot too small for its critic to resolve.
  e.precision_weight = 2.0F;
  e.precision_radius = 0.3F;
  return e;
}

maddpg::MaddpgConfig TrainConfig::default_learner() {
  maddpg::MaddpgConfig l;
  l.policy_knowledge = maddpg::PolicyKnowledge::inferred;  // the paper's mode
  l.lr_actor = 1e-3F;
  l.lr_critic = 1e-3F;
  l.lr_approx = 1e-3F;
  l.batch_size = 256;
  l.noise_std_initial = 0.5F;
  l.noise_std_final = 0.05F;
  l.noise_decay_steps = 10000;
  // 5-step returns: the tuning sweeps' most precise setting (docs/trainer.md, round 5). The
  // one-step target leans on Q' near the slot, where the critic resolves the differences
  // between nearby actions least; n steps of real reward carry them.
  l.n_step = 5;
  // The actors' smoothness term and a learning-rate decay over the second half of the 40000
  // iterations' 79960 updates (docs/trainer.md, rounds 6 and 7): together, and only together,
  // they cut the error of every seed. Without the term the actors circle their slots; the decay
  // then lowers the noise of the Adam steps, which sets where a smooth actor stops, and the
  // longer run gives the decay's quiet steps more updates.
  l.smoothness_weight = 5.0F;
  l.smoothness_std = 0.02F;
  l.lr_decay_start = 40000;
  l.lr_decay_end = 79960;
  l.lr_final_fraction = 0.1F;
  return l;
}

std::string_view to_string(ParamGroup group) { return schema::name_of(param_group_names, group); }

std::vector<KeyDescription> describe_keys(const TrainConfig& config) {
  std::vector<KeyDescription> keys;
  for_each_train_param(config, [&](ParamGroup group, const auto& spec, const auto& field) {
    keys.push_back({std::string(spec.key), group, schema::help_of(spec),
                    schema::range_text(spec, field), schema::value_text(spec, field)});
  });
  return keys;
}

std::map<std::string, std::string> value_texts(const TrainConfig& config) {
  std::map<std::string, std::string> texts;
  for_each_train_param(config, [&](ParamGroup, const auto& spec, const auto& field) {
    texts.emplace(spec.key, schema::value_text(spec, field));
  });
  return texts;
}

maddpg::MaddpgConfig learner_config(const TrainConfig& config) {
  maddpg::MaddpgConfig l = config.learner;
  l.num_agents = config.env.num_robots;
  l.obs_dim = envs::observation_dim(config.env);
  if (envs::near_error_on(config.env)) {
    // The near-error fields are the error times k: the smoothness noise on them is k times the
    // noise on the error's own fields.
    l.smoothness_input_scale.assign(static_cast<std::size_t>(l.obs_dim), 1.0F);
    const auto near = static_cast<std::size_t>(envs::near_error_field(config.env.num_robots));
    l.smoothness_input_scale[near] = config.env.near_error_gain;
    l.smoothness_input_scale[near + 1] = config.env.near_error_gain;
  }
  l.act_dim = 2;
  l.action_scale = config.env.v_max;
  l.max_act_batch = config.run.formations;
  l.seed = config.run.seed;
  return l;
}

bool may_change_on_resume(std::string_view key) {
  for (const std::string_view k :
       {"iterations", "threads", "backend", "kernel-isa", "plot", "eval-episodes"}) {
    if (k == key) return true;
  }
  return false;
}

void apply_value(TrainConfig& config, std::string_view key, std::string_view text,
                 const std::string& where) {
  bool found = false;
  for_each_train_param(config, [&](ParamGroup, const auto& spec, auto& field) {
    if (spec.key != key) return;
    found = true;
    try {
      schema::parse_value(spec, field, text);
    } catch (const schema::InvalidValue& e) {
      throw UsageError(where + ": " + e.what());
    }
  });
  if (!found) {
    throw UsageError(where + ": unknown key '" + std::string(key.substr(0, 64)) +
                     "' (formation train --help lists the keys)");
  }
}

void validate(const TrainConfig& config) {
  try {
    envs::validate(config.env);
    schema::check_ranges(config.run,
                         [](const auto& run, auto&& visit) { for_each_param(run, visit); });
    learner_config(config).validate();
    (void)resolve_kernel_isa(config.run.kernel_isa);
    replay::validate(
        {config.env.num_robots, envs::observation_dim(config.env), 2, config.run.replay_capacity});
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("config: ") + e.what());
  }
}

}  // namespace formation::trainer
