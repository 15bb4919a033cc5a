// What the training loop needs of a batched environment: sizes, a step over all its instances,
// the step's outputs as flat arrays, the episodes that ended, and its part of a checkpoint and
// of actor.bin. The loop (trainer_state.cpp) sees only this interface, so another task plugs in
// with an adapter like formation_env.cpp and no change to the loop (docs/extending.md).
//
// Arrays are row-major [instance][agent][...]: observations B x N x O, actions B x N x A,
// rewards B x N, episode_end and terminal B. One virtual call per iteration, not per instance.
#pragma once

#include <cstdint>
#include <memory>
#include <span>

#include "formation/core/actor_export.h"
#include "formation/core/checkpoint_file.h"
#include "formation/par/parallel.h"

namespace formation::trainer {

struct TrainConfig;

// One finished episode, as the metrics report it.
struct EpisodeRecord {
  float mean_return = 0.0F;  // mean over agents of the episode's summed reward
  float final_error = 0.0F;  // the task's error measure at the episode's end
  bool failed_safety = false;  // a safety violation happened (a collision)
};

class BatchEnv {
 public:
  virtual ~BatchEnv() = default;

  virtual int num_instances() const = 0;  // B
  virtual int num_agents() const = 0;     // N
  virtual int observation_dim() const = 0;
  virtual int action_dim() const = 0;

  // Steps every instance with `actions` (B x N x A); instances whose episode ends reset.
  virtual void step(const par::Executor& executor, std::span<const float> actions) = 0;

  // The observations the next actions act on (after the resets of the last step).
  virtual std::span<const float> observations() const = 0;
  // The last step's transition: reward, the observation it led to (before a reset), whether the
  // episode ended there (time limit: bootstrap) and whether it was terminal (no bootstrap).
  virtual std::span<const float> rewards() const = 0;
  virtual std::span<const float> next_observations() const = 0;
  virtual std::span<const std::uint8_t> episode_end() const = 0;
  virtual std::span<const std::uint8_t> terminal() const = 0;
  // Safety violations in the last step, per instance (pairs of robots too close).
  virtual std::span<const std::int32_t> safety_violations() const = 0;
  // The episode instance k finished in the last step (valid where episode_end()[k] != 0).
  virtual EpisodeRecord completed_episode(int instance) const = 0;

  // The env's section of a full checkpoint: everything it needs to continue bit for bit.
  virtual void save(CheckpointWriter& writer) const = 0;
  // Throws CheckpointError naming the file and what is wrong; on an error nothing changes.
  virtual void load(const CheckpointReader& reader) = 0;

  // What actor.bin needs from the env: the observation layout and the env's parameters.
  virtual void describe(ActorExport& actors) const = 0;
};

// The environment of a run: the config's FormationBatch (formation_env.cpp).
std::unique_ptr<BatchEnv> make_env(const TrainConfig& config);

}  // namespace formation::trainer
