#include "formation/envs/reference_step.h"

#include <algorithm>
#include <cmath>

#include "formation/envs/formation_batch.h"

namespace formation::envs {

namespace {

// Newest first: x enters slot 0, every other slot moves one older, the oldest is dropped.
template <class T>
void push_newest(std::vector<T>& slots, const T& x) {
  if (slots.empty()) return;
  for (std::size_t q = slots.size() - 1; q > 0; --q) slots[q] = slots[q - 1];
  slots[0] = x;
}

}  // namespace

bool reference_initial_state(const FormationModel& model, std::uint64_t seed, rng::Stream stream,
                             std::uint32_t index, std::uint64_t episode, ReferenceFormation& out) {
  const FormationParams& p = model.params;
  const int n = model.num_robots;
  out.robots.assign(static_cast<std::size_t>(n), ReferenceRobot{});
  out.episode_step = 0;
  rng::Lane lane(seed, stream, index, episode << kEpisodeCounterShift);
  const ReferencePoint& start = model.reference_table[0];
  const float w = p.initial_half_width;
  const float pi = 3.14159265358979323846F;
  bool accepted = false;
  for (int attempt = 0; attempt < p.max_initial_attempts && !accepted; ++attempt) {
    for (ReferenceRobot& r : out.robots) {
      r.pose.x = start.x + lane.next_uniform(-w, w);
      r.pose.y = start.y + lane.next_uniform(-w, w);
      r.pose.theta = fastmath::wrap_angle(lane.next_uniform(-pi, pi));
    }
    accepted = true;
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        const float dx = out.robots[static_cast<std::size_t>(j)].pose.x -
                         out.robots[static_cast<std::size_t>(i)].pose.x;
        const float dy = out.robots[static_cast<std::size_t>(j)].pose.y -
                         out.robots[static_cast<std::size_t>(i)].pose.y;
        if (dx * dx + dy * dy < p.initial_min_distance * p.initial_min_distance) {
          accepted = false;
        }
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    ReferenceRobot& r = out.robots[static_cast<std::size_t>(i)];
    r.estimate = initial_estimate(r.pose.x, r.pose.y, p.offsets[static_cast<std::size_t>(i)]);
  }
  // The deploy effects: at rest, the histories hold the start, the actuation is drawn.
  const DeployEffects& fx = p.deploy;
  out.seed = seed;
  out.lane_index = effect_lane_index(stream, index);
  out.episode = episode;
  for (int i = 0; i < n; ++i) {
    ReferenceRobot& r = out.robots[static_cast<std::size_t>(i)];
    r.gate_output = {};
    r.commands.assign(static_cast<std::size_t>(fx.actuation_latency_max_steps), Twist{});
    r.actuation = draw_actuation(fx, seed, out.lane_index, episode, i);
    r.pose_history.assign(static_cast<std::size_t>(fx.observation_delay_steps),
                          reference_observed_pose(model, out, i));
    r.estimate_history.assign(static_cast<std::size_t>(fx.observation_delay_steps), r.estimate);
  }
  return accepted;
}

Pose reference_observed_pose(const FormationModel& model, const ReferenceFormation& formation,
                             int robot) {
  const DeployEffects& fx = model.params.deploy;
  const ReferenceRobot& r = formation.robots[static_cast<std::size_t>(robot)];
  if (!r.pose_history.empty()) return r.pose_history.back();  // k steps old
  if (!pose_noise_on(fx)) return r.pose;
  return measured_pose(
      r.pose, formation.seed, formation.lane_index,
      pose_noise_counter(formation.episode, formation.episode_step, model.num_robots, robot),
      fx.pose_noise_xy, fx.pose_noise_theta);
}

std::vector<float> reference_observations(const FormationModel& model,
                                          const ReferenceFormation& formation) {
  const FormationParams& p = model.params;
  const int n = model.num_robots;
  // The observation is computed from the poses the robots observe (deploy effects: delayed,
  // noisy), the rest of the step from the true ones.
  std::vector<Pose> seen;
  std::vector<float> xs, ys, thetas;
  for (int i = 0; i < n; ++i) {
    seen.push_back(reference_observed_pose(model, formation, i));
    xs.push_back(seen.back().x);
    ys.push_back(seen.back().y);
    thetas.push_back(seen.back().theta);
  }
  std::vector<float> obs(static_cast<std::size_t>(n * model.observation_dim));
  for (int i = 0; i < n; ++i) {
    const ReferenceRobot& r = formation.robots[static_cast<std::size_t>(i)];
    const Pose& own = seen[static_cast<std::size_t>(i)];
    const fastmath::SinCos sc = fastmath::sincos(own.theta);
    const Vec2 hand = hand_point(own.x, own.y, sc.cos, sc.sin, p.hand_offset);
    const Vec2 desired = desired_position(r.estimate, p.offsets[static_cast<std::size_t>(i)]);
    write_observation(i, n, desired, hand, sc.cos, sc.sin, r.last_action, xs.data(), ys.data(),
                      thetas.data(), 1, observation_options(p),
                      obs.data() + i * model.observation_dim, 1);
  }
  return obs;
}

ReferenceStepResult reference_step(const FormationModel& model, ReferenceFormation& formation,
                                   const float* actions) {
  const FormationParams& p = model.params;
  const int n = model.num_robots;
  ReferenceStepResult result;
  const ReferencePoint ref =
      model.reference_table[static_cast<std::size_t>(formation.episode_step)];

  // Move every robot under the limits and the deploy effects.
  const DeployEffects& fx = p.deploy;
  for (int i = 0; i < n; ++i) {
    ReferenceRobot& r = formation.robots[static_cast<std::size_t>(i)];
    const float ax = actions[i * 2 + 0];
    const float ay = actions[i * 2 + 1];
    if (!action_is_finite(ax, ay)) ++result.nonfinite_actions;
    r.last_action = applied_action(ax, ay, p.v_max);
    // The robot converts with the heading it observes (the true one without effects).
    const Pose seen = reference_observed_pose(model, formation, i);
    const fastmath::SinCos sc = fastmath::sincos(seen.theta);
    Twist u = limited_twist(r.last_action, sc.cos, sc.sin, p.hand_offset, p.omega_max);
    if (fx.gate) {
      u = gate_twist(u, r.gate_output, gate_step(fx, p.dt));
      r.gate_output = u;
    }
    if (actuation_latency_on(fx)) {
      const Twist command = u;
      if (r.actuation.latency > 0)
        u = r.commands[static_cast<std::size_t>(r.actuation.latency - 1)];
      push_newest(r.commands, command);
    }
    if (actuation_scale_on(fx)) u = scaled_twist(u, r.actuation.scale);
    r.last_twist = u;
    if (!r.pose_history.empty()) {  // this step's measurement, before the robot moves
      const Pose measured =
          pose_noise_on(fx)
              ? measured_pose(r.pose, formation.seed, formation.lane_index,
                              pose_noise_counter(formation.episode, formation.episode_step, n, i),
                              fx.pose_noise_xy, fx.pose_noise_theta)
              : r.pose;
      push_newest(r.pose_history, measured);
    }
    r.pose = integrate_unicycle(r.pose, r.last_twist, p.dt);
  }

  // Consensus from the old estimates; with an observation delay of k the neighbours' are k steps
  // old (they arrive with their poses).
  std::vector<Estimate> old;
  for (const ReferenceRobot& r : formation.robots) old.push_back(r.estimate);
  for (int i = 0; i < n; ++i) {
    std::vector<Estimate> neighbour_estimates;
    for (int m = model.neighbour_begin[static_cast<std::size_t>(i)];
         m < model.neighbour_begin[static_cast<std::size_t>(i) + 1]; ++m) {
      const auto j = static_cast<std::size_t>(model.neighbours[static_cast<std::size_t>(m)]);
      const ReferenceRobot& neighbour = formation.robots[j];
      neighbour_estimates.push_back(
          neighbour.estimate_history.empty() ? old[j] : neighbour.estimate_history.back());
    }
    formation.robots[static_cast<std::size_t>(i)].estimate = consensus_update(
        old[static_cast<std::size_t>(i)], neighbour_estimates.data(),
        static_cast<int>(neighbour_estimates.size()),
        model.informed_gain[static_cast<std::size_t>(i)], ref, p.consensus_gain, p.dt);
  }
  for (int i = 0; i < n; ++i) {
    push_newest(formation.robots[static_cast<std::size_t>(i)].estimate_history,
                old[static_cast<std::size_t>(i)]);
  }
  ++formation.episode_step;

  // Errors.
  std::vector<float> error(static_cast<std::size_t>(n));
  float sum_error = 0.0F;
  float sum_axle = 0.0F;
  for (int i = 0; i < n; ++i) {
    const ReferenceRobot& r = formation.robots[static_cast<std::size_t>(i)];
    const fastmath::SinCos sc = fastmath::sincos(r.pose.theta);
    const Vec2 hand = hand_point(r.pose.x, r.pose.y, sc.cos, sc.sin, p.hand_offset);
    const Vec2 desired = desired_position(r.estimate, p.offsets[static_cast<std::size_t>(i)]);
    const float ex = desired.x - hand.x;
    const float ey = desired.y - hand.y;
    const float px = desired.x - r.pose.x;
    const float py = desired.y - r.pose.y;
    error[static_cast<std::size_t>(i)] = std::sqrt(ex * ex + ey * ey);
    sum_error += error[static_cast<std::size_t>(i)];
    sum_axle += std::sqrt(px * px + py * py);
  }
  result.formation_error = sum_error * (1.0F / static_cast<float>(n));
  result.axle_error = sum_axle * (1.0F / static_cast<float>(n));

  // Pairs.
  std::vector<int> too_close(static_cast<std::size_t>(n), 0);
  float min_d2 = INFINITY;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const Pose& a = formation.robots[static_cast<std::size_t>(i)].pose;
      const Pose& b = formation.robots[static_cast<std::size_t>(j)].pose;
      const float dx = b.x - a.x;
      const float dy = b.y - a.y;
      const float d2 = dx * dx + dy * dy;
      if (d2 < p.r_safe * p.r_safe) {
        ++too_close[static_cast<std::size_t>(i)];
        ++too_close[static_cast<std::size_t>(j)];
      }
      if (d2 < p.r_col * p.r_col) ++result.collision_pairs;
      min_d2 = std::fmin(min_d2, d2);
    }
  }
  result.min_distance = std::sqrt(min_d2);

  for (int i = 0; i < n; ++i) {
    result.rewards.push_back(
        agent_reward(error[static_cast<std::size_t>(i)], too_close[static_cast<std::size_t>(i)],
                     formation.robots[static_cast<std::size_t>(i)].last_action, reward_weights(p)));
  }
  result.observations = reference_observations(model, formation);
  result.episode_end = formation.episode_step >= p.horizon;
  return result;
}

}  // namespace formation::envs
