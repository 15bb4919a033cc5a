#include "formation/deploy/robot_controller.h"

#include <cmath>
#include <stdexcept>

#include "formation/core/actor_export.h"
#include "formation/deploy/agent_model.h"
#include "formation/envs/deploy_effects.h"

namespace formation::deploy {
namespace {

bool finite(const Pose2D& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}
bool finite(const ReferenceEstimate& e) {
  return std::isfinite(e.x) && std::isfinite(e.y) && std::isfinite(e.theta);
}
// A heading from outside (odometry, a peer's message) may be any finite angle: reduced exactly in
// double first, since fastmath::wrap_angle is valid only within a few turns of (-pi, pi] and the
// model's angle differences assume wrapped headings. Unchanged for |theta| <= pi; +-inf and NaN
// stay non-finite (caught by the callers' checks).
float wrap_external(double theta) {
  return fastmath::wrap_angle(static_cast<float>(std::remainder(theta, 2.0 * M_PI)));
}

// Poses enter the float model here; a double beyond float range becomes inf, caught as
// non-finite by the caller's check on the float value.
envs::Pose to_model(const Pose2D& p) {
  return {static_cast<float>(p.x), static_cast<float>(p.y), wrap_external(p.theta)};
}
bool finite(const envs::Pose& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}

std::vector<int> graph_neighbours(const envs::FormationModel& model, int robot) {
  const auto begin =
      static_cast<std::size_t>(model.neighbour_begin[static_cast<std::size_t>(robot)]);
  const auto end =
      static_cast<std::size_t>(model.neighbour_begin[static_cast<std::size_t>(robot) + 1]);
  return {model.neighbours.begin() + static_cast<std::ptrdiff_t>(begin),
          model.neighbours.begin() + static_cast<std::ptrdiff_t>(end)};
}

ActorExport load_checked(const ControllerOptions& o) {
  if (o.checkpoint.empty()) throw std::invalid_argument("checkpoint: no file given");
  return load_actor_export(o.checkpoint);  // CheckpointError names the file
}

std::string text(double value) { return envs::format_value(value); }
std::string text(float value) { return envs::format_value(static_cast<double>(value)); }

// The gate in effect and where it disagrees with training (see GateOverrides).
struct GateSetup {
  GateLimits limits;
  std::vector<std::string> warnings;
};

GateSetup gate_setup(const envs::FormationParams& params, const ControllerOptions& o) {
  const envs::DeployEffects& fx = params.deploy;
  GateSetup setup{o.limits, {}};
  struct Limit {
    const char* parameter;  // the node's ROS parameter
    const char* key;        // the env key of training
    const char* unit;
    double GateLimits::*field;
    float trained;
    const std::optional<double>& robot;
  };
  const Limit limits[] = {
      {"v_max", "gate-v-max", "m/s", &GateLimits::v_max, fx.gate_v_max, o.gate_overrides.v_max},
      {"omega_max", "gate-omega-max", "rad/s", &GateLimits::omega_max, fx.gate_omega_max,
       o.gate_overrides.omega_max},
      {"accel_max", "gate-accel-max", "m/s^2", &GateLimits::accel_max, fx.gate_accel_max,
       o.gate_overrides.accel_max},
      {"alpha_max", "gate-alpha-max", "rad/s^2", &GateLimits::alpha_max, fx.gate_alpha_max,
       o.gate_overrides.alpha_max},
  };
  for (const Limit& l : limits) {
    // Training ran the gate in float: a robot value that rounds to the trained float agrees.
    if (fx.gate) setup.limits.*l.field = static_cast<double>(l.trained);
    if (!l.robot) continue;
    if (fx.gate && static_cast<float>(*l.robot) != l.trained) {
      setup.warnings.push_back(std::string("gate ") + l.parameter + " = " + text(*l.robot) + " " +
                               l.unit + " differs from the trained " + l.key + " = " +
                               text(l.trained) + " " + l.unit + " of " + o.checkpoint +
                               "; the robot's value is used");
    }
    setup.limits.*l.field = *l.robot;
  }
  if (!fx.gate) {
    const GateLimits& g = setup.limits;
    setup.warnings.push_back(
        "the actor of " + o.checkpoint +
        " was trained without the gate (env key gate = false): the robot's gate (v_max " +
        text(g.v_max) + " m/s, omega_max " + text(g.omega_max) + " rad/s, accel_max " +
        text(g.accel_max) + " m/s^2, alpha_max " + text(g.alpha_max) +
        " rad/s^2) limits what it learned");
  }
  return setup;
}

// The deploy effects training modelled (DeployEffects), as one line for the start log.
std::string trained_effects(const envs::DeployEffects& fx) {
  std::string out;
  const auto add = [&](const std::string& part) { out += (out.empty() ? "" : ", ") + part; };
  if (fx.gate) {
    add("gate (v " + text(fx.gate_v_max) + " m/s, omega " + text(fx.gate_omega_max) +
        " rad/s, accel " + text(fx.gate_accel_max) + " m/s^2, alpha " + text(fx.gate_alpha_max) +
        " rad/s^2)");
  }
  if (fx.observation_delay_steps > 0) {
    add("observation delay " + std::to_string(fx.observation_delay_steps) + " steps");
  }
  if (envs::pose_noise_on(fx)) {
    add("pose noise " + text(fx.pose_noise_xy) + " m / " + text(fx.pose_noise_theta) + " rad");
  }
  if (envs::actuation_scale_on(fx)) {
    add("actuation scale [" + text(fx.actuation_scale_min) + ", " + text(fx.actuation_scale_max) +
        "]");
  }
  if (envs::actuation_latency_on(fx)) {
    add("actuation latency [" + std::to_string(fx.actuation_latency_min_steps) + ", " +
        std::to_string(fx.actuation_latency_max_steps) + "] steps");
  }
  return out.empty() ? "none" : out;
}

}  // namespace

struct RobotController::Impl {
  ControllerOptions options;
  ActorExport actors;
  envs::FormationModel model;
  AgentModel agent;
  GateSetup gate_limits;
  SafetyGate gate;
  ControllerInfo info;
  int self = 0;
  bool have_own = false;
  bool estimate_ready = false;
  Pose2D own;
  std::vector<double> peer_time;
  std::vector<unsigned char> peer_seen, peer_bad;

