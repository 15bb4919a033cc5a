#include "formation/lib/maddpg/config.h"

#include "formation/lib/maddpg/config_schema.h"

#include <sstream>

#include <stdexcept>
#include "formation/core/rng.h"

namespace formation::maddpg {

std::string_view to_string(PolicyKnowledge mode) {
  return schema::name_of(policy_knowledge_names, mode);
}

std::string_view to_string(Algo algo) { return schema::name_of(algo_names, algo); }

namespace {

template <class V>
void check_range(const char* key, V value, V lo, V hi, const char* range) {
  // Written so that NaN fails too.
  if (!(value >= lo && value <= hi)) {
    std::ostringstream msg;
    msg << key << ": " << value << " is outside the valid range " << range;
    throw std::invalid_argument(msg.str());
  }
}

}  // namespace

void MaddpgConfig::validate() const {
  schema::check_ranges(*this,
                       [](const auto& config, auto&& visit) { for_each_param(config, visit); });
  check_range("num_agents", num_agents, 1, 64, "[1, 64]");
  check_range("obs_dim", obs_dim, 1, 4096, "[1, 4096]");
  check_range("act_dim", act_dim, 1, 64, "[1, 64]");
  check_range("action_scale", action_scale, 1e-6F, 1e6F, "[1e-06, 1e+06]");
  check_range("max_act_batch", max_act_batch, 1, 1 << 24, "[1, 16777216]");
  if (!smoothness_input_scale.empty()) {
    if (static_cast<int>(smoothness_input_scale.size()) != obs_dim) {
      throw std::invalid_argument(
          "smoothness_input_scale: " + std::to_string(smoothness_input_scale.size()) +
          " entries; valid: none or obs_dim = " + std::to_string(obs_dim));
    }
    for (const float scale : smoothness_input_scale) {
      check_range("smoothness_input_scale", scale, 0.0F, 1e6F, "[0, 1e+06]");
    }
  }
  if (!(approx_std_max > approx_std_min * 1.001F)) {
    throw std::invalid_argument("approx-std-max: " + std::to_string(approx_std_max) +
                                " is outside the valid range (approx-std-min, 1e+03]");
  }
  if (!(noise_scale_min <= noise_scale_max)) {
    throw std::invalid_argument("noise-scale-min: " + std::to_string(noise_scale_min) +
                                " is outside the valid range [0, noise-scale-max = " +
                                std::to_string(noise_scale_max) + "]");
  }
  if (policy_knowledge == PolicyKnowledge::inferred && algo == Algo::ddpg) {
    throw std::invalid_argument(
        "policy-knowledge: inferred needs algo = maddpg or matd3 (valid with ddpg: known; "
        "independent ddpg critics never see the other agents)");
  }
}

bool steps_actors(const MaddpgConfig& config, std::int64_t update_count) {
  return config.algo != Algo::matd3 || (update_count + 1) % config.policy_delay == 0;
}

float noise_std(const MaddpgConfig& config, std::int64_t env_step) {
  if (config.noise_decay_steps <= 0 || env_step >= config.noise_decay_steps) {
    return config.noise_std_final;
  }
  const double frac = static_cast<double>(env_step < 0 ? 0 : env_step) /
                      static_cast<double>(config.noise_decay_steps);
  return static_cast<float>(static_cast<double>(config.noise_std_initial) +
                            frac * (static_cast<double>(config.noise_std_final) -
                                    static_cast<double>(config.noise_std_initial)));
}

float noise_scale(const MaddpgConfig& config, std::int64_t formation) {
  if (config.noise_scale_min == config.noise_scale_max) return config.noise_scale_max;
  const std::uint32_t word = rng::philox_words(config.seed, rng::Stream::exploration_scale,
                                               static_cast<std::uint32_t>(formation), 0)[0];
  return rng::uniform(word, config.noise_scale_min, config.noise_scale_max);
}

float learning_rate_factor(const MaddpgConfig& config, std::int64_t update_count) {
  if (config.lr_decay_end <= config.lr_decay_start || update_count <= config.lr_decay_start) {
    return 1.0F;
  }
  if (update_count >= config.lr_decay_end) return config.lr_final_fraction;
  const double frac = static_cast<double>(update_count - config.lr_decay_start) /
                      static_cast<double>(config.lr_decay_end - config.lr_decay_start);
  return static_cast<float>(1.0 + frac * (static_cast<double>(config.lr_final_fraction) - 1.0));
}

}  // namespace formation::maddpg
