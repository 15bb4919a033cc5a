// The C++ side of test_env.py's bit comparisons.
//
//   formation_python_bits_helper B SEED STEPS OBS_OUT [ACTOR_OUT ACTIONS_OUT]
//
// Steps envs::FormationBatch (default parameters) with the fixed action sequence below and writes
// the final observations as raw float32 in the batch's layout (obs[(i * O + f) * B + k]). With
// ACTOR_OUT it also writes an actor.bin of small random-weight actors and, to ACTIONS_OUT, their
// actions on those observations as the robots compute them (ActorPolicy::act, one sample at a
// time), as float32 [B, N, 2].
//
// Action of step t, robot i, component c, formation k: ((7t + 3i + 5c + k) mod 11 - 5) * 0.1 in
// double, rounded to float: exact arithmetic, so Python computes the same floats.
#include <cstdio>
#include <exception>
#include <fstream>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/core/actor_export.h"
#include "formation/core/rng.h"
#include "formation/envs/formation_batch.h"
#include "formation/envs/formation_params_schema.h"
#include "formation/envs/robot_model.h"
#include "formation/par/parallel.h"

namespace {

void write_floats(const char* path, const std::vector<float>& values) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(values.data()),
            static_cast<std::streamsize>(values.size() * sizeof(float)));
  if (!out) throw std::runtime_error(std::string(path) + ": cannot write");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5 && argc != 7) {
    std::fprintf(stderr, "usage: %s B SEED STEPS OBS_OUT [ACTOR_OUT ACTIONS_OUT]\n", argv[0]);
    return 2;
  }
  try {
    const int b = std::stoi(argv[1]);
    const auto seed = std::stoull(argv[2]);
    const int steps = std::stoi(argv[3]);
    const formation::envs::FormationParams params;
    formation::par::Executor executor;
    formation::envs::FormationBatch batch(params, b, seed);
    const int n = batch.num_robots();
    const int o = batch.observation_dim();
    std::vector<float> actions(static_cast<std::size_t>(batch.action_size()));
    for (int t = 0; t < steps; ++t) {
      for (int i = 0; i < n; ++i) {
        for (int c = 0; c < 2; ++c) {
          for (int k = 0; k < b; ++k) {
            actions[static_cast<std::size_t>((i * 2 + c) * b + k)] =
                static_cast<float>(((7 * t + 3 * i + 5 * c + k) % 11 - 5) * 0.1);
          }
        }
      }
      batch.step(executor, actions);
    }
    const auto obs = batch.observations();
    write_floats(argv[4], std::vector<float>(obs.begin(), obs.end()));
    if (argc == 7) {
      formation::ActorExport actors;
      actors.num_robots = n;
      actors.observation_dim = o;
      actors.observation_layout = formation::envs::observation_layout(params);
      actors.env_params = formation::envs::param_texts(params);
      formation::rng::Lane rng(seed, formation::rng::Stream::test, 0);
      for (int i = 0; i < n; ++i) {
        const formation::MlpShape shape{{o, 16, 2},
                                        {formation::Activation::relu, formation::Activation::tanh}};
        std::vector<float> weights(static_cast<std::size_t>(formation::param_count(shape)));
        for (float& w : weights) w = rng.next_uniform(-0.5F, 0.5F);
        actors.shapes.push_back(shape);
        actors.params.push_back(weights);
        actors.action_scale.push_back(params.v_max);
      }
      formation::save_actor_export(argv[5], actors);
      std::vector<float> acted(static_cast<std::size_t>(b) * n * 2);
      for (int i = 0; i < n; ++i) {
        formation::ActorPolicy policy(actors, i);
        std::vector<float> x(static_cast<std::size_t>(o));
        for (int k = 0; k < b; ++k) {
          for (int f = 0; f < o; ++f) x[f] = obs[static_cast<std::size_t>((i * o + f) * b + k)];
          policy.act(x,
                     std::span<float>(acted).subspan(static_cast<std::size_t>(k * n + i) * 2, 2));
        }
      }
      write_floats(argv[6], acted);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
