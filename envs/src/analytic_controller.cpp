#include "formation/envs/analytic_controller.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/core/percentile.h"
#include "formation/envs/deploy_effects.h"

namespace formation::envs {

namespace {

void require_positive(const char* key, float value) {
  if (!(value > 0.0F) || !std::isfinite(value)) {
    throw std::invalid_argument(std::string(key) + ": " + format_value(static_cast<double>(value)) +
                                " is outside the valid range (0, inf)");
  }
}

}  // namespace

void validate(const AnalyticControllerParams& c) {
  require_positive("controller.gain", c.gain);
  if (c.avoidance) {
    require_positive("controller.avoidance_gain", c.avoidance_gain);
    require_positive("controller.avoidance_radius", c.avoidance_radius);
  }
}

void analytic_actions(const par::Executor& executor, const FormationBatch& batch,
                      const AnalyticControllerParams& controller, std::span<float> actions) {
  if (static_cast<std::int64_t>(actions.size()) != batch.action_size()) {
    throw std::invalid_argument("actions: " + std::to_string(actions.size()) +
                                " floats, expected " + std::to_string(batch.action_size()));
  }
  const FormationModel& model = batch.model();
  const FormationParams& p = model.params;
  const FormationState& s = batch.state();
  const float* obs = batch.observations().data();  // fields 2, 3: each robot's heading cos/sin
  // The controller reads the true state; with measured observations (deploy effects) fields 2
  // and 3 hold the measured heading, so it takes the true heading's sincos itself.
  const bool true_heading = measured_observations(batch.params().deploy);
  const std::int64_t obs_dim = model.observation_dim;
  const int n = model.num_robots;
  const std::int64_t b = batch.num_formations();
  const std::int64_t block_size = batch.block_size();
  const bool static_reference = p.reference.kind == ReferenceKind::static_point;
  const float gain = controller.gain;
  const bool feed_forward = controller.feed_forward && !static_reference;
  float* out = actions.data();
  executor.for_each_block(par::num_blocks_for(b, block_size), [&](std::int64_t block) {
    const std::int64_t k0 = block * block_size;
    const std::int64_t len = std::min(block_size, b - k0);
    for (int i = 0; i < n; ++i) {
      const std::int64_t at = i * b + k0;
      const float* __restrict x = s.robot_x.data() + at;
      const float* __restrict y = s.robot_y.data() + at;
      const float* __restrict cs = obs + (i * obs_dim + 2) * b + k0;
      const float* __restrict sn = obs + (i * obs_dim + 3) * b + k0;
      const float* __restrict ex = s.estimate_x.data() + at;
      const float* __restrict ey = s.estimate_y.data() + at;
      const float* __restrict et = s.estimate_theta.data() + at;
      float* __restrict ax = out + (i * 2 + 0) * b + k0;
      float* __restrict ay = out + (i * 2 + 1) * b + k0;
      const Vec2 f = p.offsets[static_cast<std::size_t>(i)];
      if (true_heading) {
        const float* __restrict th = s.robot_theta.data() + at;
#pragma GCC ivdep
        for (std::int64_t k = 0; k < len; ++k) {
          const fastmath::SinCos heading = fastmath::sincos(th[k]);
          const Vec2 hand = hand_point(x[k], y[k], heading.cos, heading.sin, p.hand_offset);
          const Vec2 desired = desired_position({ex[k], ey[k], et[k]}, f);
          ax[k] = gain * (desired.x - hand.x);
          ay[k] = gain * (desired.y - hand.y);
        }
      } else {
#pragma GCC ivdep
        for (std::int64_t k = 0; k < len; ++k) {
          const Vec2 hand = hand_point(x[k], y[k], cs[k], sn[k], p.hand_offset);
          const Vec2 desired = desired_position({ex[k], ey[k], et[k]}, f);
          ax[k] = gain * (desired.x - hand.x);
          ay[k] = gain * (desired.y - hand.y);
        }
      }
      if (feed_forward) {
#pragma GCC ivdep
        for (std::int64_t k = 0; k < len; ++k) {
          const ReferencePoint& ref = model.reference_table[static_cast<std::size_t>(
              s.episode_step[static_cast<std::size_t>(k0 + k)])];
          const Vec2 v = desired_velocity({ex[k], ey[k], et[k]}, f, ref);
          ax[k] += v.x;
          ay[k] += v.y;
        }
      }
      if (controller.avoidance) {
        for (int j = 0; j < n; ++j) {
          if (j == i) continue;
          const float* __restrict xj = s.robot_x.data() + j * b + k0;
          const float* __restrict yj = s.robot_y.data() + j * b + k0;
#pragma GCC ivdep
          for (std::int64_t k = 0; k < len; ++k) {
            const Vec2 push = repulsion(x[k] - xj[k], y[k] - yj[k], controller.avoidance_gain,
                                        controller.avoidance_radius);
            ax[k] += push.x;
            ay[k] += push.y;
          }
        }
      }
#pragma GCC ivdep
      for (std::int64_t k = 0; k < len; ++k) {
        const Vec2 a = clip_action_norm(ax[k], ay[k], p.v_max);
        ax[k] = a.x;
        ay[k] = a.y;
      }
    }
  });
}

AnalyticReport evaluate_analytic(const par::Executor& executor, const FormationParams& params,
                                 const AnalyticControllerParams& controller, int num_formations,
                                 std::uint64_t seed, float reach_tolerance) {
  validate(controller);
  FormationBatch batch(params, num_formations, seed, rng::Stream::initial_state);
  std::vector<float> actions(static_cast<std::size_t>(batch.action_size()));
  AnalyticReport report;
  report.episodes = num_formations;
  std::vector<double> times;
  double min_distance = INFINITY;
  int reached = 0, collided = 0, deadlocked = 0;
  double sum_error = 0.0, sum_return = 0.0;
  for (int t = 0; t < params.horizon; ++t) {
    analytic_actions(executor, batch, controller, actions);
    batch.step(executor, actions);
  }
  // Every formation started together, so every episode ended in the last step.
  for (int k = 0; k < num_formations; ++k) {
    const EpisodeSummary e = batch.completed_episode(k);
    reached += e.final_error <= reach_tolerance ? 1 : 0;
    collided += e.collided ? 1 : 0;
    deadlocked += e.final_error > params.formation_threshold ? 1 : 0;
    if (e.time_to_formation >= 0.0F) times.push_back(static_cast<double>(e.time_to_formation));
    min_distance = std::min(min_distance, static_cast<double>(e.min_distance));
    sum_error += static_cast<double>(e.final_error);
    sum_return += static_cast<double>(e.mean_return);
  }
  const double count = num_formations;
  report.fraction_reached = reached / count;
  report.fraction_collided = collided / count;
  report.fraction_deadlocked = deadlocked / count;
  report.median_time_to_formation = percentile(times, 0.5).value_or(-1.0);
  report.p95_time_to_formation = percentile(times, 0.95).value_or(-1.0);
  report.mean_final_error = sum_error / count;
  report.mean_return = sum_return / count;
  report.min_distance = min_distance;
  return report;
}

}  // namespace formation::envs
