#include "formation/deploy/fleet_sim.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "formation/core/rng.h"

namespace formation::deploy {
namespace {

void require(bool ok, const std::string& key, double value, const char* range) {
  if (!ok) {
    throw std::invalid_argument("fleet sim: " + key + " = " + std::to_string(value) +
                                " is outside the valid range " + range);
  }
}

double wrap(double angle) {
  const double two_pi = 6.283185307179586;
  double a = std::fmod(angle + 3.141592653589793, two_pi);
  if (a <= 0.0) a += two_pi;
  return a - 3.141592653589793;
}

double toward(double current, double target, double max_step) {
  return std::clamp(target, current - max_step, current + max_step);
}

}  // namespace

void validate(const FleetSimConfig& c) {
  const double n = static_cast<double>(c.initial_poses.size());
  require(!c.initial_poses.empty() && c.initial_poses.size() % 3 == 0, "initial_poses (count)", n,
          "3, 6, 9, ... (x y theta per robot)");
  for (std::size_t k = 0; k < c.initial_poses.size(); ++k) {
    require(std::isfinite(c.initial_poses[k]), "initial_poses[" + std::to_string(k) + "]",
            c.initial_poses[k], "(finite)");
  }
  require(c.v_max > 0 && c.v_max <= 5, "v_max", c.v_max, "(0, 5]");
  require(c.omega_max > 0 && c.omega_max <= 20, "omega_max", c.omega_max, "(0, 20]");
  require(c.accel_max > 0 && c.accel_max <= 50, "accel_max", c.accel_max, "(0, 50]");
  require(c.alpha_max > 0 && c.alpha_max <= 50, "alpha_max", c.alpha_max, "(0, 50]");
  require(c.cmd_timeout_s > 0 && c.cmd_timeout_s <= 10, "cmd_timeout", c.cmd_timeout_s, "(0, 10]");
  require(c.substep_s > 0 && c.substep_s <= 0.1, "substep", c.substep_s, "(0, 0.1]");
  require(c.noise_xy >= 0 && c.noise_xy <= 1, "noise_xy", c.noise_xy, "[0, 1]");
  require(c.noise_theta >= 0 && c.noise_theta <= 1, "noise_theta", c.noise_theta, "[0, 1]");
  const int robots = static_cast<int>(c.initial_poses.size() / 3);
  require(c.drop_robot >= -1 && c.drop_robot < robots, "drop_robot (0-based)", c.drop_robot,
          "[-1, robots - 1]");
  require(!std::isnan(c.drop_after_s) && c.drop_after_s >= 0, "drop_after", c.drop_after_s,
          "[0, inf]");
}

FleetSim::FleetSim(const FleetSimConfig& config) : config_(config) {
  validate(config_);
  robots_.resize(config_.initial_poses.size() / 3);
  for (std::size_t i = 0; i < robots_.size(); ++i) {
    robots_[i].pose.x = config_.initial_poses[3 * i];
    robots_[i].pose.y = config_.initial_poses[3 * i + 1];
    robots_[i].pose.theta = wrap(config_.initial_poses[3 * i + 2]);
  }
}

void FleetSim::command(int robot, double v, double omega, double now_s) {
  if (robot < 0 || robot >= size() || !std::isfinite(v) || !std::isfinite(omega)) return;
  Robot& r = robots_[static_cast<std::size_t>(robot)];
  r.v_cmd = std::clamp(v, -config_.v_max, config_.v_max);
  r.omega_cmd = std::clamp(omega, -config_.omega_max, config_.omega_max);
  r.last_cmd_s = now_s;
}

void FleetSim::step_robot(Robot& r, double dt) const {
  const bool fresh = time_s_ - r.last_cmd_s <= config_.cmd_timeout_s;
  const double v_target = fresh ? r.v_cmd : 0.0;
  const double w_target = fresh ? r.omega_cmd : 0.0;
  SimPose& p = r.pose;
  p.v = toward(p.v, v_target, config_.accel_max * dt);
  p.omega = toward(p.omega, w_target, config_.alpha_max * dt);
  // Exact unicycle over the substep at constant (v, ω): an arc, or a line when ω ≈ 0.
  if (std::abs(p.omega) < 1e-9) {
    p.x += p.v * dt * std::cos(p.theta);
    p.y += p.v * dt * std::sin(p.theta);
  } else {
    const double theta_next = p.theta + p.omega * dt;
    const double radius = p.v / p.omega;
    p.x += radius * (std::sin(theta_next) - std::sin(p.theta));
    p.y -= radius * (std::cos(theta_next) - std::cos(p.theta));
    p.theta = theta_next;
  }
  p.theta = wrap(p.theta);
}

void FleetSim::advance(double now_s) {
  while (time_s_ < now_s) {
    const double dt = std::min(config_.substep_s, now_s - time_s_);
    if (dt <= 0.0) break;
    for (Robot& r : robots_) step_robot(r, dt);
    time_s_ += dt;
  }
}

SimPose FleetSim::measured(int robot) {
  SimPose p = truth(robot);
  if (config_.noise_xy > 0.0 || config_.noise_theta > 0.0) {
    rng::Lane lane(config_.seed, rng::Stream::test, static_cast<std::uint32_t>(robot),
                   noise_counter_++ * 2);
    p.x += config_.noise_xy * static_cast<double>(lane.next_normal());
    p.y += config_.noise_xy * static_cast<double>(lane.next_normal());
    p.theta = wrap(p.theta + config_.noise_theta * static_cast<double>(lane.next_normal()));
  }
  return p;
}

bool FleetSim::reports(int robot) const {
  return !(robot == config_.drop_robot && time_s_ >= config_.drop_after_s);
}

}  // namespace formation::deploy
