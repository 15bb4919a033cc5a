// The last stage between the policy and the wheels: speed and acceleration limits, and a forced
// zero whenever the inputs cannot be trusted. Time is injected (every call passes `now_s`, a
// monotonic clock in seconds) so tests drive it without sleeping and the ROS node feeds it
// ros::WallTime. C++17-clean: the ROS node includes it.
#pragma once

#include <cstdint>
#include <string>

namespace formation::deploy {

// Defaults are deliberately below the P3DX's own figures (ARIA p3dx.p: MaxVelocity 2.2 m/s,
// MaxRVelocity 500 deg/s; p2os nav: 0.8 m/s, 0.8 rad/s, 2.5 m/s^2, 3.2 rad/s^2): a robot among
// three others should never move at what the chassis can do. ω_max matches the trained model's
// default ω_max (1 rad/s) so the gate does not change what the policy learned at cruise.
struct GateLimits {
  double v_max = 0.7;           // m/s, |linear.x|
  double omega_max = 1.0;       // rad/s, |angular.z|
  double accel_max = 1.0;       // m/s^2, |Δv| per second
  double alpha_max = 2.0;       // rad/s^2, |Δω| per second
  double period_s = 0.1;        // control period: the largest time step one output may ramp over
  double pose_timeout_s = 0.5;  // own pose older than this => zero
};

// Throws std::invalid_argument naming the field, its value and the valid range.
void validate(const GateLimits& limits);

enum class GateState : std::uint8_t {
  running = 0,            // output follows the request (possibly limited)
  no_pose_yet = 1,        // no valid pose received since start
  stale_pose = 2,         // the last valid pose is older than pose_timeout_s
  non_finite_input = 3,   // the last pose (or another input) was NaN/inf
  non_finite_output = 4,  // the requested (v, ω) was NaN/inf
  inputs_stale = 5,       // the caller reports other inputs missing or stale (neighbours)
  stopped = 6,            // the caller asked for a stop (shutdown)
  rejected_input = 7,     // the caller refused a message (wrong frame, stamp, layout, range)
};

const char* to_string(GateState state);

struct GateOutput {
  double v = 0.0;      // m/s
  double omega = 0.0;  // rad/s
  GateState state = GateState::no_pose_yet;
  bool limited = false;  // a speed or acceleration limit changed the request
};

class SafetyGate {
 public:
  explicit SafetyGate(const GateLimits& limits);  // validates

  // A pose arrived at `now_s`; `finite` says whether all of its fields were finite. A non-finite
  // pose is not a valid pose: it forces zero until the next finite one.
  void note_pose(double now_s, bool finite);
  // A pose message was refused by the caller's checks: zero on the next call to filter(), even if
  // a valid pose arrives first, and until the next valid pose.
  void note_rejected_pose();
  // Any other input was non-finite (a neighbour's message, the estimate): zero on the next call
  // to filter(), then normal operation resumes if the cause is gone.
  void note_non_finite_input() { pending_fault_ = GateState::non_finite_input; }
  // Another message was refused by the caller's checks: zero on the next call to filter().
  void note_rejected_input() { pending_fault_ = GateState::rejected_input; }

  // The command to send at `now_s` for the request (v, ω). `others_ok` is false when the caller's
  // other inputs (neighbours) are stale. Zero on every fault; otherwise clamped to the speed
  // limits and ramped with at most accel·min(elapsed, period) per call.
  GateOutput filter(double now_s, double v_request, double omega_request, bool others_ok = true);

  // Zero, and remember it as the last output (so the next ramp starts from rest).
  GateOutput stop();

  const GateLimits& limits() const { return limits_; }
  bool pose_fresh(double now_s) const;

 private:
  GateOutput emit_zero(GateState state);

  GateLimits limits_;
  bool have_pose_ = false;
  // Why the last pose received was not valid (non-finite or refused); running: it was valid.
  GateState pose_fault_ = GateState::running;
  double last_pose_s_ = 0.0;
  // A fault that zeroes the next output whatever arrives before it; running: none.
  GateState pending_fault_ = GateState::running;
  bool have_output_ = false;
  double last_output_s_ = 0.0;
  double last_v_ = 0.0;
  double last_omega_ = 0.0;
};

}  // namespace formation::deploy
