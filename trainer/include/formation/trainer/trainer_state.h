// The whole state of a training run and one iteration of the batch-parallel loop (design.md §2):
// step all B formations once with the actors (+ exploration noise), store the B joint
// transitions, run U gradient updates. Everything is allocated at construction.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "formation/core/actor_export.h"
#include "formation/envs/formation_batch.h"
#include "formation/lib/maddpg/maddpg.h"
#include "formation/lib/replay.h"
#include "formation/par/parallel.h"
#include "formation/trainer/config.h"
#include "formation/trainer/metrics.h"

namespace formation::trainer {

struct TrainCounters {
  std::int64_t iteration = 0;  // completed iterations
  std::int64_t env_steps = 0;  // formation-steps (B per iteration)
  std::int64_t episodes = 0;   // completed training episodes
  std::int64_t updates = 0;    // gradient updates (the minibatch stream's counter)
};

// Sums since the last metrics line; part of the checkpoint so a resumed run logs the same lines.
struct MetricWindow {
  std::int64_t episodes = 0;
  double sum_return = 0;
  double sum_final_error = 0;
  std::int64_t collided_episodes = 0;
  std::int64_t collision_pair_steps = 0;
  std::int64_t updates = 0;
  double sum_critic_loss = 0;
  double sum_actor_loss = 0;
  double sum_approx_loss = 0;
  double sum_approx_distance = 0;
};

struct TrainerState {
  explicit TrainerState(const TrainConfig& config);

  TrainConfig config;
  par::Executor executor;
  envs::FormationBatch batch;
  maddpg::MaddpgLearner learner;
  replay::ReplayBuffer replay;
  replay::Minibatch minibatch;
  std::vector<std::int64_t> indices;
  // Inferred mode with approx-window > 0: the approximations' latest samples (else unused, 0 rows).
  replay::Minibatch approx_samples;
  std::vector<std::int64_t> approx_indices;
  std::vector<float> actions;
  std::vector<float> observations_before;
  TrainCounters counters;
  MetricWindow window;
};

// One iteration: act, step, store, update (after the warm-up), count finished episodes.
// True when the approximations fit their own latest samples (inferred maddpg, approx-window > 0).
bool fits_latest_samples(const TrainConfig& config);

// One iteration. With ranks (several), every rank calls it on the same state and the updates'
// gradient blocks are spread over them (maddpg::update): the state stays identical on every rank.
void train_iteration(TrainerState& state, const par::RankGroup* ranks = nullptr);

// The metrics line of the window so far (then the window restarts).
MetricsLine close_window(TrainerState& state, double steps_per_second);

// The actors as deploy/ and eval read them.
ActorExport make_actor_export(const TrainerState& state);

}  // namespace formation::trainer
