#include "formation/deploy/safety_gate.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace formation::deploy {
namespace {

void require_range(const char* key, double value, double lo, double hi) {
  if (!std::isfinite(value) || !(value > lo) || value > hi) {
    throw std::invalid_argument(std::string("safety gate: ") + key + " = " + std::to_string(value) +
                                " is outside the valid range (" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "]");
  }
}

double clamp_abs(double x, double bound) { return std::clamp(x, -bound, bound); }

}  // namespace

void validate(const GateLimits& limits) {
  // Upper bounds are the P3DX's absolute limits (ARIA p3dx.p) and generous sanity bounds for
  // the rest: a value beyond them is a unit mistake (mm/s, deg/s), not a choice.
  require_range("v_max", limits.v_max, 0.0, 2.2);
  require_range("omega_max", limits.omega_max, 0.0, 8.7);
  require_range("accel_max", limits.accel_max, 0.0, 10.0);
  require_range("alpha_max", limits.alpha_max, 0.0, 20.0);
  require_range("period_s", limits.period_s, 0.0, 0.5);
  require_range("pose_timeout_s", limits.pose_timeout_s, 0.0, 10.0);
}

const char* to_string(GateState state) {
  switch (state) {
    case GateState::running:
      return "running";
    case GateState::no_pose_yet:
      return "no pose received yet";
    case GateState::stale_pose:
      return "pose is stale";
    case GateState::non_finite_input:
      return "non-finite input";
    case GateState::non_finite_output:
      return "non-finite command";
    case GateState::inputs_stale:
      return "neighbour data missing or stale";
    case GateState::stopped:
      return "stopped";
    case GateState::rejected_input:
      return "refused input";
  }
  return "unknown";
}

SafetyGate::SafetyGate(const GateLimits& limits) : limits_(limits) { validate(limits_); }

void SafetyGate::note_pose(double now_s, bool finite) {
  if (!std::isfinite(now_s)) return;
  pose_fault_ = finite ? GateState::running : GateState::non_finite_input;
  if (finite) {
    have_pose_ = true;
    last_pose_s_ = now_s;
  }
}

void SafetyGate::note_rejected_pose() {
  pose_fault_ = GateState::rejected_input;
  pending_fault_ = GateState::rejected_input;
}

bool SafetyGate::pose_fresh(double now_s) const {
  return have_pose_ && pose_fault_ == GateState::running &&
         now_s - last_pose_s_ <= limits_.pose_timeout_s;
}

GateOutput SafetyGate::emit_zero(GateState state) {
  last_v_ = 0.0;
  last_omega_ = 0.0;
  GateOutput out;
  out.state = state;
  return out;
}

GateOutput SafetyGate::stop() {
  have_output_ = false;
  return emit_zero(GateState::stopped);
}

GateOutput SafetyGate::filter(double now_s, double v_request, double omega_request,
                              bool others_ok) {
  const double previous_s = last_output_s_;
  const bool had_output = have_output_;
  if (std::isfinite(now_s)) {
    have_output_ = true;
    last_output_s_ = now_s;
  }
  const GateState pending = pending_fault_;
  pending_fault_ = GateState::running;
  if (!std::isfinite(now_s)) return emit_zero(GateState::non_finite_input);
  if (pending != GateState::running) return emit_zero(pending);
  if (pose_fault_ != GateState::running) return emit_zero(pose_fault_);
  if (!have_pose_) return emit_zero(GateState::no_pose_yet);
  if (now_s - last_pose_s_ > limits_.pose_timeout_s) return emit_zero(GateState::stale_pose);
  if (!others_ok) return emit_zero(GateState::inputs_stale);
  if (!std::isfinite(v_request) || !std::isfinite(omega_request)) {
    return emit_zero(GateState::non_finite_output);
  }

  GateOutput out;
  out.state = GateState::running;
  double v = clamp_abs(v_request, limits_.v_max);
  double omega = clamp_abs(omega_request, limits_.omega_max);
  out.limited = v != v_request || omega != omega_request;
  // Ramp from the last output. A late tick may not take a bigger step than one period allows,
  // so every consecutive pair of outputs differs by at most accel·period (what the tests check).
  const double elapsed = had_output ? std::clamp(now_s - previous_s, 0.0, limits_.period_s) : 0.0;
  const double dv = limits_.accel_max * elapsed;
  const double dw = limits_.alpha_max * elapsed;
  const double v_ramped = std::clamp(v, last_v_ - dv, last_v_ + dv);
  const double w_ramped = std::clamp(omega, last_omega_ - dw, last_omega_ + dw);
  out.limited = out.limited || v_ramped != v || w_ramped != omega;
  out.v = v_ramped;
  out.omega = w_ramped;
  last_v_ = out.v;
  last_omega_ = out.omega;
  return out;
}

}  // namespace formation::deploy
