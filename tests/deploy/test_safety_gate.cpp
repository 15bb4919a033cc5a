// The safety gate: zero before the first pose, on a stale or non-finite pose, on non-finite
// commands and stale neighbours; speed clamps; acceleration ramps; validation messages.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "formation/deploy/safety_gate.h"

namespace fd = formation::deploy;

namespace {

fd::GateLimits limits() {
  fd::GateLimits l;
  l.v_max = 0.5;
  l.omega_max = 1.0;
  l.accel_max = 1.0;
  l.alpha_max = 2.0;
  l.period_s = 0.1;
  l.pose_timeout_s = 0.3;
  return l;
}

// Runs the gate at 10 Hz from t0 with a fresh pose each tick until the output settles.
fd::GateOutput settle(fd::SafetyGate& gate, double& t, double v, double w, int ticks = 30) {
  fd::GateOutput out;
  for (int k = 0; k < ticks; ++k) {
    gate.note_pose(t, true);
    out = gate.filter(t, v, w);
    t += 0.1;
  }
  return out;
}

}  // namespace

TEST(SafetyGate, ZeroBeforeFirstPose) {
  fd::SafetyGate gate(limits());
  const fd::GateOutput out = gate.filter(1.0, 0.3, 0.2);
  EXPECT_EQ(out.v, 0.0);
  EXPECT_EQ(out.omega, 0.0);
  EXPECT_EQ(out.state, fd::GateState::no_pose_yet);
}

TEST(SafetyGate, RampsUpWithinAccelerationLimits) {
  fd::SafetyGate gate(limits());
  double t = 0.0;
  gate.note_pose(t, true);
  double last_v = 0.0, last_w = 0.0;
  for (int k = 0; k < 20; ++k) {
    gate.note_pose(t, true);
    const fd::GateOutput out = gate.filter(t, 0.4, -0.8);
    EXPECT_EQ(out.state, fd::GateState::running);
    EXPECT_LE(std::abs(out.v - last_v), 1.0 * 0.1 + 1e-12);
    EXPECT_LE(std::abs(out.omega - last_w), 2.0 * 0.1 + 1e-12);
    last_v = out.v;
    last_w = out.omega;
    t += 0.1;
  }
  EXPECT_NEAR(last_v, 0.4, 1e-12);
  EXPECT_NEAR(last_w, -0.8, 1e-12);
}

TEST(SafetyGate, ClampsSpeeds) {
  fd::SafetyGate gate(limits());
  double t = 0.0;
  const fd::GateOutput out = settle(gate, t, 3.0, -7.0);
  EXPECT_EQ(out.v, 0.5);
  EXPECT_EQ(out.omega, -1.0);
  EXPECT_TRUE(out.limited);
  const fd::GateOutput back = settle(gate, t, -3.0, 7.0);
  EXPECT_EQ(back.v, -0.5);
  EXPECT_EQ(back.omega, 1.0);
}

TEST(SafetyGate, LateTickDoesNotTakeABiggerStep) {
  fd::SafetyGate gate(limits());
  gate.note_pose(0.0, true);
  gate.filter(0.0, 0.0, 0.0);
  gate.note_pose(0.25, true);
  const fd::GateOutput out = gate.filter(0.25, 0.5, 1.0);  // 2.5 periods late
  EXPECT_NEAR(out.v, 0.1, 1e-12);
  EXPECT_NEAR(out.omega, 0.2, 1e-12);
}

TEST(SafetyGate, ClockGoingBackwardsHoldsTheOutput) {
  fd::SafetyGate gate(limits());
  double t = 0.0;
  const fd::GateOutput cruising = settle(gate, t, 0.3, 0.0);
  // The last output was at t - 0.1; a clock reading before it allows no change at all.
  const fd::GateOutput out = gate.filter(t - 0.15, 0.0, 0.0);
  EXPECT_EQ(out.state, fd::GateState::running);
  EXPECT_EQ(out.v, cruising.v);
}

