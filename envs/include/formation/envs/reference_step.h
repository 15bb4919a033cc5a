// The scalar reference step: one formation, plain loops over robots, array-of-structs state,
// written for clarity. It calls the same robot_model.h functions as the batched step (fastmath
// sin/cos, float), so for the same state and actions the two agree bit for bit; the tests check
// exactly that.
#pragma once

#include <cstdint>
#include <vector>

#include "formation/core/rng.h"
#include "formation/envs/deploy_effects.h"
#include "formation/envs/formation_params.h"
#include "formation/envs/robot_model.h"

namespace formation::envs {

struct ReferenceRobot {
  Pose pose;
  Estimate estimate;
  Vec2 last_action;
  Twist last_twist;  // applied: after the gate, the latency and the scale
  // The deploy effects' state (DeployEffects), kept only while the effect is on.
  Twist gate_output;                       // the gate's last output
  std::vector<Twist> commands;             // latency L: gated commands of steps t-1 .. t-L
  Actuation actuation;                     // this episode's scale and latency
  std::vector<Pose> pose_history;          // delay k: measured poses of steps t-1 .. t-k
  std::vector<Estimate> estimate_history;  // delay k: estimates of steps t-1 .. t-k
};

struct ReferenceFormation {
  std::vector<ReferenceRobot> robots;
  int episode_step = 0;
  // The keys of the deploy effects' random lanes (pose noise, actuation).
  std::uint64_t seed = 0;
  std::uint32_t lane_index = 0;  // effect_lane_index(stream of the starts, formation)
  std::uint64_t episode = 0;
};

struct ReferenceStepResult {
  std::vector<float> observations;  // agent-major: [agent * obs_dim + f]
  std::vector<float> rewards;       // [agent]
  float formation_error = 0.0F;     // mean_i ||h_i - p_i^d||
  float axle_error = 0.0F;          // mean_i ||p_i - p_i^d||
  int collision_pairs = 0;          // pairs closer than r_col
  float min_distance = 0.0F;        // min pair distance after the step
  int nonfinite_actions = 0;
  bool episode_end = false;  // the step reached the horizon (the caller resets)
};

// The initial state of episode `episode` of formation `index` (the same draw as FormationBatch).
// Returns false when the rejection rounds ran out (the last draw is used then).
bool reference_initial_state(const FormationModel& model, std::uint64_t seed, rng::Stream stream,
                             std::uint32_t index, std::uint64_t episode, ReferenceFormation& out);

// The pose robot i observes itself at now: the true pose, or (deploy effects) the measured one.
Pose reference_observed_pose(const FormationModel& model, const ReferenceFormation& formation,
                             int robot);

// Agent-major observations of the current state.
std::vector<float> reference_observations(const FormationModel& model,
                                          const ReferenceFormation& formation);

// One step; actions[agent * 2 + c]. Does not reset.
ReferenceStepResult reference_step(const FormationModel& model, ReferenceFormation& formation,
                                   const float* actions);

}  // namespace formation::envs
