// One agent's side of the formation model, on the robot: the observation, the trained actor, the
// hand-point conversion with the model's limits, and the consensus update of the agent's own
// estimate. Every formula comes from formation/envs/robot_model.h, the same inline functions the
// batched environment steps with, so deployment computes what training computed (same bits for
// the same inputs in one build). No gate, no clock: RobotController adds those.
//
// C++20 (internal): tests and benchmarks use it; the ROS node uses robot_controller.h.
#pragma once

#include <span>
#include <vector>

#include "formation/core/actor_export.h"
#include "formation/envs/formation_params.h"
#include "formation/envs/robot_model.h"

namespace formation::deploy {

// The environment parameters stored in an actor export (the env schema's keys), validated.
// Throws std::invalid_argument naming the key.
envs::FormationParams formation_params_from_export(const ActorExport& actors);

// Checks that `actors` can drive agent `robot` of a fleet of `expected_robots` (0: any) and that
// its observation layout is the one this build's robot_model.h writes. Throws std::runtime_error
// with one line naming `source` (the file), the bad value and the valid range.
void check_export_for_robot(const ActorExport& actors, const envs::FormationModel& model, int robot,
                            int expected_robots, const std::string& source);

struct AgentStep {
  envs::Vec2 applied;  // the actor's action after the non-finite and norm limits (eq. 17)
  envs::Twist twist;   // hand-point conversion with the ω clamp (eq. 18)
  float error = 0.0F;  // ‖h_i − p_i^d‖ by this agent's own estimate
};

class AgentModel {
 public:
  // `neighbours` are 0-based robot indices (any order; stored sorted, which fixes the bits of
  // the consensus sum as in the environment). Throws std::invalid_argument on a bad neighbour.
  AgentModel(const ActorExport& actors, const envs::FormationModel& model, int robot,
             std::vector<int> neighbours);

  int robot() const { return robot_; }
  int num_robots() const { return model_.num_robots; }
  const std::vector<int>& neighbours() const { return neighbours_; }
  const envs::FormationModel& model() const { return model_; }

  // Axle pose of robot j (own pose for j == robot()).
  void set_pose(int j, const envs::Pose& pose);
  const envs::Pose& pose(int j) const { return poses_[static_cast<std::size_t>(j)]; }
  // Neighbour j's latest estimate (ignored for a robot that is not a neighbour).
  void set_estimate(int j, const envs::Estimate& estimate);
  // s_i^r(0) = (p_i − f_i, 0) from the own pose, and t = 0.
  void initialize_estimate();
  void set_own_estimate(const envs::Estimate& estimate) { estimate_ = estimate; }
  const envs::Estimate& estimate() const { return estimate_; }
  void set_last_action(envs::Vec2 a) { last_action_ = a; }
  envs::Vec2 last_action() const { return last_action_; }

  // Writes the observation, runs the actor, applies the model's limits. Remembers the applied
  // action as the next observation's last action. Allocation-free.
  AgentStep act();
  // Demo mode without a trained actor: the same observation, limits and conversion, with the
  // proportional hand-point law a = gain (p^d − h) in place of the actor (no avoidance, no
  // feed-forward: for a static reference). Allocation-free.
  AgentStep act_proportional(float gain);
  // The consensus update s_i ← ... from the neighbours' latest estimates, then t += Δt.
  void update_estimate();

  std::span<const float> observation() const { return observation_; }
  std::span<const float> raw_action() const { return raw_action_; }

 private:
  AgentStep step(bool proportional, float gain);

  envs::FormationModel model_;
  ActorPolicy policy_;
  int robot_;
  std::vector<int> neighbours_;
  std::vector<envs::Pose> poses_;
  std::vector<float> positions_x_, positions_y_, headings_;
  std::vector<envs::Estimate> estimates_;  // by robot index; only neighbours' are used
  std::vector<envs::Estimate> neighbour_buffer_;
  envs::Estimate estimate_;
  envs::Vec2 last_action_;
  std::vector<float> observation_;
  std::vector<float> raw_action_;
  long long steps_ = 0;  // consensus updates since initialize_estimate (reference time = steps·Δt)
};

}  // namespace formation::deploy
