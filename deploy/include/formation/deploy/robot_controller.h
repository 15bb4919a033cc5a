// One robot's controller as the ROS node sees it: the trained actor of agent `robot`, its
// consensus estimate of the formation reference, the observation built from its own pose and its
// peers' broadcasts, the hand-point conversion and the safety gate. The clock is injected: every
// call passes `now_s` (monotonic seconds).
//
// C++17-clean on purpose (pimpl, plain structs): the ROS node is compiled as C++17 because
// Debian's ROS message headers do not compile as C++20; everything behind this header is C++20.
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "formation/deploy/safety_gate.h"

namespace formation::deploy {

struct Pose2D {
  double x = 0.0, y = 0.0, theta = 0.0;  // m, m, rad (world frame)
};

// A robot's estimate s_i^r of the formation reference (centre x, y and orientation θ).
struct ReferenceEstimate {
  double x = 0.0, y = 0.0, theta = 0.0;
};

// The gate's speed and ramp limits as the robot itself sets them (the node's ROS parameters
// v_max, omega_max, accel_max, alpha_max). An unset one comes from the checkpoint when its actor
// was trained behind the gate (env key gate = true: gate-v-max, ...), else from
// ControllerOptions::limits. A set one that differs from the trained value is reported once
// (ControllerInfo::warnings): training and the robot must not disagree silently.
struct GateOverrides {
  std::optional<double> v_max, omega_max, accel_max, alpha_max;
};

struct ControllerOptions {
  std::string checkpoint;       // path of actor.bin
  int robot = 0;                // 0-based agent index; the ROS node's `robot` param is 1-based
  int expected_robots = 0;      // fleet size the caller runs; 0 = accept the checkpoint's
  std::vector<int> neighbours;  // 0-based; empty = the checkpoint's communication graph
  bool neighbours_from_checkpoint = true;  // false: use `neighbours` as given (may not be empty)
  // Control period and pose timeout; its speed and ramp limits are the defaults for an actor
  // trained without the gate (see GateOverrides).
  GateLimits limits;
  GateOverrides gate_overrides;
  double peer_timeout_s = 0.5;  // a peer's broadcast older than this => zero
  // > 0: demo mode, the proportional hand-point law a = gain (p^d − h) instead of the actor
  // (same observation, consensus, limits and gate; no avoidance). 0: the trained actor.
  double proportional_gain = 0.0;
};

// What the node logs once at start.
struct ControllerInfo {
  int robots = 0;
  int observation_dim = 0;
  double model_dt = 0.0;     // Δt the actor was trained with (consensus step)
  double hand_offset = 0.0;  // d
  double model_v_max = 0.0;  // ‖a‖ bound of the model
  double model_omega_max = 0.0;
  std::vector<int> neighbours;          // effective, 0-based
  std::vector<int> default_neighbours;  // from the checkpoint's graph, 0-based
  std::string build_fingerprint;        // of the build that trained the actor
  GateLimits gate;                      // the gate in effect (limits after the defaults above)
  bool trained_with_gate = false;       // the checkpoint's env key `gate`
  std::string trained_effects;          // the deploy effects training modelled, one line
  // Where training and this robot disagree (a gate parameter unlike the trained one, a gate the
  // actor was not trained behind): one line each, for the node to log once at start.
  std::vector<std::string> warnings;
};

struct TickResult {
  double v = 0.0, omega = 0.0;  // the command to publish (gated)
  GateState state = GateState::no_pose_yet;
  bool limited = false;                     // the gate changed the model's request
  double action_x = 0.0, action_y = 0.0;    // the actor's hand-point velocity (after norm clip)
  double v_model = 0.0, omega_model = 0.0;  // the model's request before the gate
  double formation_error = 0.0;             // ‖h_i − p_i^d‖ by this robot's own estimate
};

class RobotController {
 public:
  // Loads and validates the checkpoint. Throws std::runtime_error (a wrong file, format version,
  // robot count, robot index, observation layout) or std::invalid_argument (options) with one
  // line naming the file or key, the bad value and the valid range.
  explicit RobotController(const ControllerOptions& options);
  // The same from actor.bin's bytes already in memory (options.checkpoint names them in
  // messages; it is not read).
  RobotController(const ControllerOptions& options, std::vector<std::byte> actor_bin);
  ~RobotController();
  RobotController(RobotController&&) noexcept;
  RobotController& operator=(RobotController&&) noexcept;
  RobotController(const RobotController&) = delete;
  RobotController& operator=(const RobotController&) = delete;

  const ControllerInfo& info() const;

  // Own odometry (already in the world frame).
  void on_own_pose(double now_s, const Pose2D& pose);
  // Robot `peer`'s broadcast: its pose and its reference estimate. A message from this robot
  // itself or an index out of range is ignored (returns false); a non-finite one forces zero.
  bool on_peer(double now_s, int peer, const Pose2D& pose, const ReferenceEstimate& estimate);
  // The caller refused a message (message_checks.h): the next tick is zero whatever arrives
  // before it. A refused own pose also holds zero until the next valid pose, a refused message on
  // robot `peer`'s topic until that peer's next valid one. on_rejected_peer ignores this robot
  // itself or an index out of range (returns false).
  void on_rejected_pose();
  bool on_rejected_peer(int peer);

  // One control step: observation, actor, conversion, gate; then the consensus update of this
  // robot's estimate when its neighbours' estimates are fresh. Allocation-free.
  TickResult tick(double now_s);
  // Zero command (shutdown); the next tick ramps up from rest.
  TickResult stop();

  Pose2D own_pose() const;
  ReferenceEstimate estimate() const;
  bool has_own_pose() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace formation::deploy
