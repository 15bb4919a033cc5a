// RobotController: loading and validating the checkpoint (clear errors), the zero-output cases
// (no pose, missing or stale peers, non-finite input), limits, and an allocation-free tick.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <new>
#include <string>

#include "formation/deploy/robot_controller.h"
#include "support/alloc_counter.h"
#include "test_actor.h"

namespace fd = formation::deploy;
namespace fe = formation::envs;

namespace {

class ControllerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    actors_ = fd::testing::random_actor_export(params_, 5);
    file_ = fd::testing::temp_path("controller.bin");
    formation::save_actor_export(file_, actors_);
  }
  void TearDown() override { std::filesystem::remove(file_); }

  fd::ControllerOptions options(int robot = 0) const {
    fd::ControllerOptions o;
    o.checkpoint = file_.string();
    o.robot = robot;
    o.expected_robots = 4;
    o.limits.pose_timeout_s = 0.3;
    o.peer_timeout_s = 0.4;
    return o;
  }
  // Feeds robot 0 its pose and every peer at `now`.
  static void feed_all(fd::RobotController& c, double now) {
    c.on_own_pose(now, {-2.0, 1.0, 0.3});
    c.on_peer(now, 1, {2.0, 2.0, 1.0}, {0.1, 0.2, 0.0});
    c.on_peer(now, 2, {2.0, -2.0, -1.0}, {0.0, -0.1, 0.1});
    c.on_peer(now, 3, {-2.0, -2.0, 2.0}, {-0.2, 0.0, -0.1});
  }
  std::string error_of(const fd::ControllerOptions& o) const {
    try {
      fd::RobotController c(o);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  }

  fe::FormationParams params_;
  formation::ActorExport actors_;
  std::filesystem::path file_;
};

TEST_F(ControllerTest, ReportsTheCheckpointsModel) {
  fd::RobotController c(options(2));
  EXPECT_EQ(c.info().robots, 4);
  EXPECT_EQ(c.info().observation_dim, 12);
  EXPECT_FLOAT_EQ(static_cast<float>(c.info().model_dt), params_.dt);
  // Ring 0-1-2-3-0: robot 2's neighbours are 1 and 3.
  EXPECT_EQ(c.info().neighbours, (std::vector<int>{1, 3}));
  EXPECT_EQ(c.info().default_neighbours, (std::vector<int>{1, 3}));
}

TEST_F(ControllerTest, ExplicitNeighboursAreValidated) {
  fd::ControllerOptions o = options(0);
  o.neighbours_from_checkpoint = false;
  o.neighbours = {2};
  fd::RobotController c(o);
  EXPECT_EQ(c.info().neighbours, (std::vector<int>{2}));
  o.neighbours = {0};
  EXPECT_NE(error_of(o).find("neighbours: robot 1"), std::string::npos) << error_of(o);
  o.neighbours = {4};
  EXPECT_NE(error_of(o).find("neighbours: robot 5"), std::string::npos) << error_of(o);
  o.neighbours = {};
  EXPECT_NE(error_of(o).find("neighbours: empty"), std::string::npos) << error_of(o);
}

