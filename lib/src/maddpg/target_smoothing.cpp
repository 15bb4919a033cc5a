// MATD3's target-policy smoothing noise (TD3): counter-keyed, so update() adds the same noise to
// a'_j of a sample whichever block, thread or rank computes that sample's critic target.
#include <algorithm>
#include <array>
#include <stdexcept>
#include <string>

#include "formation/core/rng.h"
#include "formation/lib/maddpg/maddpg.h"

namespace formation::maddpg {

void target_smoothing_noise(const MaddpgConfig& config, std::int64_t update_count, int agent,
                            std::int64_t row, std::span<float> noise) {
  const int ad = config.act_dim;
  if (static_cast<std::int64_t>(noise.size()) < ad) {
    throw std::invalid_argument("target_smoothing_noise: " + std::to_string(noise.size()) +
                                " values for act_dim " + std::to_string(ad));
  }
  const float sigma = config.target_noise_std * config.action_scale;
  const float clip = config.target_noise_clip * config.action_scale;
  // act_dim <= 64 (validate): 32 pairs use 16 of the lane's 256 counters.
  rng::Lane lane(config.seed, rng::Stream::target_smoothing, static_cast<std::uint32_t>(row),
                 static_cast<std::uint64_t>(update_count * config.num_agents + agent) << 8U);
  for (int c = 0; c < ad; c += 2) {
    const std::uint32_t wa = lane.next_word();
    const std::uint32_t wb = lane.next_word();
    const std::array<float, 2> z = rng::normal_pair(wa, wb);
    for (int e = 0; e < 2 && c + e < ad; ++e) {
      noise[static_cast<std::size_t>(c + e)] =
          std::clamp(sigma * z[static_cast<std::size_t>(e)], -clip, clip);
    }
  }
}



void smoothness_noise(const MaddpgConfig& config, std::int64_t update_count, int agent,
                      std::int64_t row, std::span<float> noise) {
  const int od = config.obs_dim;
  if (static_cast<std::int64_t>(noise.size()) < od) {
    throw std::invalid_argument("smoothness_noise: " + std::to_string(noise.size()) +
                                " values for obs_dim " + std::to_string(od));
  }
  // obs_dim <= 4096 (validate): its pairs use at most 2048 of the 4096 counters per (update,
  // agent).
  rng::Lane lane(config.seed, rng::Stream::smoothness, static_cast<std::uint32_t>(row),
                 static_cast<std::uint64_t>(update_count * config.num_agents + agent) << 12U);
  for (int c = 0; c < od; c += 2) {
    const std::uint32_t wa = lane.next_word();
    const std::uint32_t wb = lane.next_word();
    const std::array<float, 2> z = rng::normal_pair(wa, wb);
    for (int e = 0; e < 2 && c + e < od; ++e) {
      const auto f = static_cast<std::size_t>(c + e);
      const float scale =
          config.smoothness_input_scale.empty() ? 1.0F : config.smoothness_input_scale[f];
      noise[f] = (config.smoothness_std * scale) * z[static_cast<std::size_t>(e)];
    }
  }
}

}  // namespace formation::maddpg
