// Acting in the environment: batched deterministic actors plus counter-keyed exploration noise.
#include <algorithm>
#include <stdexcept>
#include <string>

#include "formation/core/rng.h"
#include "formation/lib/maddpg/maddpg.h"
#include "workspaces.h"

namespace formation::maddpg {

void act(MaddpgLearner& learner, const par::Executor& executor, const float* obs,
         int num_formations, std::int64_t env_step, bool explore, float* actions) {
  const MaddpgConfig& config = learner.config;
  if (num_formations < 1 || num_formations > config.max_act_batch) {
    throw std::invalid_argument("maddpg.act: num_formations " + std::to_string(num_formations) +
                                " is outside the valid range 1..max_act_batch (" +
                                std::to_string(config.max_act_batch) + ")");
  }
  Workspaces& work = *learner.work;
  const int n_agents = config.num_agents;
  const int od = config.obs_dim;
  const int ad = config.act_dim;
  const std::int64_t formations = num_formations;
  const std::int64_t block = config.block_size;
  const std::int64_t blocks = par::num_blocks_for(formations, block);
  const float scale = config.action_scale;
  const float std_dev = explore ? noise_std(config, env_step) : 0.0F;
  // Equal bounds of 1 leave the schedule's std (and its bits) alone.
  const bool per_formation = !(config.noise_scale_min == 1.0F && config.noise_scale_max == 1.0F);
  executor.for_each_block(n_agents * blocks, [&](std::int64_t task) {
    const auto agent = static_cast<int>(task / blocks);
    const std::int64_t row = (task % blocks) * block;
    const std::int64_t n = std::min(block, formations - row);
    const TrainedNet& actor = learner.agents[static_cast<std::size_t>(agent)].actor;
    nn::MlpWorkspace<float>& ws = work.agents[static_cast<std::size_t>(agent)].act;
    // Agent's observation slice of the env's SoA array: a (formations x obs_dim) matrix.
    nn::mlp_forward<float>(actor.shape, actor.params.data(),
                           nn::const_rows(obs + static_cast<std::int64_t>(agent) * od * formations,
                                          formations, row, n, od),
                           ws, row);
    const nn::ConstMatrixView<float> out = nn::output_rows(ws, row, n);
    float* agent_actions = actions + static_cast<std::int64_t>(agent) * ad * formations;
    if (!explore) {
      for (int c = 0; c < ad; ++c) {
        for (std::int64_t k = 0; k < n; ++k)
          agent_actions[c * formations + row + k] = scale * out(k, c);
      }
      return;
    }
    for (std::int64_t k = 0; k < n; ++k) {
      const std::int64_t formation = row + k;
      const float formation_std =
          per_formation ? std_dev * noise_scale(config, formation) : std_dev;
      rng::Lane lane(config.seed, rng::Stream::exploration, static_cast<std::uint32_t>(formation),
                     static_cast<std::uint64_t>(env_step * n_agents + agent) << 8U);
      for (int c = 0; c < ad; c += 2) {
        const std::uint32_t wa = lane.next_word();
        const std::uint32_t wb = lane.next_word();
        const std::array<float, 2> z = rng::normal_pair(wa, wb);
        for (int e = 0; e < 2 && c + e < ad; ++e) {
          const float a = scale * out(k, c + e) + formation_std * z[static_cast<std::size_t>(e)];
          agent_actions[(c + e) * formations + formation] = std::clamp(a, -scale, scale);
        }
      }
    }
  });
}

}  // namespace formation::maddpg
