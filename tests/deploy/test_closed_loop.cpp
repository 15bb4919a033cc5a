// The four controllers with the shipped trained actor (tests/data/actor.bin) driving the
// simulated fleet in-process, without ROS, from the start poses of deploy_sim.launch: the same
// bar as the ROS end-to-end test (mean hand-point formation error <= 0.15 m within 40 s, no two
// axle centres closer than 0.4 m), deterministic and in milliseconds. Broadcasts reach the peers
// one tick late, as over ROS.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "formation/deploy/fleet_sim.h"
#include "formation/deploy/robot_controller.h"

namespace fd = formation::deploy;

namespace {

struct LoopResult {
  double reached_s = -1.0;    // first time the mean error <= 0.15 m
  double final_error = 0.0;   // m
  double min_distance = 1e9;  // m, over the run
  double max_v = 0.0, max_omega = 0.0;
};

LoopResult run_loop(const char* actor, const std::vector<double>& start, double seconds) {
  const double offsets[4][2] = {{1.5, 1.5}, {-1.5, 1.5}, {1.5, -1.5}, {-1.5, -1.5}};
  fd::FleetSimConfig sim_config;
  sim_config.initial_poses = start;
  fd::FleetSim sim(sim_config);
  std::vector<fd::RobotController> controllers;
  for (int i = 0; i < 4; ++i) {
    fd::ControllerOptions o;
    // DEPLOY_TEST_ACTOR: try another actor.bin (e.g. the main job's) against the same bar.
    const char* other = std::getenv("DEPLOY_TEST_ACTOR");
    o.checkpoint = other != nullptr ? other : actor;
    o.robot = i;
    o.expected_robots = 4;
    controllers.emplace_back(o);
  }
  std::vector<fd::Pose2D> sent_pose(4);
  std::vector<fd::ReferenceEstimate> sent_estimate(4);
  std::vector<bool> sent(4, false);
  LoopResult r;
  const double period = 0.1;
  for (int k = 0; k * period <= seconds; ++k) {
    const double now = k * period;
    sim.advance(now);
    for (int i = 0; i < 4; ++i) {
      const fd::SimPose p = sim.measured(i);
      controllers[static_cast<std::size_t>(i)].on_own_pose(now, {p.x, p.y, p.theta});
      for (int j = 0; j < 4; ++j) {
        if (j != i && sent[static_cast<std::size_t>(j)]) {
          controllers[static_cast<std::size_t>(i)].on_peer(
              now, j, sent_pose[static_cast<std::size_t>(j)],
              sent_estimate[static_cast<std::size_t>(j)]);
        }
      }
    }
    for (int i = 0; i < 4; ++i) {
      fd::RobotController& c = controllers[static_cast<std::size_t>(i)];
      const fd::TickResult t = c.tick(now);
      sim.command(i, t.v, t.omega, now);
      r.max_v = std::max(r.max_v, std::abs(t.v));
      r.max_omega = std::max(r.max_omega, std::abs(t.omega));
      sent_pose[static_cast<std::size_t>(i)] = c.own_pose();
      sent_estimate[static_cast<std::size_t>(i)] = c.estimate();
      sent[static_cast<std::size_t>(i)] = c.has_own_pose();
    }
    double error = 0.0;
    for (int i = 0; i < 4; ++i) {
      const fd::SimPose& p = sim.truth(i);
      const double hx = p.x + 0.6 * std::cos(p.theta), hy = p.y + 0.6 * std::sin(p.theta);
      error += std::hypot(hx - offsets[i][0], hy - offsets[i][1]) / 4.0;
      for (int j = i + 1; j < 4; ++j) {
        r.min_distance =
            std::min(r.min_distance, std::hypot(p.x - sim.truth(j).x, p.y - sim.truth(j).y));
      }
    }
    if (r.reached_s < 0.0 && error <= 0.15) r.reached_s = now;
    r.final_error = error;
  }
  return r;
}

}  // namespace

void expect_formation(const char* actor) {
  const LoopResult r =
      run_loop(actor, {2.8, 0.4, 2.5, -0.6, 2.9, -1.2, 0.3, -2.8, 0.9, -2.9, -0.5, -2.2}, 40.0);
  EXPECT_GE(r.reached_s, 0.0) << "never within 0.15 m";
  EXPECT_LE(r.reached_s, 40.0);
  EXPECT_LE(r.final_error, 0.15);
  EXPECT_GE(r.min_distance, 0.4);
  EXPECT_LE(r.max_v, 0.7);
  EXPECT_LE(r.max_omega, 1.0);
  std::printf("%s: reached 0.15 m after %.1f s, error %.4f m at 40 s, min distance %.3f m\n", actor,
              r.reached_s, r.final_error, r.min_distance);
}

// The trained actor the ROS end-to-end test uses.
TEST(ClosedLoop, ShippedActorReachesTheFormation) {
  expect_formation(FORMATION_TEST_DATA "/actor.bin");
}

// A MADDPG actor of the trainer (tests/data/README.md): meets the bar in this synchronous loop.
TEST(ClosedLoop, MaddpgActorReachesTheFormation) {
  expect_formation(FORMATION_TEST_DATA "/maddpg_actor.bin");
}
