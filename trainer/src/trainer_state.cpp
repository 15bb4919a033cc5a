#include "formation/trainer/trainer_state.h"

#include <algorithm>
#include <cstring>

#include "formation/core/build_info.h"

namespace formation::trainer {

TrainerState::TrainerState(const TrainConfig& c)
    : config(c),
      executor(par::ExecutorConfig{c.run.threads, c.run.backend}),
      env(make_env(c)),
      learner(make_learner(c)),
      replay(replay::ReplayLayout{env->num_agents(), env->observation_dim(), env->action_dim(),
                                  c.run.replay_capacity}),
      actions(static_cast<std::size_t>(env->num_instances()) *
              static_cast<std::size_t>(env->num_agents() * env->action_dim())),
      observations_before(static_cast<std::size_t>(env->num_instances()) *
                          static_cast<std::size_t>(env->num_agents() * env->observation_dim())) {}

std::string train_iteration(TrainerState& s, const par::RankGroup* ranks) {
  const int B = s.env->num_instances();
  const auto obs = s.env->observations();
  std::copy(obs.begin(), obs.end(), s.observations_before.begin());
  s.learner->act(s.executor, s.observations_before, B, s.counters.iteration, /*explore=*/true,
                 s.actions);
  s.env->step(s.executor, s.actions);

  replay::TransitionBatch transitions;
  transitions.obs = s.observations_before;
  transitions.act = s.actions;
  transitions.rew = s.env->rewards();
  transitions.next_obs = s.env->next_observations();
  transitions.terminal = s.env->terminal();
  transitions.episode_end = s.env->episode_end();
  transitions.size = B;
  s.replay.add_batch(transitions);

  // Finished episodes and safety violations, summed serially in instance order (deterministic).
  const auto ends = s.env->episode_end();
  const auto violations = s.env->safety_violations();
  for (int k = 0; k < B; ++k) {
    s.window.collision_pair_steps += violations[static_cast<std::size_t>(k)];
    if (ends[static_cast<std::size_t>(k)] == 0) continue;
    const EpisodeRecord e = s.env->completed_episode(k);
    s.window.episodes += 1;
    s.window.sum_return += static_cast<double>(e.mean_return);
    s.window.sum_final_error += static_cast<double>(e.final_error);
    s.window.collided_episodes += e.failed_safety ? 1 : 0;
    s.counters.episodes += 1;
  }

  s.counters.iteration += 1;
  s.counters.env_steps += B;

  const bool warm = s.counters.iteration > s.config.run.warmup_iterations &&
                    s.replay.size() >= s.config.learner.batch_size;
  if (!warm) return {};
  for (int u = 0; u < s.config.run.updates_per_iteration; ++u) {
    const bool actors_stepped = s.learner->steps_actors(s.counters.updates);
    const LearnerMetrics m = s.learner->update(s.executor, s.replay, s.counters.updates, ranks);
    if (!m.non_finite.empty()) return m.non_finite;
    s.counters.updates += 1;
    s.window.updates += 1;
    s.window.sum_critic_loss += m.critic_loss;
    s.window.sum_approx_loss += m.approx_loss;
    if (actors_stepped) {
      s.window.sum_actor_loss += m.actor_loss;
      s.window.sum_approx_distance += m.approx_distance;
    }
  }
  return {};
}

MetricsLine close_window(TrainerState& s, double steps_per_second) {
  MetricsLine m;
  const MetricWindow& w = s.window;
  m.iteration = s.counters.iteration;
  m.env_steps = s.counters.env_steps;
  m.episodes = s.counters.episodes;
  m.interval_episodes = w.episodes;
  const double ne = w.episodes > 0 ? static_cast<double>(w.episodes) : 0.0;
  const double nu = w.updates > 0 ? static_cast<double>(w.updates) : 0.0;
  // The window's updates that stepped the actors, from the update indices (the window holds
  // the last w.updates of them).
  std::int64_t actor_updates = 0;
  for (std::int64_t u = s.counters.updates - w.updates; u < s.counters.updates; ++u) {
    actor_updates += s.learner->steps_actors(u) ? 1 : 0;
  }
  const double na = static_cast<double>(actor_updates);
  m.episode_reward = ne > 0 ? w.sum_return / ne : std::nan("");
  m.formation_error = ne > 0 ? w.sum_final_error / ne : std::nan("");
  m.collision_fraction = ne > 0 ? static_cast<double>(w.collided_episodes) / ne : std::nan("");
  m.collisions_per_episode =
      ne > 0 ? static_cast<double>(w.collision_pair_steps) / ne : std::nan("");
  m.critic_loss = nu > 0 ? w.sum_critic_loss / nu : std::nan("");
  m.actor_loss = na > 0 ? w.sum_actor_loss / na : std::nan("");
  m.approx_loss = nu > 0 ? w.sum_approx_loss / nu : std::nan("");
  m.approx_distance = na > 0 ? w.sum_approx_distance / na : std::nan("");
  m.noise_std = s.learner->exploration_std(s.counters.iteration);
  m.steps_per_second = steps_per_second;
  s.window = MetricWindow{};
  return m;
}

ActorExport make_actor_export(const TrainerState& s) {
  ActorExport a = s.learner->export_actors();
  s.env->describe(a);
  a.build_fingerprint = build_info::fingerprint;
  a.seed = s.config.run.seed;
  a.iteration = static_cast<std::uint64_t>(s.counters.iteration);
  return a;
}

}  // namespace formation::trainer
