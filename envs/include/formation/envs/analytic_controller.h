// The analytic baseline (design.md §1, "what good looks like"): consensus plus proportional
// hand-point control with feed-forward, a_i = k (p_i^d - h_i) + dp_i^d/dt, clipped to v_max by
// the environment, optionally plus an artificial-potential repulsion between axle centres. The
// yardstick for every learned policy.
#pragma once

#include <cstdint>
#include <span>

#include "formation/envs/formation_batch.h"
#include "formation/envs/formation_params.h"
#include "formation/envs/robot_model.h"
#include "formation/par/parallel.h"

namespace formation::envs {

struct AnalyticControllerParams {
  float gain = 2.0F;              // k, 1/s
  bool feed_forward = true;       // add dp_i^d/dt of the reference motion (zero when static)
  bool avoidance = false;         // add the artificial-potential term
  float avoidance_gain = 1.0F;    // k_rep, m^3/s (chosen by a sweep, docs/envs.md)
  float avoidance_radius = 1.5F;  // rho, m: robots farther apart than this do not repel
};

// Throws std::invalid_argument naming the key, the value and the valid range.
void validate(const AnalyticControllerParams& params);

// Feed-forward dp_i^d/dt = (vx, vy) + omega R'(theta_ci) f_i of the reference motion, evaluated
// at robot i's own estimate of the heading.
inline Vec2 desired_velocity(Estimate e, Vec2 offset, const ReferencePoint& ref) {
  const fastmath::SinCos r = fastmath::sincos(e.theta);
  return {ref.vx - ref.omega * (r.sin * offset.x + r.cos * offset.y),
          ref.vy + ref.omega * (r.cos * offset.x - r.sin * offset.y)};
}

// Khatib-style repulsion of robot i from robot j (axle centres, rel = p_i - p_j):
// k_rep (1/dist - 1/rho) / dist^2 * rel / dist for dist < rho, else 0.
inline Vec2 repulsion(float rel_x, float rel_y, float gain, float radius) {
  const float dist2 = rel_x * rel_x + rel_y * rel_y;
  const float dist = std::sqrt(dist2);
  const bool near = dist < radius && dist > 1e-6F;
  const float safe = near ? dist : 1.0F;
  const float magnitude = gain * (1.0F / safe - 1.0F / radius) / (safe * safe * safe);
  return {near ? magnitude * rel_x : 0.0F, near ? magnitude * rel_y : 0.0F};
}

// Writes the controller's actions for every formation of the batch in the batch's action
// layout (act[(i * 2 + c) * B + k]). It reads the true state (a privileged baseline), also when
// the deploy effects make the observations delayed or noisy. No heap allocation.
void analytic_actions(const par::Executor& executor, const FormationBatch& batch,
                      const AnalyticControllerParams& controller, std::span<float> actions);

// Runs `num_formations` episodes (seed, initial-state stream, formation index) with the
// controller and summarises them.
struct AnalyticReport {
  int episodes = 0;
  double fraction_reached = 0.0;           // final mean error <= reach_tolerance
  double fraction_collided = 0.0;          // some pair closer than r_col at some step
  double fraction_deadlocked = 0.0;        // final mean error > formation_threshold
  double median_time_to_formation = -1.0;  // s, over episodes that got into formation
  double p95_time_to_formation = -1.0;     // both: core/percentile.h
  double mean_final_error = 0.0;
  double mean_return = 0.0;
  double min_distance = 0.0;  // over all episodes
};
AnalyticReport evaluate_analytic(const par::Executor& executor, const FormationParams& params,
                                 const AnalyticControllerParams& controller, int num_formations,
                                 std::uint64_t seed, float reach_tolerance = 0.05F);

}  // namespace formation::envs