  static envs::FormationModel model_of(const ActorExport& a, const ControllerOptions& o) {
    envs::FormationModel m = envs::make_model(formation_params_from_export(a));
    check_export_for_robot(a, m, o.robot, o.expected_robots, o.checkpoint);
    return m;
  }
  static std::vector<int> neighbours_of(const envs::FormationModel& m, const ControllerOptions& o) {
    if (o.neighbours_from_checkpoint) return graph_neighbours(m, o.robot);
    if (o.neighbours.empty()) {
      throw std::invalid_argument("neighbours: empty list (robot " + std::to_string(o.robot + 1) +
                                  " needs at least one neighbour to reach consensus)");
    }
    return o.neighbours;
  }

  Impl(const ControllerOptions& o, ActorExport a)
      : options(o),
        actors(std::move(a)),
        model(model_of(actors, o)),
        agent(actors, model, o.robot, neighbours_of(model, o)),
        gate_limits(gate_setup(model.params, o)),
        gate(gate_limits.limits),
        self(o.robot) {
    if (!std::isfinite(o.proportional_gain) || o.proportional_gain < 0.0 ||
        o.proportional_gain > 20.0) {
      throw std::invalid_argument("proportional_gain: " + std::to_string(o.proportional_gain) +
                                  " 1/s is outside the valid range [0, 20] (0 = trained actor)");
    }
    if (!std::isfinite(o.peer_timeout_s) || o.peer_timeout_s <= 0.0 || o.peer_timeout_s > 10.0) {
      throw std::invalid_argument("peer_timeout: " + std::to_string(o.peer_timeout_s) +
                                  " s is outside the valid range (0, 10]");
    }
    const auto n = static_cast<std::size_t>(model.num_robots);
    peer_time.assign(n, 0.0);
    peer_seen.assign(n, 0);
    peer_bad.assign(n, 0);
    info.robots = model.num_robots;
    info.observation_dim = actors.observation_dim;
    info.model_dt = static_cast<double>(model.params.dt);
    info.hand_offset = static_cast<double>(model.params.hand_offset);
    info.model_v_max = static_cast<double>(model.params.v_max);
    info.model_omega_max = static_cast<double>(model.params.omega_max);
    info.neighbours = agent.neighbours();
    info.default_neighbours = graph_neighbours(model, self);
    info.build_fingerprint = actors.build_fingerprint;
    info.gate = gate.limits();
    info.trained_with_gate = model.params.deploy.gate;
    info.trained_effects = trained_effects(model.params.deploy);
    info.warnings = gate_limits.warnings;
  }