TEST_F(ControllerTest, ClearErrorsForBadCheckpoints) {
  fd::ControllerOptions o = options();
  o.checkpoint = "/nonexistent/actor.bin";
  EXPECT_NE(error_of(o).find("/nonexistent/actor.bin"), std::string::npos) << error_of(o);

  const auto junk = fd::testing::temp_path("junk.bin");
  { std::ofstream(junk) << "this is not an actor export, just some text of no use"; }
  o.checkpoint = junk.string();
  const std::string junk_error = error_of(o);
  EXPECT_NE(junk_error.find(junk.string()), std::string::npos) << junk_error;
  std::filesystem::remove(junk);

  // Another robot count than the fleet: 3 robots.
  fe::FormationParams three;
  three.num_robots = 3;
  three.offsets = {{1.5F, 0.0F}, {-1.5F, 1.5F}, {-1.5F, -1.5F}};
  const auto other = fd::testing::temp_path("three.bin");
  formation::save_actor_export(other, fd::testing::random_actor_export(three, 1));
  o.checkpoint = other.string();
  const std::string count_error = error_of(o);
  EXPECT_NE(count_error.find("trained for 3 robots, but this fleet has 4"), std::string::npos)
      << count_error;
  std::filesystem::remove(other);

  o = options(4);  // robot index out of range (5, 1-based)
  EXPECT_NE(error_of(o).find("robot 5 (1-based) is outside the valid range 1..4"),
            std::string::npos)
      << error_of(o);

  // An observation layout of another size than this build writes.
  formation::ActorExport wrong = actors_;
  wrong.observation_dim = 10;
  for (auto& shape : wrong.shapes) shape.sizes.front() = 10;
  for (std::size_t i = 0; i < wrong.params.size(); ++i) {
    wrong.params[i].resize(static_cast<std::size_t>(formation::param_count(wrong.shapes[i])));
  }
  const auto layout = fd::testing::temp_path("layout.bin");
  formation::save_actor_export(layout, wrong);
  o = options();
  o.checkpoint = layout.string();
  EXPECT_NE(error_of(o).find("observation_dim 10 does not match"), std::string::npos)
      << error_of(o);
  std::filesystem::remove(layout);

  // A missing environment key.
  formation::ActorExport no_dt = actors_;
  no_dt.env_params.erase("dt");
  const auto missing = fd::testing::temp_path("missing.bin");
  formation::save_actor_export(missing, no_dt);
  o.checkpoint = missing.string();
  EXPECT_NE(error_of(o).find("dt"), std::string::npos) << error_of(o);
  std::filesystem::remove(missing);

  o = options();
  o.peer_timeout_s = 0.0;
  EXPECT_NE(error_of(o).find("peer_timeout"), std::string::npos) << error_of(o);
  o = options();
  o.limits.v_max = 5.0;
  EXPECT_NE(error_of(o).find("v_max"), std::string::npos) << error_of(o);
}

// Same sizes, another observation layout: refused through the loader every deploy path uses,
// with one line that names both layouts.
TEST_F(ControllerTest, RefusesAnotherObservationLayout) {
  const std::string ours = fe::observation_layout(params_);
  EXPECT_EQ(actors_.observation_layout, ours);
  formation::ActorExport other = actors_;
  other.observation_layout = "envs.v0 N=4 O=12: cos,sin(2) p_d-h(2) last_action(2) p_j-p_i";
  const auto file = fd::testing::temp_path("other_layout.bin");
  formation::save_actor_export(file, other);
  fd::ControllerOptions o = options();
  o.checkpoint = file.string();
  const std::string error = error_of(o);
  std::filesystem::remove(file);
  EXPECT_EQ(error, file.string() + ": observation layout \"" + other.observation_layout +
                       "\" differs from this build's \"" + ours +
                       "\" (valid: an actor trained with this build's layout)");
  EXPECT_EQ(error.find('\n'), std::string::npos);

  // A layout string that is not one line is shown as one.
  other.observation_layout = "envs.v1\nsecond line";
  formation::save_actor_export(file, other);
  const std::string escaped = error_of(o);
  std::filesystem::remove(file);
  EXPECT_NE(escaped.find("\"envs.v1\\x0Asecond line\""), std::string::npos) << escaped;
  EXPECT_EQ(escaped.find('\n'), std::string::npos) << escaped;
}

TEST_F(ControllerTest, ZeroUntilPoseAndEveryPeerArrived) {
  fd::RobotController c(options());
  fd::TickResult r = c.tick(1.0);
  EXPECT_EQ(r.state, fd::GateState::no_pose_yet);
  EXPECT_EQ(r.v, 0.0);
  c.on_own_pose(1.0, {-2.0, 1.0, 0.3});
  c.on_peer(1.0, 1, {2.0, 2.0, 1.0}, {0, 0, 0});
  r = c.tick(1.05);
  EXPECT_EQ(r.state, fd::GateState::inputs_stale);
  EXPECT_EQ(r.v, 0.0);
  EXPECT_EQ(r.omega, 0.0);
  feed_all(c, 1.1);
  r = c.tick(1.1);
  EXPECT_EQ(r.state, fd::GateState::running);
}

