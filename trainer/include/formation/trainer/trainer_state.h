// The whole state of a training run and one iteration of the batch-parallel loop (design.md §2):
// step all B instances once with the actors (+ exploration noise), store the B joint
// transitions, run U gradient updates. Everything is allocated at construction. The loop knows
// the env and the learner only through their interfaces.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "formation/core/actor_export.h"
#include "formation/lib/replay.h"
#include "formation/par/parallel.h"
#include "formation/trainer/batch_env.h"
#include "formation/trainer/config.h"
#include "formation/trainer/learner.h"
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

// The run: its config, the env and the learner behind their interfaces (batch_env.h,
// learner.h), the replay buffer between them, counters and the metric window.
struct TrainerState {
  explicit TrainerState(const TrainConfig& config);

  TrainConfig config;
  par::Executor executor;
  std::unique_ptr<BatchEnv> env;
  std::unique_ptr<Learner> learner;
  replay::ReplayBuffer replay;
  std::vector<float> actions;
  std::vector<float> observations_before;
  TrainCounters counters;
  MetricWindow window;
};

// One iteration: act, step, store, U updates (after the warm-up), count finished episodes.
// With ranks (several), every rank calls it on the same state and the updates' gradient blocks
// are spread over them: the state stays identical on every rank. Returns "" or, when an update
// diverged, what is not finite and where (LearnerMetrics::non_finite): the iteration stops
// after that update, its figures stay out of the metric window, and the state is not to be
// saved (every rank returns the same).
std::string train_iteration(TrainerState& state, const par::RankGroup* ranks = nullptr);

// The metrics line of the window so far (then the window restarts).
MetricsLine close_window(TrainerState& state, double steps_per_second);

// The actors as deploy/ and eval read them.
ActorExport make_actor_export(const TrainerState& state);

}  // namespace formation::trainer
