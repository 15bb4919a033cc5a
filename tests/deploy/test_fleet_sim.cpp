// The simulated P3DX fleet: exact unicycle motion, the chassis limits, RosAria's watchdog, the
// dropped pose, deterministic noise, validation.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "formation/deploy/fleet_sim.h"

namespace fd = formation::deploy;

namespace {
fd::FleetSimConfig one_robot(double x = 0.0, double y = 0.0, double theta = 0.0) {
  fd::FleetSimConfig c;
  c.initial_poses = {x, y, theta};
  c.accel_max = 50.0;  // (almost) no ramp unless a test wants one
  c.alpha_max = 50.0;
  return c;
}
}  // namespace

TEST(FleetSim, StraightLine) {
  fd::FleetSim sim(one_robot(1.0, 2.0, M_PI / 2));
  sim.command(0, 0.5, 0.0, 0.0);
  sim.advance(0.5);
  EXPECT_NEAR(sim.truth(0).x, 1.0, 1e-9);
  EXPECT_NEAR(sim.truth(0).y, 2.0 + 0.25, 2e-3);  // one substep of ramp at most
}

TEST(FleetSim, ArcEndsOnTheCircle) {
  fd::FleetSim sim(one_robot());
  sim.command(0, 0.2, 0.4, 0.0);  // both reached within the first 0.01 s substep
  sim.advance(0.3);               // well inside the 0.6 s watchdog
  // Radius v / ω = 0.5 around (0, 0.5): the robot stays on that circle.
  const fd::SimPose& p = sim.truth(0);
  EXPECT_NEAR(std::hypot(p.x, p.y - 0.5), 0.5, 1e-12);
  EXPECT_NEAR(p.theta, 0.4 * 0.3, 1e-12);
}

TEST(FleetSim, ChassisLimitsAndRamp) {
  fd::FleetSimConfig c = one_robot();
  c.accel_max = 2.0;
  fd::FleetSim sim(c);
  sim.command(0, 5.0, 50.0, 0.0);
  sim.advance(0.1);
  EXPECT_NEAR(sim.truth(0).v, 0.2, 1e-9);  // ramped at 2 m/s^2
  sim.command(0, 5.0, 50.0, 0.1);
  sim.advance(0.65);  // 0.6 s at 2 m/s^2 reach 1.2 m/s; the last command is 0.55 s old
  EXPECT_NEAR(sim.truth(0).v, c.v_max, 1e-9);
  EXPECT_NEAR(sim.truth(0).omega, c.omega_max, 1e-9);
}

TEST(FleetSim, WatchdogStopsARobotWithoutCommands) {
  fd::FleetSim sim(one_robot());
  sim.command(0, 0.5, 0.0, 0.0);
  sim.advance(0.5);
  EXPECT_GT(sim.truth(0).v, 0.4);
  sim.advance(0.7);
  EXPECT_EQ(sim.truth(0).v, 0.0);
  const double x = sim.truth(0).x;
  sim.advance(2.0);
  EXPECT_EQ(sim.truth(0).x, x);
}

TEST(FleetSim, IgnoresNonFiniteCommands) {
  fd::FleetSim sim(one_robot());
  sim.command(0, 0.3, 0.0, 0.0);
  sim.command(0, std::nan(""), 0.0, 0.05);
  sim.advance(0.2);
  EXPECT_NEAR(sim.truth(0).v, 0.3, 1e-12);
  EXPECT_TRUE(std::isfinite(sim.truth(0).x));
}

TEST(FleetSim, DroppedPose) {
  fd::FleetSimConfig c = one_robot();
  c.initial_poses = {0, 0, 0, 3, 0, 0};
  c.drop_robot = 1;
  c.drop_after_s = 1.0;
  fd::FleetSim sim(c);
  sim.advance(0.9);
  EXPECT_TRUE(sim.reports(0));
  EXPECT_TRUE(sim.reports(1));
  sim.advance(1.0);
  EXPECT_TRUE(sim.reports(0));
  EXPECT_FALSE(sim.reports(1));
}

TEST(FleetSim, NoiseIsDeterministicAndOnlyOnTheReport) {
  fd::FleetSimConfig c = one_robot();
  c.noise_xy = 0.01;
  c.noise_theta = 0.01;
  fd::FleetSim a(c), b(c);
  const fd::SimPose pa = a.measured(0), pb = b.measured(0);
  EXPECT_EQ(pa.x, pb.x);
  EXPECT_EQ(pa.theta, pb.theta);
  EXPECT_NE(pa.x, 0.0);
  EXPECT_EQ(a.truth(0).x, 0.0);
  EXPECT_NE(a.measured(0).x, pa.x);  // a new draw each call
}

TEST(FleetSim, ValidationNamesTheField) {
  const auto message = [](const fd::FleetSimConfig& c) {
    try {
      fd::FleetSim sim(c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  fd::FleetSimConfig c = one_robot();
  c.initial_poses = {0, 0};
  EXPECT_NE(message(c).find("initial_poses"), std::string::npos);
  c = one_robot();
  c.initial_poses[2] = std::nan("");
  EXPECT_NE(message(c).find("initial_poses[2]"), std::string::npos);
  c = one_robot();
  c.drop_robot = 1;
  EXPECT_NE(message(c).find("drop_robot"), std::string::npos);
  c = one_robot();
  c.v_max = -1;
  EXPECT_NE(message(c).find("v_max"), std::string::npos);
  EXPECT_TRUE(message(one_robot()).empty());
}