TEST(SafetyGate, ZeroOnStalePoseAfterTimeout) {
  fd::SafetyGate gate(limits());
  double t = 0.0;
  settle(gate, t, 0.3, 0.5);
  const double last_pose = t - 0.1;
  // Within the timeout: still running.
  fd::GateOutput out = gate.filter(last_pose + 0.29, 0.3, 0.5);
  EXPECT_EQ(out.state, fd::GateState::running);
  EXPECT_GT(out.v, 0.0);
  out = gate.filter(last_pose + 0.31, 0.3, 0.5);
  EXPECT_EQ(out.state, fd::GateState::stale_pose);
  EXPECT_EQ(out.v, 0.0);
  EXPECT_EQ(out.omega, 0.0);
  // A fresh pose: the output ramps up from rest again.
  gate.note_pose(last_pose + 0.4, true);
  out = gate.filter(last_pose + 0.4, 0.3, 0.5);
  EXPECT_EQ(out.state, fd::GateState::running);
  EXPECT_NEAR(out.v, 1.0 * 0.09, 1e-9);  // accel_max times the 0.09 s since the zero
}

TEST(SafetyGate, ZeroOnNonFinitePoseUntilAFiniteOne) {
  fd::SafetyGate gate(limits());
  double t = 0.0;
  settle(gate, t, 0.3, 0.0);
  gate.note_pose(t, false);
  fd::GateOutput out = gate.filter(t, 0.3, 0.0);
  EXPECT_EQ(out.state, fd::GateState::non_finite_input);
  EXPECT_EQ(out.v, 0.0);
  t += 0.1;
  out = gate.filter(t, 0.3, 0.0);  // no new pose: still faulted
  EXPECT_EQ(out.state, fd::GateState::non_finite_input);
  gate.note_pose(t, true);
  out = gate.filter(t, 0.3, 0.0);
  EXPECT_EQ(out.state, fd::GateState::running);
}

TEST(SafetyGate, NonFinitePoseBeforeAnyValidOneIsAFault) {
  fd::SafetyGate gate(limits());
  gate.note_pose(0.0, false);
  const fd::GateOutput out = gate.filter(0.0, 0.3, 0.0);
  EXPECT_EQ(out.v, 0.0);
  EXPECT_EQ(out.state, fd::GateState::non_finite_input);
}

TEST(SafetyGate, ZeroOnNonFiniteCommandOrClock) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const auto& [v, w] :
       {std::pair{nan, 0.0}, std::pair{0.0, nan}, std::pair{inf, 0.0}, std::pair{0.0, -inf}}) {
    fd::SafetyGate gate(limits());
    double t = 0.0;
    settle(gate, t, 0.3, 0.3);
    gate.note_pose(t, true);
    const fd::GateOutput out = gate.filter(t, v, w);
    EXPECT_EQ(out.state, fd::GateState::non_finite_output);
    EXPECT_EQ(out.v, 0.0);
    EXPECT_EQ(out.omega, 0.0);
  }
  fd::SafetyGate gate(limits());
  double t = 0.0;
  settle(gate, t, 0.3, 0.3);
  const fd::GateOutput out = gate.filter(nan, 0.3, 0.3);
  EXPECT_EQ(out.v, 0.0);
  EXPECT_EQ(out.state, fd::GateState::non_finite_input);
}

TEST(SafetyGate, ZeroOnOtherNonFiniteInputForOneTick) {
  fd::SafetyGate gate(limits());
  double t = 0.0;
  settle(gate, t, 0.3, 0.3);
  gate.note_pose(t, true);
  gate.note_non_finite_input();
  EXPECT_EQ(gate.filter(t, 0.3, 0.3).state, fd::GateState::non_finite_input);
  t += 0.1;
  gate.note_pose(t, true);
  EXPECT_EQ(gate.filter(t, 0.3, 0.3).state, fd::GateState::running);
}

// A refused pose message zeroes the next output even when a valid pose arrives before it: the
// node's promise is that the first command computed after a bad message is zero.
TEST(SafetyGate, ARejectedPoseZeroesTheNextOutputEvenAfterAValidPose) {
  fd::SafetyGate gate(limits());
  double t = 0.0;
  settle(gate, t, 0.3, 0.3);
  gate.note_rejected_pose();
  gate.note_pose(t, true);
  fd::GateOutput out = gate.filter(t, 0.3, 0.3);
  EXPECT_EQ(out.state, fd::GateState::rejected_input);
  EXPECT_EQ(out.v, 0.0);
  EXPECT_EQ(out.omega, 0.0);
  t += 0.1;
  gate.note_pose(t, true);
  EXPECT_EQ(gate.filter(t, 0.3, 0.3).state, fd::GateState::running);
}

