// Test actors: an ActorExport with seeded random weights for the env's observation layout, so
// the deploy tests exercise the real loader, inference and validation without a trained run.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include <unistd.h>

#include "formation/core/actor_export.h"
#include "formation/core/build_info.h"
#include "formation/core/rng.h"
#include "formation/envs/formation_params_schema.h"
#include "formation/envs/robot_model.h"

namespace formation::deploy::testing {

inline ActorExport random_actor_export(const envs::FormationParams& params, std::uint64_t seed,
                                       int hidden = 64, float weight_scale = 0.3F) {
  ActorExport a;
  a.num_robots = params.num_robots;
  a.observation_dim = envs::observation_dim(params);
  a.observation_layout = envs::observation_layout(params);
  for (int i = 0; i < a.num_robots; ++i) {
    MlpShape shape{{a.observation_dim, hidden, hidden, 2},
                   {Activation::relu, Activation::relu, Activation::tanh}};
    std::vector<float> w(static_cast<std::size_t>(param_count(shape)));
    rng::Lane lane(seed, rng::Stream::test, static_cast<std::uint32_t>(i));
    for (float& x : w) x = lane.next_uniform(-weight_scale, weight_scale);
    a.shapes.push_back(shape);
    a.params.push_back(std::move(w));
    a.action_scale.push_back(params.v_max);
  }
  a.env_params = envs::param_texts(params);
  a.build_fingerprint = build_info::fingerprint;
  a.seed = seed;
  return a;
}

inline std::filesystem::path temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("formation_deploy_test_" + std::to_string(::getpid()) + "_" + name);
}

}  // namespace formation::deploy::testing