  bool peers_ok(double now) const {
    for (std::size_t j = 0; j < peer_time.size(); ++j) {
      if (static_cast<int>(j) == self) continue;
      if (!peer_seen[j] || peer_bad[j] || now - peer_time[j] > options.peer_timeout_s) return false;
    }
    return true;
  }
};

RobotController::RobotController(const ControllerOptions& options)
    : impl_(std::make_unique<Impl>(options, load_checked(options))) {}
RobotController::RobotController(const ControllerOptions& options, std::vector<std::byte> actor_bin)
    : impl_(std::make_unique<Impl>(
          options, actor_export_from_bytes(std::move(actor_bin), options.checkpoint.empty()
                                                                     ? std::string("actor.bin")
                                                                     : options.checkpoint))) {}
RobotController::~RobotController() = default;
RobotController::RobotController(RobotController&&) noexcept = default;
RobotController& RobotController::operator=(RobotController&&) noexcept = default;

const ControllerInfo& RobotController::info() const { return impl_->info; }

void RobotController::on_own_pose(double now_s, const Pose2D& pose) {
  Impl& m = *impl_;
  const envs::Pose p = to_model(pose);
  const bool ok = finite(pose) && finite(p);
  m.gate.note_pose(now_s, ok);
  if (!ok) return;
  m.own = pose;
  m.have_own = true;
  m.agent.set_pose(m.self, p);
  if (!m.estimate_ready) {
    m.agent.initialize_estimate();
    m.estimate_ready = true;
  }
}

bool RobotController::on_peer(double now_s, int peer, const Pose2D& pose,
                              const ReferenceEstimate& estimate) {
  Impl& m = *impl_;
  if (peer < 0 || peer >= m.model.num_robots || peer == m.self) return false;
  const auto j = static_cast<std::size_t>(peer);
  const envs::Pose p = to_model(pose);
  const envs::Estimate e{static_cast<float>(estimate.x), static_cast<float>(estimate.y),
                         wrap_external(estimate.theta)};
  const bool ok = finite(pose) && finite(estimate) && finite(p) && std::isfinite(e.x) &&
                  std::isfinite(e.y) && std::isfinite(e.theta);
  m.peer_seen[j] = 1;
  m.peer_time[j] = now_s;
  m.peer_bad[j] = ok ? 0 : 1;
  if (!ok) {
    m.gate.note_non_finite_input();
    return true;
  }
  m.agent.set_pose(peer, p);
  m.agent.set_estimate(peer, e);
  return true;
}

void RobotController::on_rejected_pose() { impl_->gate.note_rejected_pose(); }

bool RobotController::on_rejected_peer(int peer) {
  Impl& m = *impl_;
  if (peer < 0 || peer >= m.model.num_robots || peer == m.self) return false;
  m.peer_bad[static_cast<std::size_t>(peer)] = 1;
  m.gate.note_rejected_input();
  return true;
}

TickResult RobotController::tick(double now_s) {
  Impl& m = *impl_;
  TickResult r;
  const bool peers = m.peers_ok(now_s);
  if (m.estimate_ready && peers && m.gate.pose_fresh(now_s)) {
    const AgentStep step =
        m.options.proportional_gain > 0.0
            ? m.agent.act_proportional(static_cast<float>(m.options.proportional_gain))
            : m.agent.act();
    r.action_x = step.applied.x;
    r.action_y = step.applied.y;
    r.v_model = step.twist.v;
    r.omega_model = step.twist.omega;
    r.formation_error = step.error;
  }
  const GateOutput out = m.gate.filter(now_s, r.v_model, r.omega_model, peers);
  r.v = out.v;
  r.omega = out.omega;
  r.state = out.state;
  r.limited = out.limited;
  // What the robot did is what the next observation reports: zero when the gate stopped it.
  if (out.state != GateState::running) m.agent.set_last_action({});
  // The estimate moves on whenever the neighbours' estimates are fresh, moving or not.
  if (m.estimate_ready && peers) m.agent.update_estimate();
  return r;
}

TickResult RobotController::stop() {
  Impl& m = *impl_;
  const GateOutput out = m.gate.stop();
  m.agent.set_last_action({});
  TickResult r;
  r.state = out.state;
  return r;
}

Pose2D RobotController::own_pose() const { return impl_->own; }
ReferenceEstimate RobotController::estimate() const {
  const envs::Estimate& e = impl_->agent.estimate();
  return {e.x, e.y, e.theta};
}
bool RobotController::has_own_pose() const { return impl_->estimate_ready; }

}  // namespace formation::deploy