TEST_F(ControllerTest, RunsWithinLimitsAndStopsOnStaleData) {
  fd::ControllerOptions o = options();
  fd::RobotController c(o);
  double now = 0.0;
  double last_v = 0.0, last_w = 0.0;
  for (int k = 0; k < 40; ++k, now += 0.1) {
    feed_all(c, now);
    const fd::TickResult r = c.tick(now);
    ASSERT_EQ(r.state, fd::GateState::running);
    EXPECT_LE(std::abs(r.v), o.limits.v_max);
    EXPECT_LE(std::abs(r.omega), o.limits.omega_max);
    EXPECT_LE(std::abs(r.v - last_v), o.limits.accel_max * 0.1 + 1e-12);
    EXPECT_LE(std::abs(r.omega - last_w), o.limits.alpha_max * 0.1 + 1e-12);
    last_v = r.v;
    last_w = r.omega;
  }
  EXPECT_TRUE(last_v != 0.0 || last_w != 0.0);  // random actor: it does move
  const double last_fed = now - 0.1;
  // A peer falls silent: zero once its data is older than peer_timeout.
  c.on_own_pose(last_fed + 0.2, {-2.0, 1.0, 0.3});
  c.on_peer(last_fed + 0.2, 1, {2.0, 2.0, 1.0}, {0.1, 0.2, 0.0});
  c.on_peer(last_fed + 0.2, 2, {2.0, -2.0, -1.0}, {0.0, -0.1, 0.1});
  EXPECT_EQ(c.tick(last_fed + 0.35).state, fd::GateState::running);
  const fd::TickResult r = c.tick(last_fed + 0.45);  // robot 4's data is 0.45 s old
  EXPECT_EQ(r.state, fd::GateState::inputs_stale);
  EXPECT_EQ(r.v, 0.0);
  // The own pose falls silent.
  feed_all(c, 10.0);
  EXPECT_EQ(c.tick(10.0).state, fd::GateState::running);
  c.on_peer(10.3, 1, {2.0, 2.0, 1.0}, {0.1, 0.2, 0.0});
  c.on_peer(10.3, 2, {2.0, -2.0, -1.0}, {0.0, -0.1, 0.1});
  c.on_peer(10.3, 3, {-2.0, -2.0, 2.0}, {-0.2, 0.0, -0.1});
  EXPECT_EQ(c.tick(10.35).state, fd::GateState::stale_pose);
}

// An actor trained behind the gate (env key gate = true) brings the gate's limits: the robot's
// gate takes them unless its own parameters set others, and each robot value that differs from
// the trained one is reported once (the node logs ControllerInfo::warnings at start).
TEST_F(ControllerTest, TheGateTakesItsLimitsFromATrainedGateAndReportsADifferingOverride) {
  fe::FormationParams gated = params_;
  gated.deploy.gate = true;
  gated.deploy.gate_v_max = 0.5F;
  gated.deploy.gate_omega_max = 0.8F;
  gated.deploy.gate_accel_max = 0.6F;
  gated.deploy.gate_alpha_max = 1.5F;
  gated.deploy.observation_delay_steps = 1;
  const auto file = fd::testing::temp_path("gated.bin");
  formation::save_actor_export(file, fd::testing::random_actor_export(gated, 5));
  fd::ControllerOptions o = options();
  o.checkpoint = file.string();
  {
    fd::RobotController c(o);
    const fd::ControllerInfo& info = c.info();
    EXPECT_TRUE(info.trained_with_gate);
    EXPECT_EQ(info.gate.v_max, static_cast<double>(0.5F));
    EXPECT_EQ(info.gate.omega_max, static_cast<double>(0.8F));
    EXPECT_EQ(info.gate.accel_max, static_cast<double>(0.6F));
    EXPECT_EQ(info.gate.alpha_max, static_cast<double>(1.5F));
    EXPECT_EQ(info.gate.pose_timeout_s, 0.3);  // not a trained value: the options'
    EXPECT_TRUE(info.warnings.empty()) << info.warnings.front();
    EXPECT_EQ(info.trained_effects,
              "gate (v 0.5 m/s, omega 0.8 rad/s, accel 0.6 m/s^2, alpha 1.5 rad/s^2), observation "
              "delay 1 steps");
    // The commands keep to the trained gate.
    double now = 0.0, last_v = 0.0;
    for (int k = 0; k < 30; ++k, now += 0.1) {
      feed_all(c, now);
      const fd::TickResult r = c.tick(now);
      ASSERT_EQ(r.state, fd::GateState::running);
      EXPECT_LE(std::abs(r.v), info.gate.v_max);
      EXPECT_LE(std::abs(r.v - last_v), info.gate.accel_max * 0.1 + 1e-12);
      last_v = r.v;
    }
    EXPECT_TRUE(c.info().warnings.empty()) << "ticks added a warning";
  }
  // The trained value itself (as a robot parameter in double): no warning; another one: one
  // warning naming both, and the robot's value is used.
  o.gate_overrides.v_max = 0.5;
  o.gate_overrides.accel_max = 0.9;
  fd::RobotController c(o);
  EXPECT_EQ(c.info().gate.v_max, 0.5);
  EXPECT_EQ(c.info().gate.accel_max, 0.9);
  EXPECT_EQ(c.info().gate.omega_max, static_cast<double>(0.8F));
  ASSERT_EQ(c.info().warnings.size(), 1U);
  EXPECT_EQ(c.info().warnings[0],
            "gate accel_max = 0.9 m/s^2 differs from the trained "
            "gate-accel-max = 0.6 m/s^2 of " +
                file.string() + "; the robot's value is used");
  feed_all(c, 0.0);
  c.tick(0.0);
  EXPECT_EQ(c.info().warnings.size(), 1U) << "reported once";
  std::filesystem::remove(file);
}

