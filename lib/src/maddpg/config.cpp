#include "formation/lib/maddpg/config.h"

#include <sstream>
#include <stdexcept>

namespace formation::maddpg {

std::string_view to_string(PolicyKnowledge mode) {
  return mode == PolicyKnowledge::known ? "known" : "inferred";
}

std::string_view to_string(Algo algo) { return algo == Algo::maddpg ? "maddpg" : "ddpg"; }

PolicyKnowledge policy_knowledge_from_string(std::string_view name) {
  if (name == "known") return PolicyKnowledge::known;
  if (name == "inferred") return PolicyKnowledge::inferred;
  throw std::invalid_argument("maddpg.policy_knowledge: '" + std::string(name) +
                              "' is not one of known, inferred");
}

Algo algo_from_string(std::string_view name) {
  if (name == "maddpg") return Algo::maddpg;
  if (name == "ddpg") return Algo::ddpg;
  throw std::invalid_argument("maddpg.algo: '" + std::string(name) +
                              "' is not one of maddpg, ddpg");
}

namespace {

template <class V>
void check_range(const char* key, V value, V lo, V hi, const char* range) {
  // Written so that NaN fails too.
  if (!(value >= lo && value <= hi)) {
    std::ostringstream msg;
    msg << "maddpg." << key << ": " << value << " is outside the valid range " << range;
    throw std::invalid_argument(msg.str());
  }
}

void check_hidden(const char* key, const std::vector<int>& hidden) {
  if (hidden.empty() || hidden.size() > 8) {
    throw std::invalid_argument(std::string("maddpg.") + key + ": " +
                                std::to_string(hidden.size()) +
                                " hidden layers is outside the valid range 1..8");
  }
  for (int h : hidden) check_range(key, h, 1, 4096, "1..4096 per layer");
}

}  // namespace

void MaddpgConfig::validate() const {
  check_range("num_agents", num_agents, 1, 64, "1..64");
  check_range("obs_dim", obs_dim, 1, 4096, "1..4096");
  check_range("act_dim", act_dim, 1, 64, "1..64");
  check_range("action_scale", action_scale, 1e-6F, 1e6F, "1e-6..1e6");
  check_hidden("actor_hidden", actor_hidden);
  check_hidden("critic_hidden", critic_hidden);
  check_hidden("approx_hidden", approx_hidden);
  check_range("lr_actor", lr_actor, 0.0F, 1.0F, "0..1");
  check_range("lr_critic", lr_critic, 0.0F, 1.0F, "0..1");
  check_range("lr_approx", lr_approx, 0.0F, 1.0F, "0..1");
  check_range("gamma", gamma, 0.0F, 1.0F, "0..1");
  check_range("tau", tau, 0.0F, 1.0F, "0..1");
  check_range("batch_size", batch_size, 1, 1 << 20, "1..1048576");
  check_range("block_size", block_size, 1, 1 << 20, "1..1048576");
  check_range("grad_clip", grad_clip, 0.0F, 1e9F, "0..1e9 (0 = off)");
  check_range("noise_std_initial", noise_std_initial, 0.0F, 1e6F, "0..1e6");
  check_range("noise_std_final", noise_std_final, 0.0F, 1e6F, "0..1e6");
  check_range<std::int64_t>("noise_decay_steps", noise_decay_steps, 0, std::int64_t{1} << 48,
                            "0..2^48");
  check_range("entropy_lambda", entropy_lambda, 0.0F, 1e3F, "0..1e3");
  check_range<std::int64_t>("lr_decay_start", lr_decay_start, 0, std::int64_t{1} << 48, "0..2^48");
  check_range<std::int64_t>("lr_decay_end", lr_decay_end, 0, std::int64_t{1} << 48, "0..2^48");
  check_range("lr_final_fraction", lr_final_fraction, 0.0F, 1.0F, "0..1");
  check_range<std::int64_t>("approx_window", approx_window, 0, 100'000'000,
                            "0..100000000 (0 = the whole replay buffer)");
  check_range("approx_std_min", approx_std_min, 1e-6F, 1e3F, "1e-6..1e3");
  check_range("approx_std_max", approx_std_max, approx_std_min * 1.001F, 1e3F,
              "(approx_std_min, 1e3]");
  check_range("max_act_batch", max_act_batch, 1, 1 << 24, "1..16777216");
  if (policy_knowledge == PolicyKnowledge::inferred && algo == Algo::ddpg) {
    throw std::invalid_argument(
        "maddpg.policy_knowledge: inferred needs algo = maddpg (independent ddpg critics never "
        "see the other agents)");
  }
  if (static_cast<std::uint8_t>(policy_knowledge) > 1) {
    throw std::invalid_argument("maddpg.policy_knowledge: not one of known, inferred");
  }
  if (static_cast<std::uint8_t>(algo) > 1) {
    throw std::invalid_argument("maddpg.algo: not one of maddpg, ddpg");
  }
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
