// Fuzz target: actor.bin as the trainer reads it (formation eval, inspect, sweep: load_actors):
// the actor export's loader, then the env parameters it carries, then every actor run once.
// The input is the file, read as it is and repaired (checkpoint_repair.h). Expected for bad
// input: CheckpointError from the loader, std::invalid_argument from the env parameters (eval
// reports both as a bad file). Anything else is a finding, and so is an action beyond
// action_scale from an export the loader accepted.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <vector>

#include "checkpoint_repair.h"
#include "formation/core/actor_export.h"
#include "formation/core/checkpoint_file.h"
#include "formation/envs/formation_params_schema.h"

namespace {

using namespace formation;

void read_actors(std::vector<std::byte> bytes) {
  ActorExport actors;
  try {
    actors = actor_export_from_bytes(std::move(bytes), "actor.bin");
  } catch (const CheckpointError&) {
    return;
  }
  try {
    (void)envs::params_from_texts(actors.env_params, "actor.bin");
  } catch (const std::invalid_argument&) {
  }
  // Inference on every actor the loader let through: the tanh head bounds the action by the
  // scale. It may be NaN: finite weights of 1e37 overflow a hidden layer to inf and inf - inf
  // (corpus file overflowing-weights.bin), and the env and the robot apply a non-finite action
  // as zero (envs/robot_model.h), which deploy_actor checks on the robot's commands.
  const std::vector<float> observation(static_cast<std::size_t>(actors.observation_dim), 1.0F);
  for (int robot = 0; robot < actors.num_robots; ++robot) {
    ActorPolicy policy(actors, robot);
    float action[2] = {};
    policy.act(observation, action);
    for (const float a : action) {
      if (std::abs(a) > policy.action_scale()) std::abort();
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  read_actors(fuzz::as_bytes(data, size));
  read_actors(fuzz::repaired_checkpoint(data, size));
  return 0;
}