TEST_F(ControllerTest, AnActorTrainedWithoutTheGateKeepsTheRobotsGateAndSaysSo) {
  fd::ControllerOptions o = options();
  fd::RobotController c(o);
  EXPECT_FALSE(c.info().trained_with_gate);
  EXPECT_EQ(c.info().trained_effects, "none");
  EXPECT_EQ(c.info().gate.v_max, fd::GateLimits{}.v_max);
  EXPECT_EQ(c.info().gate.alpha_max, fd::GateLimits{}.alpha_max);
  ASSERT_EQ(c.info().warnings.size(), 1U);
  EXPECT_EQ(c.info().warnings[0], "the actor of " + file_.string() +
                                      " was trained without the gate (env key gate = false): the "
                                      "robot's gate (v_max 0.7 m/s, omega_max 1 rad/s, accel_max "
                                      "1 m/s^2, alpha_max 2 rad/s^2) limits what it learned");
  o.gate_overrides.omega_max = 0.5;  // nothing trained to compare with: used as given
  fd::RobotController overridden(o);
  EXPECT_EQ(overridden.info().gate.omega_max, 0.5);
  EXPECT_EQ(overridden.info().warnings.size(), 1U);
  o.gate_overrides.omega_max = 9.0;  // the gate's own range still holds
  EXPECT_NE(error_of(o).find("omega_max"), std::string::npos) << error_of(o);
}

TEST_F(ControllerTest, ZeroOnNonFiniteInputs) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  {
    fd::RobotController c(options());
    feed_all(c, 0.0);
    c.tick(0.0);
    c.on_own_pose(0.1, {nan, 1.0, 0.3});
    const fd::TickResult r = c.tick(0.1);
    EXPECT_EQ(r.state, fd::GateState::non_finite_input);
    EXPECT_EQ(r.v, 0.0);
    EXPECT_TRUE(std::isfinite(c.own_pose().x));  // the bad pose never entered the model
  }
  {
    fd::RobotController c(options());
    feed_all(c, 0.0);
    c.tick(0.0);
    c.on_peer(0.1, 2, {2.0, -2.0, -1.0}, {0.0, inf, 0.1});
    const fd::TickResult r = c.tick(0.1);
    EXPECT_EQ(r.v, 0.0);
    EXPECT_NE(r.state, fd::GateState::running);
    EXPECT_TRUE(std::isfinite(c.estimate().x) && std::isfinite(c.estimate().y));
    feed_all(c, 0.2);  // the peer recovers
    EXPECT_EQ(c.tick(0.2).state, fd::GateState::running);
  }
  {
    fd::RobotController c(options());
    c.on_own_pose(0.0, {1e300, 1.0, 0.3});  // finite double, inf as float
    EXPECT_FALSE(c.has_own_pose());
  }
}

