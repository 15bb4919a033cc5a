#include "formation/deploy/agent_model.h"

#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <string_view>

#include "formation/envs/formation_params_schema.h"

namespace formation::deploy {
namespace {

// A string from a file, fit for a one-line message: printable ASCII as is, anything else as
// \xNN, cut after 200 characters.
std::string printable_quoted(std::string_view text) {
  constexpr std::size_t max_shown = 200;
  std::string out = "\"";
  for (std::size_t i = 0; i < text.size() && i < max_shown; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7F && c != '"' && c != '\\') {
      out += static_cast<char>(c);
    } else {
      char hex[5];
      std::snprintf(hex, sizeof hex, "\\x%02X", c);
      out += hex;
    }
  }
  if (text.size() > max_shown) out += "...";
  return out + "\"";
}

}  // namespace

envs::FormationParams formation_params_from_export(const ActorExport& actors) {
  return envs::params_from_texts(actors.env_params, "actor export: env");
}

void check_export_for_robot(const ActorExport& actors, const envs::FormationModel& model, int robot,
                            int expected_robots, const std::string& source) {
  const std::string where = source.empty() ? std::string("actor export") : source;
  if (actors.num_robots != model.num_robots) {
    throw std::runtime_error(
        where + ": the actors are for " + std::to_string(actors.num_robots) +
        " robots but its environment has num_robots = " + std::to_string(model.num_robots));
  }
  if (expected_robots != 0 && actors.num_robots != expected_robots) {
    throw std::runtime_error(where + ": trained for " + std::to_string(actors.num_robots) +
                             " robots, but this fleet has " + std::to_string(expected_robots) +
                             " (valid: a checkpoint for " + std::to_string(expected_robots) +
                             " robots)");
  }
  if (robot < 0 || robot >= actors.num_robots) {
    throw std::runtime_error(where + ": robot " + std::to_string(robot + 1) +
                             " (1-based) is outside the valid range 1.." +
                             std::to_string(actors.num_robots));
  }
  const int dim = envs::observation_dim(model.params);
  if (actors.observation_dim != dim) {
    throw std::runtime_error(where + ": observation_dim " + std::to_string(actors.observation_dim) +
                             " does not match this build's observation layout (" +
                             std::to_string(dim) + " floats for " +
                             std::to_string(model.num_robots) + " robots)");
  }
  // Equal sizes are not enough: the features' meaning and order must be the ones this build's
  // robot_model.h writes.
  const std::string layout = envs::observation_layout(model.params);
  if (actors.observation_layout != layout) {
    throw std::runtime_error(where + ": observation layout " +
                             printable_quoted(actors.observation_layout) +
                             " differs from this build's " + printable_quoted(layout) +
                             " (valid: an actor trained with this build's layout)");
  }
}

AgentModel::AgentModel(const ActorExport& actors, const envs::FormationModel& model, int robot,
                       std::vector<int> neighbours)
    : model_(model), policy_(actors, robot), robot_(robot), neighbours_(std::move(neighbours)) {
  const int n = model_.num_robots;
  std::sort(neighbours_.begin(), neighbours_.end());
  for (std::size_t k = 0; k < neighbours_.size(); ++k) {
    const int j = neighbours_[k];
    if (j < 0 || j >= n || j == robot_ || (k > 0 && neighbours_[k - 1] == j)) {
      throw std::invalid_argument("neighbours: robot " + std::to_string(j + 1) +
                                  " (1-based) is not a valid neighbour of robot " +
                                  std::to_string(robot_ + 1) + " (valid: distinct robots 1.." +
                                  std::to_string(n) + " other than itself)");
    }
  }
  poses_.resize(static_cast<std::size_t>(n));
  positions_x_.assign(static_cast<std::size_t>(n), 0.0F);
  positions_y_.assign(static_cast<std::size_t>(n), 0.0F);
  headings_.assign(static_cast<std::size_t>(n), 0.0F);
  estimates_.resize(static_cast<std::size_t>(n));
  neighbour_buffer_.resize(neighbours_.size());
  observation_.assign(static_cast<std::size_t>(model_.observation_dim), 0.0F);
  raw_action_.assign(2, 0.0F);
}

void AgentModel::set_pose(int j, const envs::Pose& pose) {
  const auto k = static_cast<std::size_t>(j);
  poses_[k] = pose;
  positions_x_[k] = pose.x;
  positions_y_[k] = pose.y;
  headings_[k] = pose.theta;
}

void AgentModel::set_estimate(int j, const envs::Estimate& estimate) {
  estimates_[static_cast<std::size_t>(j)] = estimate;
}

void AgentModel::initialize_estimate() {
  const envs::Pose& own = poses_[static_cast<std::size_t>(robot_)];
  estimate_ =
      envs::initial_estimate(own.x, own.y, model_.params.offsets[static_cast<std::size_t>(robot_)]);
  last_action_ = {};
  steps_ = 0;
}

AgentStep AgentModel::act() { return step(false, 0.0F); }

AgentStep AgentModel::act_proportional(float gain) { return step(true, gain); }

AgentStep AgentModel::step(bool proportional, float gain) {
  const envs::FormationParams& p = model_.params;
  const envs::Pose& own = poses_[static_cast<std::size_t>(robot_)];
  const fastmath::SinCos heading = fastmath::sincos(own.theta);
  const envs::Vec2 hand = envs::hand_point(own.x, own.y, heading.cos, heading.sin, p.hand_offset);
  const envs::Vec2 desired =
      envs::desired_position(estimate_, p.offsets[static_cast<std::size_t>(robot_)]);
  envs::write_observation(robot_, model_.num_robots, desired, hand, heading.cos, heading.sin,
                          last_action_, positions_x_.data(), positions_y_.data(), headings_.data(),
                          1, envs::observation_options(p), observation_.data(), 1);
  if (proportional) {
    raw_action_[0] = gain * observation_[0];  // observation [0, 1] is p^d − h
    raw_action_[1] = gain * observation_[1];
  } else {
    policy_.act(observation_, raw_action_);
  }
  AgentStep step;
  step.applied = envs::applied_action(raw_action_[0], raw_action_[1], p.v_max);
  step.twist =
      envs::limited_twist(step.applied, heading.cos, heading.sin, p.hand_offset, p.omega_max);
  const float ex = desired.x - hand.x;
  const float ey = desired.y - hand.y;
  step.error = std::sqrt(ex * ex + ey * ey);
  last_action_ = step.applied;
  return step;
}

void AgentModel::update_estimate() {
  for (std::size_t k = 0; k < neighbours_.size(); ++k) {
    neighbour_buffer_[k] = estimates_[static_cast<std::size_t>(neighbours_[k])];
  }
  const envs::FormationParams& p = model_.params;
  const std::size_t t = static_cast<std::size_t>(steps_);
  const envs::ReferencePoint ref =
      t < model_.reference_table.size()
          ? model_.reference_table[t]
          : envs::reference_at(p.reference,
                               static_cast<double>(steps_) * static_cast<double>(p.dt));
  estimate_ = envs::consensus_update(
      estimate_, neighbour_buffer_.data(), static_cast<int>(neighbour_buffer_.size()),
      model_.informed_gain[static_cast<std::size_t>(robot_)], ref, p.consensus_gain, p.dt);
  ++steps_;
}

}  // namespace formation::deploy