TEST(SafetyGate, ARejectedPoseHoldsZeroUntilTheNextValidPose) {
  fd::SafetyGate gate(limits());
  double t = 0.0;
  settle(gate, t, 0.3, 0.3);
  gate.note_rejected_pose();
  EXPECT_EQ(gate.filter(t, 0.3, 0.3).state, fd::GateState::rejected_input);
  EXPECT_FALSE(gate.pose_fresh(t));
  t += 0.1;
  fd::GateOutput out = gate.filter(t, 0.3, 0.3);  // no valid pose since: still zero
  EXPECT_EQ(out.state, fd::GateState::rejected_input);
  EXPECT_EQ(out.v, 0.0);
  t += 0.1;
  gate.note_pose(t, true);
  EXPECT_TRUE(gate.pose_fresh(t));
  out = gate.filter(t, 0.3, 0.3);
  EXPECT_EQ(out.state, fd::GateState::running);
  EXPECT_NEAR(out.v, 0.1, 1e-12);  // ramping up from the zero
}

TEST(SafetyGate, ARejectedInputZeroesOneOutput) {
  fd::SafetyGate gate(limits());
  double t = 0.0;
  settle(gate, t, 0.3, 0.3);
  gate.note_pose(t, true);
  gate.note_rejected_input();
  EXPECT_EQ(gate.filter(t, 0.3, 0.3).state, fd::GateState::rejected_input);
  t += 0.1;
  gate.note_pose(t, true);
  EXPECT_EQ(gate.filter(t, 0.3, 0.3).state, fd::GateState::running);
  EXPECT_STREQ(fd::to_string(fd::GateState::rejected_input), "refused input");
}

TEST(SafetyGate, ZeroWhenNeighboursAreStale) {
  fd::SafetyGate gate(limits());
  double t = 0.0;
  settle(gate, t, 0.3, 0.3);
  gate.note_pose(t, true);
  const fd::GateOutput out = gate.filter(t, 0.3, 0.3, false);
  EXPECT_EQ(out.state, fd::GateState::inputs_stale);
  EXPECT_EQ(out.v, 0.0);
}

TEST(SafetyGate, StopIsZeroAndRestartsFromRest) {
  fd::SafetyGate gate(limits());
  double t = 0.0;
  settle(gate, t, 0.3, 0.3);
  const fd::GateOutput stopped = gate.stop();
  EXPECT_EQ(stopped.v, 0.0);
  EXPECT_EQ(stopped.state, fd::GateState::stopped);
  gate.note_pose(t, true);
  EXPECT_EQ(gate.filter(t, 0.3, 0.3).v, 0.0);  // the first output after a stop holds rest
  gate.note_pose(t + 0.1, true);
  EXPECT_NEAR(gate.filter(t + 0.1, 0.3, 0.3).v, 0.1, 1e-12);
}

TEST(SafetyGate, ValidationNamesTheField) {
  const auto message = [](fd::GateLimits l) {
    try {
      fd::SafetyGate gate(l);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  fd::GateLimits l = limits();
  l.v_max = 0.0;
  EXPECT_NE(message(l).find("v_max"), std::string::npos) << message(l);
  l = limits();
  l.v_max = 2200.0;  // mm/s by mistake
  EXPECT_NE(message(l).find("v_max = 2200"), std::string::npos) << message(l);
  l = limits();
  l.omega_max = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message(l).find("omega_max"), std::string::npos);
  l = limits();
  l.accel_max = -1.0;
  EXPECT_NE(message(l).find("accel_max"), std::string::npos);
  l = limits();
  l.alpha_max = 0.0;
  EXPECT_NE(message(l).find("alpha_max"), std::string::npos);
  l = limits();
  l.pose_timeout_s = 0.0;
  EXPECT_NE(message(l).find("pose_timeout_s"), std::string::npos);
  l = limits();
  l.period_s = 1.0;
  EXPECT_NE(message(l).find("period_s"), std::string::npos);
  EXPECT_TRUE(message(limits()).empty());
}