// The node refuses a bad message (message_checks.h) and tells the controller: the next tick is zero
// even if good data arrives before it; then the robot runs again once the source is valid.
TEST_F(ControllerTest, ZeroAfterARejectedMessageThenRunsOnValidData) {
  fd::RobotController c(options());
  for (int k = 0; k < 10; ++k) {
    feed_all(c, 0.1 * k);
    ASSERT_EQ(c.tick(0.1 * k).state, fd::GateState::running);
  }
  // A refused odometry message, then a valid one before the tick.
  c.on_rejected_pose();
  feed_all(c, 1.0);
  fd::TickResult r = c.tick(1.0);
  EXPECT_EQ(r.state, fd::GateState::rejected_input);
  EXPECT_EQ(r.v, 0.0);
  EXPECT_EQ(r.omega, 0.0);
  feed_all(c, 1.1);
  EXPECT_EQ(c.tick(1.1).state, fd::GateState::running);
  // A refused odometry message and no valid one since: zero until there is.
  c.on_rejected_pose();
  c.on_peer(1.2, 1, {2.0, 2.0, 1.0}, {0.1, 0.2, 0.0});
  c.on_peer(1.2, 2, {2.0, -2.0, -1.0}, {0.0, -0.1, 0.1});
  c.on_peer(1.2, 3, {-2.0, -2.0, 2.0}, {-0.2, 0.0, -0.1});
  c.tick(1.2);
  r = c.tick(1.25);
  EXPECT_EQ(r.state, fd::GateState::rejected_input);
  EXPECT_EQ(r.v, 0.0);
  feed_all(c, 1.3);
  EXPECT_EQ(c.tick(1.3).state, fd::GateState::running);
  // A refused message on robot 3's topic: zero now, and until robot 3 is heard from again.
  EXPECT_TRUE(c.on_rejected_peer(2));
  c.on_own_pose(1.4, {-2.0, 1.0, 0.3});
  c.on_peer(1.4, 1, {2.0, 2.0, 1.0}, {0.1, 0.2, 0.0});
  c.on_peer(1.4, 3, {-2.0, -2.0, 2.0}, {-0.2, 0.0, -0.1});
  r = c.tick(1.4);
  EXPECT_EQ(r.state, fd::GateState::rejected_input);
  EXPECT_EQ(r.v, 0.0);
  r = c.tick(1.45);
  EXPECT_EQ(r.state, fd::GateState::inputs_stale);
  EXPECT_EQ(r.v, 0.0);
  feed_all(c, 1.5);
  EXPECT_EQ(c.tick(1.5).state, fd::GateState::running);
  // Messages "from" itself or an unknown robot change nothing.
  EXPECT_FALSE(c.on_rejected_peer(0));
  EXPECT_FALSE(c.on_rejected_peer(4));
  EXPECT_FALSE(c.on_rejected_peer(-1));
  feed_all(c, 1.6);
  EXPECT_EQ(c.tick(1.6).state, fd::GateState::running);
}

TEST_F(ControllerTest, IgnoresMessagesFromItselfOrUnknownRobots) {
  fd::RobotController c(options(1));
  EXPECT_FALSE(c.on_peer(0.0, 1, {0, 0, 0}, {0, 0, 0}));
  EXPECT_FALSE(c.on_peer(0.0, 4, {0, 0, 0}, {0, 0, 0}));
  EXPECT_FALSE(c.on_peer(0.0, -1, {0, 0, 0}, {0, 0, 0}));
  EXPECT_TRUE(c.on_peer(0.0, 0, {0, 0, 0}, {0, 0, 0}));
}

TEST_F(ControllerTest, StopIsZero) {
  fd::RobotController c(options());
  for (int k = 0; k < 10; ++k) {
    feed_all(c, 0.1 * k);
    c.tick(0.1 * k);
  }
  const fd::TickResult r = c.stop();
  EXPECT_EQ(r.v, 0.0);
  EXPECT_EQ(r.omega, 0.0);
  EXPECT_EQ(r.state, fd::GateState::stopped);
}

TEST_F(ControllerTest, TickDoesNotAllocate) {
  fd::RobotController c(options());
  feed_all(c, 0.0);
  c.tick(0.0);
  const std::int64_t before = formation::test::allocation_count();
  for (int k = 1; k < 200; ++k) {
    feed_all(c, 0.1 * k);
    c.tick(0.1 * k);
  }
  EXPECT_EQ(formation::test::allocation_count() - before, 0);
}

