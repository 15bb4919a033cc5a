#include "formation/trainer/trainer_state.h"

#include <algorithm>
#include <cstring>

#include "formation/core/build_info.h"
#include "formation/envs/formation_params_schema.h"
#include "formation/envs/robot_model.h"

namespace formation::trainer {

bool fits_latest_samples(const TrainConfig& c) {
  return c.learner.policy_knowledge == maddpg::PolicyKnowledge::inferred &&
         c.learner.algo == maddpg::Algo::maddpg && c.learner.approx_window > 0;
}

TrainerState::TrainerState(const TrainConfig& c)
    : config(c),
      executor(par::ExecutorConfig{c.run.threads, c.run.backend}),
      batch(c.env, c.run.formations, c.run.seed, rng::Stream::initial_state, c.run.env_block_size),
      learner(maddpg::make_learner(learner_config(c))),
      replay(replay::ReplayLayout{c.env.num_robots, envs::observation_dim(c.env), 2,
                                  c.run.replay_capacity}),
      minibatch(replay.layout(), c.learner.batch_size),
      indices(static_cast<std::size_t>(c.learner.batch_size)),
      approx_samples(replay.layout(), fits_latest_samples(c) ? c.learner.batch_size : 0),
      approx_indices(static_cast<std::size_t>(fits_latest_samples(c) ? c.learner.batch_size : 0)),
      actions(static_cast<std::size_t>(batch.action_size())),
      observations_before(static_cast<std::size_t>(batch.observation_size())) {}

void train_iteration(TrainerState& s, const par::RankGroup* ranks) {
  const int B = s.batch.num_formations();
  const auto obs = s.batch.observations();
  std::copy(obs.begin(), obs.end(), s.observations_before.begin());
  maddpg::act(s.learner, s.executor, s.observations_before.data(), B, s.counters.iteration,
              /*explore=*/true, s.actions.data());
  s.batch.step(s.executor, s.actions);

  replay::TransitionBatch transitions;
  transitions.obs = s.observations_before;
  transitions.act = s.actions;
  transitions.rew = s.batch.rewards();
  transitions.next_obs = s.batch.next_observations();
  transitions.terminal = s.batch.terminal();
  transitions.size = B;
  s.replay.add_batch(transitions);

  // Finished episodes and collisions, summed serially in formation order (deterministic).
  const auto ends = s.batch.episode_end();
  const auto pairs = s.batch.collision_pairs();
  for (int k = 0; k < B; ++k) {
    s.window.collision_pair_steps += pairs[static_cast<std::size_t>(k)];
    if (ends[static_cast<std::size_t>(k)] == 0) continue;
    const envs::EpisodeSummary e = s.batch.completed_episode(k);
    s.window.episodes += 1;
    s.window.sum_return += static_cast<double>(e.mean_return);
    s.window.sum_final_error += static_cast<double>(e.final_error);
    s.window.collided_episodes += e.collided ? 1 : 0;
    s.counters.episodes += 1;
  }

  s.counters.iteration += 1;
  s.counters.env_steps += B;

  const bool warm = s.counters.iteration > s.config.run.warmup_iterations &&
                    s.replay.size() >= s.config.learner.batch_size;
  if (!warm) return;
  const bool latest = fits_latest_samples(s.config);
  const maddpg::MinibatchView view = latest
                                         ? maddpg::minibatch_view(s.minibatch, s.approx_samples)
                                         : maddpg::minibatch_view(s.minibatch);
  for (int u = 0; u < s.config.run.updates_per_iteration; ++u) {
    s.replay.sample_indices(s.config.run.seed, static_cast<std::uint64_t>(s.counters.updates),
                            s.indices);
    s.replay.gather(s.indices, s.executor, s.minibatch.view());
    if (latest) {
      s.replay.sample_recent_indices(s.config.run.seed,
                                     static_cast<std::uint64_t>(s.counters.updates),
                                     s.config.learner.approx_window, s.approx_indices);
      s.replay.gather(s.approx_indices, s.executor, s.approx_samples.view());
    }
    const maddpg::UpdateMetrics m = maddpg::update(s.learner, s.executor, view, ranks);
    s.counters.updates += 1;
    s.window.updates += 1;
    s.window.sum_critic_loss += m.critic_loss;
    s.window.sum_actor_loss += m.actor_loss;
    s.window.sum_approx_loss += m.approx_loss;
    s.window.sum_approx_distance += m.approx_distance;
  }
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
  m.episode_reward = ne > 0 ? w.sum_return / ne : std::nan("");
  m.formation_error = ne > 0 ? w.sum_final_error / ne : std::nan("");
  m.collision_fraction = ne > 0 ? static_cast<double>(w.collided_episodes) / ne : std::nan("");
  m.collisions_per_episode =
      ne > 0 ? static_cast<double>(w.collision_pair_steps) / ne : std::nan("");
  m.critic_loss = nu > 0 ? w.sum_critic_loss / nu : std::nan("");
  m.actor_loss = nu > 0 ? w.sum_actor_loss / nu : std::nan("");
  m.approx_loss = nu > 0 ? w.sum_approx_loss / nu : std::nan("");
  m.approx_distance = nu > 0 ? w.sum_approx_distance / nu : std::nan("");
  m.noise_std = static_cast<double>(maddpg::noise_std(s.learner.config, s.counters.iteration));
  m.steps_per_second = steps_per_second;
  s.window = MetricWindow{};
  return m;
}

ActorExport make_actor_export(const TrainerState& s) {
  ActorExport a = maddpg::export_actors(s.learner, s.config.run.export_actor);
  a.observation_layout = envs::observation_layout(s.config.env);
  a.env_params = envs::param_texts(s.config.env);
  a.build_fingerprint = build_info::fingerprint;
  a.seed = s.config.run.seed;
  a.iteration = static_cast<std::uint64_t>(s.counters.iteration);
  return a;
}

}  // namespace formation::trainer
