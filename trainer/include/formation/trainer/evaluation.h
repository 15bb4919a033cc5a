// Evaluation on held-out initial states: B = episodes formations of the evaluation stream
// (rng::Stream::evaluation, index = episode), so it never touches a training number. Each
// controller runs the same initial states for `horizon` steps.
#pragma once

#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "formation/core/actor_export.h"
#include "formation/envs/analytic_controller.h"
#include "formation/envs/formation_params.h"
#include "formation/par/parallel.h"
#include "formation/trainer/learner.h"

namespace formation::trainer {

enum class EvalController { learned, analytic, analytic_avoidance };
const char* to_string(EvalController controller);

// The figures of one controller (keys of `formation eval --json`, see docs/trainer.md).
struct ControllerFigures {
  std::string controller;
  int episodes = 0;
  double mean_final_error = 0;         // m, mean over episodes of the final mean_i ||h_i - p_i^d||
  double p95_final_error = 0;          // m, 95th percentile (core/percentile.h)
  double fraction_under_0_2 = 0;       // episodes whose final error < 0.2 m
  double collision_fraction = 0;       // episodes where two axle centres came closer than r_col
  double min_distance = 0;             // m, smallest axle distance seen over all episodes and steps
  double fraction_in_formation = 0;    // episodes whose error dropped below formation-threshold
  double time_to_formation_mean = -1;  // s, over the episodes that got there (-1: none)
  double time_to_formation_median = -1;
  double time_to_formation_p95 = -1;
  double mean_return = 0;  // mean over episodes and agents of the undiscounted return
};

// Per-step rows of the first `episodes` episodes (CSV with a header).
struct TrajectorySink {
  std::FILE* file = nullptr;
  int episodes = 1;
};

// The learner's policy approximations (agent i's model of agent j) measured on the learned
// controller's rollout: at every step (0..T-1) and episode, ||action_scale * mean of
// mu_hat_j^i(o_j) - a_j||, a_j the evaluated actor j's action, summed over the pairs (i, j).
struct ApproximationCheck {
  const std::vector<PolicyApproximation>* approximations = nullptr;
  double sum_distance = 0;
  std::int64_t count = 0;
  double mean_distance() const { return count > 0 ? sum_distance / static_cast<double>(count) : 0; }
};

// `approximations` is filled by the learned controller only.
ControllerFigures evaluate_controller(const par::Executor& executor,
                                      const envs::FormationParams& params,
                                      const ActorExport* actors, EvalController controller,
                                      int episodes, std::uint64_t seed,
                                      const envs::AnalyticControllerParams& analytic = {},
                                      TrajectorySink* trajectories = nullptr,
                                      ApproximationCheck* approximations = nullptr);

std::string figures_text(const ControllerFigures& f);

}  // namespace formation::trainer