// Headings arrive as any finite angle (odometry that counts turns, a misbehaving peer): the
// controller acts on them as on the same heading wrapped to (-pi, pi]. Poses and estimates of
// robot 0 and its peers are fed once wrapped and once whole turns away; the commands agree to
// float rounding (the reduction of theta + 2 pi k in double leaves at most an ulp of difference).
TEST_F(ControllerTest, HeadingsManyTurnsAwayActLikeTheirWrappedAngle) {
  constexpr double kTwoPi = 2.0 * M_PI;
  for (const double turns : {3.0, -5.0, 1000.0}) {
    fd::RobotController wrapped(options());
    fd::RobotController unwrapped(options());
    const double shift = turns * kTwoPi;
    for (int k = 0; k < 30; ++k) {
      const double now = 0.1 * k;
      const double spin = 0.05 * k;  // headings move so that every quadrant is crossed
      const fd::Pose2D own{-2.0, 1.0, std::remainder(0.3 + spin, kTwoPi)};
      const fd::Pose2D peers[3] = {{2.0, 2.0, std::remainder(1.0 - spin, kTwoPi)},
                                   {2.0, -2.0, std::remainder(3.0 + spin, kTwoPi)},
                                   {-2.0, -2.0, std::remainder(-3.0 - spin, kTwoPi)}};
      const fd::ReferenceEstimate estimates[3] = {{0.1, 0.2, std::remainder(3.1 + spin, kTwoPi)},
                                                  {0.0, -0.1, std::remainder(-3.1 - spin, kTwoPi)},
                                                  {-0.2, 0.0, 0.1}};
      wrapped.on_own_pose(now, own);
      unwrapped.on_own_pose(now, {own.x, own.y, own.theta + shift});
      for (int j = 0; j < 3; ++j) {
        fd::Pose2D p = peers[j];
        fd::ReferenceEstimate e = estimates[j];
        wrapped.on_peer(now, j + 1, p, e);
        p.theta += shift;
        e.theta -= shift;
        unwrapped.on_peer(now, j + 1, p, e);
      }
      const fd::TickResult a = wrapped.tick(now);
      const fd::TickResult b = unwrapped.tick(now);
      ASSERT_EQ(a.state, fd::GateState::running);
      ASSERT_EQ(b.state, fd::GateState::running) << "turns " << turns << " tick " << k;
      EXPECT_NEAR(a.v, b.v, 1e-4) << "turns " << turns << " tick " << k;
      EXPECT_NEAR(a.omega, b.omega, 1e-4) << "turns " << turns << " tick " << k;
    }
    EXPECT_NEAR(std::remainder(wrapped.estimate().theta - unwrapped.estimate().theta, kTwoPi), 0.0,
                1e-4)
        << "turns " << turns;
  }
}

TEST_F(ControllerTest, ConsensusMovesTheEstimateTowardsTheNeighbours) {
  fd::RobotController c(options(1));  // robot 2: not informed, neighbours 1 and 3 (1-based)
  c.on_own_pose(0.0, {0.0, 0.0, 0.0});
  const fd::ReferenceEstimate start = c.estimate();
  // s_2(0) = p_2 - f_2 = (0, 0) - (-1.5, 1.5).
  EXPECT_FLOAT_EQ(static_cast<float>(start.x), 1.5F);
  EXPECT_FLOAT_EQ(static_cast<float>(start.y), -1.5F);
  for (int k = 0; k < 200; ++k) {
    const double now = 0.1 * k;
    c.on_own_pose(now, {0.0, 0.0, 0.0});
    c.on_peer(now, 0, {3, 3, 0}, {0.5, 0.5, 0.0});
    c.on_peer(now, 2, {3, -3, 0}, {0.5, 0.5, 0.0});
    c.on_peer(now, 3, {-3, -3, 0}, {-9.0, -9.0, 0.0});  // not a neighbour of robot 2
    c.tick(now);
  }
  EXPECT_NEAR(c.estimate().x, 0.5, 1e-4);
  EXPECT_NEAR(c.estimate().y, 0.5, 1e-4);
}

}  // namespace

namespace {

TEST_F(ControllerTest, ProportionalDemoModeIsTheHandPointLaw) {
  fd::ControllerOptions o = options(0);
  o.proportional_gain = 0.5;
  fd::RobotController c(o);
  feed_all(c, 0.0);
  const fd::TickResult r = c.tick(0.0);
  // a = gain (p^d − h) by robot 1's own initial estimate s(0) = p − f, so p^d = p and
  // p^d − h = −d (cos θ, sin θ).
  const double d = 0.6, theta = 0.3;
  EXPECT_NEAR(r.action_x, -0.5 * d * std::cos(theta), 1e-6);
  EXPECT_NEAR(r.action_y, -0.5 * d * std::sin(theta), 1e-6);
  o.proportional_gain = -1.0;
  EXPECT_NE(error_of(o).find("proportional_gain"), std::string::npos);
}

}  // namespace
