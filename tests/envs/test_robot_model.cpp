// The robot-side model alone: closed-form kinematics, limits, consensus, the observation layout.
#include "formation/envs/robot_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <vector>

#include "formation/core/rng.h"

namespace formation::envs {
namespace {

// One step of the env's robot model for one robot: limits, conversion, integration.
Pose move(Pose p, float ax, float ay, float dt = 0.1F, float d = 0.6F, float v_max = 1.0F,
          float omega_max = 1.0F, Twist* used = nullptr) {
  const Vec2 a = applied_action(ax, ay, v_max);
  const fastmath::SinCos sc = fastmath::sincos(p.theta);
  const Twist u = limited_twist(a, sc.cos, sc.sin, d, omega_max);
  if (used != nullptr) *used = u;
  return integrate_unicycle(p, u, dt);
}

Vec2 hand_of(Pose p, float d = 0.6F) {
  return hand_point(p.x, p.y, std::cos(p.theta), std::sin(p.theta), d);
}

TEST(Kinematics, StraightLineMovesTheHandPointByExactlyADt) {
  const Pose start{0.5F, -1.0F, 0.3F};
  // a along the heading: omega = 0 up to rounding, no limit active.
  const float ax = 0.8F * std::cos(0.3F);
  const float ay = 0.8F * std::sin(0.3F);
  Twist u;
  const Pose end = move(start, ax, ay, 0.1F, 0.6F, 1.0F, 1.0F, &u);
  EXPECT_NEAR(u.v, 0.8F, 1e-6F);
  EXPECT_NEAR(u.omega, 0.0F, 1e-6F);
  const Vec2 h0 = hand_of(start);
  const Vec2 h1 = hand_of(end);
  EXPECT_NEAR(h1.x - h0.x, ax * 0.1F, 1e-6F);
  EXPECT_NEAR(h1.y - h0.y, ay * 0.1F, 1e-6F);
  EXPECT_NEAR(end.theta, 0.3F, 1e-6F);
}

TEST(Kinematics, ZeroTwistIsExactlyStill) {
  const Pose start{1.25F, 2.5F, -2.0F};
  const Pose end = integrate_unicycle(start, {0.0F, 0.0F}, 0.1F);
  EXPECT_EQ(end.x, start.x);
  EXPECT_EQ(end.y, start.y);
  EXPECT_EQ(end.theta, start.theta);
}

TEST(Kinematics, PureRotation) {
  // a perpendicular to the heading: v = 0, omega = |a| / d = 0.5 rad/s (below omega_max).
  const Pose start{0.0F, 0.0F, 1.0F};
  const float ax = -0.3F * std::sin(1.0F);
  const float ay = 0.3F * std::cos(1.0F);
  Twist u;
  const Pose end = move(start, ax, ay, 0.1F, 0.6F, 1.0F, 1.0F, &u);
  EXPECT_NEAR(u.v, 0.0F, 1e-7F);
  EXPECT_NEAR(u.omega, 0.5F, 1e-6F);
  EXPECT_NEAR(end.x, 0.0F, 1e-7F);
  EXPECT_NEAR(end.y, 0.0F, 1e-7F);
  EXPECT_NEAR(end.theta, 1.05F, 1e-6F);
}

TEST(Kinematics, ArcMatchesTheClosedForm) {
  for (float theta : {0.0F, 0.7F, -2.9F, 3.1F}) {
    for (float omega : {0.8F, -0.35F, 1e-5F}) {
      const Pose start{0.2F, -0.4F, theta};
      const float v = 0.6F;
      const Pose end = integrate_unicycle(start, {v, omega}, 0.1F);
      const double th = theta, w = omega, dt = 0.1;
      const double x = 0.2 + v / w * (std::sin(th + w * dt) - std::sin(th));
      const double y = -0.4 - v / w * (std::cos(th + w * dt) - std::cos(th));
      EXPECT_NEAR(end.x, x, 1e-6) << theta << " " << omega;
      EXPECT_NEAR(end.y, y, 1e-6) << theta << " " << omega;
      EXPECT_NEAR(end.theta, std::remainder(th + w * dt, 2 * M_PI), 1e-6);
    }
  }
}

// The hand point is a single integrator at every instant (h' = a); over a step with constant
// (v, omega) its velocity turns with the robot, h(dt) - h(0) = (integral of R(omega t)) a, which
// equals a dt to first order. Both are checked.
TEST(Kinematics, HandPointFollowsTheAction) {
  rng::Lane lane(5, rng::Stream::test, 0);
  for (int n = 0; n < 1000; ++n) {
    const Pose start{lane.next_uniform(-3, 3), lane.next_uniform(-3, 3),
                     lane.next_uniform(-3.14F, 3.14F)};
    // |a| <= 0.5 keeps omega = |a_perp| / d below omega_max = 1: no limit active.
    const float ax = lane.next_uniform(-0.35F, 0.35F);
    const float ay = lane.next_uniform(-0.35F, 0.35F);
    const fastmath::SinCos sc = fastmath::sincos(start.theta);
    const Twist u = hand_point_to_twist({ax, ay}, sc.cos, sc.sin, 0.6F);
    // Instantaneous inverse: v (c, s) + d omega (-s, c) = a.
    EXPECT_NEAR(u.v * sc.cos - 0.6F * u.omega * sc.sin, ax, 1e-6F);
    EXPECT_NEAR(u.v * sc.sin + 0.6F * u.omega * sc.cos, ay, 1e-6F);
    const Pose end = move(start, ax, ay);
    const Vec2 h0 = hand_of(start);
    const Vec2 h1 = hand_of(end);
    const double w = u.omega, dt = 0.1;
    const double s = std::sin(w * dt) / w, c = (1 - std::cos(w * dt)) / w;
    EXPECT_NEAR(h1.x - h0.x, s * ax - c * ay, 2e-6);
    EXPECT_NEAR(h1.y - h0.y, c * ax + s * ay, 2e-6);
    // First order: |dh - a dt| <= |omega| dt^2 |a| / 2.
    const double bound = std::fabs(w) * dt * dt * std::hypot(ax, ay) / 2 + 2e-6;
    EXPECT_LE(std::hypot(h1.x - h0.x - ax * dt, h1.y - h0.y - ay * dt), bound);
  }
}

TEST(Kinematics, HeadingWrapsTo_MinusPiPi) {
  const Pose end = integrate_unicycle({0.0F, 0.0F, 3.1F}, {0.0F, 1.0F}, 0.1F);
  EXPECT_NEAR(end.theta, 3.2F - 2.0F * 3.14159265F, 1e-6F);
  EXPECT_GT(end.theta, -3.14159265F);
}

// Property test over random, extreme, NaN and inf actions: the limits hold and everything
// stays finite.
TEST(Limits, NeverExceededForAnyAction) {
  const float specials[] = {0.0F,     -0.0F,    1e-45F,    -1e-38F, 1e30F, -1e30F, FLT_MAX,
                            -FLT_MAX, INFINITY, -INFINITY, NAN,     1.0F,  -1.0F,  0.70710678F};
  rng::Lane lane(11, rng::Stream::test, 1);
  const float dt = 0.1F, d = 0.6F, v_max = 1.0F, omega_max = 1.0F;
  Pose p{0.0F, 0.0F, 0.0F};
  int nonfinite = 0;
  for (int n = 0; n < 20000; ++n) {
    float ax, ay;
    switch (n % 4) {
      case 0:
        ax = lane.next_normal() * 3.0F;
        ay = lane.next_normal() * 3.0F;
        break;
      case 1:
        ax = specials[lane.next_below(14)];
        ay = specials[lane.next_below(14)];
        break;
      case 2:
        ax = lane.next_normal() * std::pow(10.0F, lane.next_uniform(-30, 30));
        ay = lane.next_normal() * std::pow(10.0F, lane.next_uniform(-30, 30));
        break;
      default:
        ax = lane.next_uniform(-1, 1);
        ay = specials[lane.next_below(14)];
    }
    if (!action_is_finite(ax, ay)) ++nonfinite;
    const Vec2 a = applied_action(ax, ay, v_max);
    ASSERT_TRUE(std::isfinite(a.x) && std::isfinite(a.y)) << ax << " " << ay;
    ASSERT_LE(std::hypot(static_cast<double>(a.x), static_cast<double>(a.y)),
              static_cast<double>(v_max) * (1 + 1e-6))
        << ax << " " << ay;
    if (std::isfinite(ax) && std::isfinite(ay) && std::hypot(double(ax), double(ay)) > v_max &&
        std::hypot(double(ax), double(ay)) < 1e300) {
      // Direction kept: the clipped vector is parallel to the original.
      const double cross = (double(a.x) * double(ay) - double(a.y) * double(ax)) /
                           std::hypot(double(ax), double(ay));
      ASSERT_NEAR(cross, 0.0, 1e-6) << ax << " " << ay;
      ASSERT_GT(double(a.x) * double(ax) + double(a.y) * double(ay), 0.0);
    }
    const fastmath::SinCos sc = fastmath::sincos(p.theta);
    const Twist u = limited_twist(a, sc.cos, sc.sin, d, omega_max);
    ASSERT_LE(std::fabs(u.omega), omega_max);
    ASSERT_LE(std::fabs(u.v), v_max * (1 + 1e-6F));
    const Pose next = integrate_unicycle(p, u, dt);
    ASSERT_TRUE(std::isfinite(next.x) && std::isfinite(next.y) && std::isfinite(next.theta));
    ASSERT_LE(std::fabs(fastmath::wrap_angle(next.theta - p.theta)), dt * omega_max * (1 + 1e-5F));
    ASSERT_GT(next.theta, -3.14159265F);
    ASSERT_LE(next.theta, 3.14159266F);
    p = next;
  }
  EXPECT_GT(nonfinite, 1000);  // the generator did exercise the non-finite path
}

TEST(Limits, ShortActionsPassUnchangedAndLongOnesAreScaled) {
  const Vec2 short_a = applied_action(0.3F, -0.4F, 1.0F);
  EXPECT_EQ(short_a.x, 0.3F);
  EXPECT_EQ(short_a.y, -0.4F);
  const Vec2 long_a = applied_action(3.0F, 4.0F, 1.0F);
  EXPECT_NEAR(long_a.x, 0.6F, 1e-7F);
  EXPECT_NEAR(long_a.y, 0.8F, 1e-7F);
  const Vec2 huge = applied_action(FLT_MAX, FLT_MAX, 2.0F);
  EXPECT_NEAR(huge.x, std::sqrt(2.0F), 1e-6F);
  EXPECT_NEAR(huge.y, std::sqrt(2.0F), 1e-6F);
  const Vec2 bad = applied_action(NAN, 0.5F, 1.0F);
  EXPECT_EQ(bad.x, 0.0F);
  EXPECT_EQ(bad.y, 0.0F);
  EXPECT_EQ(clamp_omega(2.5F, 1.0F), 1.0F);
  EXPECT_EQ(clamp_omega(-2.5F, 1.0F), -1.0F);
  EXPECT_EQ(clamp_omega(0.25F, 1.0F), 0.25F);
}

// ---- consensus -----------------------------------------------------------------------------

// Runs the consensus update alone (robots do not matter to it) and returns the worst distance
// of any estimate from the reference after `steps` steps.
double consensus_residual(FormationParams params, int steps, float start_spread,
                          bool check_short_way = false) {
  params.horizon = std::max(steps, 1);  // the reference table covers the whole run
  const FormationModel model = make_model(params);
  const int n = model.num_robots;
  rng::Lane lane(3, rng::Stream::test, 2);
  std::vector<Estimate> est(static_cast<std::size_t>(n));
  const ReferencePoint ref0 = model.reference_table[0];
  for (auto& e : est) {
    e = {ref0.x + lane.next_uniform(-start_spread, start_spread),
         ref0.y + lane.next_uniform(-start_spread, start_spread),
         fastmath::wrap_angle(ref0.theta + lane.next_uniform(-0.5F, 0.5F))};
  }
  ReferencePoint ref = ref0;
  for (int t = 0; t < steps; ++t) {
    ref = model.reference_table[static_cast<std::size_t>(t)];
    std::vector<Estimate> next(est.size());
    for (int i = 0; i < n; ++i) {
      std::vector<Estimate> nbrs;
      for (int m = model.neighbour_begin[i]; m < model.neighbour_begin[i + 1]; ++m) {
        nbrs.push_back(est[static_cast<std::size_t>(model.neighbours[m])]);
      }
      next[i] = consensus_update(est[i], nbrs.data(), static_cast<int>(nbrs.size()),
                                 model.informed_gain[i], ref, params.consensus_gain, params.dt);
      if (check_short_way) {
        EXPECT_GT(std::fabs(next[i].theta), 2.5F) << t;
      }
    }
    est = next;
  }
  ref = model.reference_table[static_cast<std::size_t>(steps)];
  double worst = 0;
  for (const auto& e : est) {
    worst = std::max({worst, std::fabs(double(e.x) - ref.x), std::fabs(double(e.y) - ref.y),
                      std::fabs(double(fastmath::wrap_angle(e.theta - ref.theta)))});
  }
  return worst;
}

TEST(Consensus, ConvergesOnEveryConnectedGraph) {
  for (GraphKind kind : {GraphKind::ring, GraphKind::complete, GraphKind::line, GraphKind::star,
                         GraphKind::custom}) {
    FormationParams p;
    p.graph = kind;
    if (kind == GraphKind::custom) p.edges = {{0, 2}, {2, 1}, {1, 3}};  // a path 0-2-1-3
    p.reference.x0 = 1.0F;
    p.reference.y0 = -2.0F;
    p.reference.theta0 = 0.5F;
    const double start = consensus_residual(p, 0, 3.0F);
    const double end = consensus_residual(p, 400, 3.0F);
    EXPECT_GT(start, 0.5) << static_cast<int>(kind);
    EXPECT_LT(end, 1e-4) << static_cast<int>(kind);
  }
}

TEST(Consensus, TracksAMovingReference) {
  FormationParams line;
  line.reference.kind = ReferenceKind::line;
  line.reference.vx = 0.3F;
  line.reference.vy = -0.1F;
  EXPECT_LT(consensus_residual(line, 400, 3.0F), 1e-4);
  FormationParams circle;
  circle.reference.kind = ReferenceKind::circle;
  circle.reference.radius = 2.0F;
  circle.reference.angular_speed = 0.2F;
  // The step's average reference rate is fed forward: no lag beyond float rounding.
  EXPECT_LT(consensus_residual(circle, 400, 3.0F), 1e-4);
}

TEST(Consensus, HeadingTakesTheShortWayAcrossPi) {
  FormationParams p;
  p.graph = GraphKind::complete;
  p.reference.theta0 = 3.1F;  // estimates start around 3.1 +- 0.5, some wrapped to negative
  EXPECT_LT(consensus_residual(p, 400, 0.1F, /*check_short_way=*/true), 1e-4);
}

TEST(Consensus, DesiredPositionIsEquation15) {
  const Vec2 pd = desired_position({1.0F, 2.0F, 0.5F}, {1.5F, -1.5F});
  const double c = std::cos(0.5), s = std::sin(0.5);
  EXPECT_NEAR(pd.x, 1.0 + c * 1.5 + s * 1.5, 1e-6);
  EXPECT_NEAR(pd.y, 2.0 + s * 1.5 - c * 1.5, 1e-6);
}

// The layout string is in every actor.bin, and deploy refuses any other: its text is pinned (a
// change must come with a new version tag, and makes every earlier actor unusable on purpose).
TEST(ObservationLayout, TextIsPinned) {
  FormationParams p;
  EXPECT_EQ(observation_layout(p),
            "envs.v1 N=4 O=12: p_d-h(2) cos,sin(2) last_action(2) p_j-p_i for j!=i (2 each)");
  p.num_robots = 7;
  EXPECT_EQ(observation_layout(p),
            "envs.v1 N=7 O=18: p_d-h(2) cos,sin(2) last_action(2) p_j-p_i for j!=i (2 each)");
}

TEST(ObservationLayout, NearErrorFieldsAppendTwoClampedMagnifiedErrors) {
  FormationParams p;
  p.near_error_gain = 10.0F;
  EXPECT_EQ(observation_dim(p), 14);
  EXPECT_EQ(observation_layout(p),
            "envs.v1 N=4 O=14: p_d-h(2) cos,sin(2) last_action(2) p_j-p_i "
            "for j!=i (2 each) clamp(k(p_d-h),-1,1)(2)");
  EXPECT_EQ(near_error_feature(0.05F, 10.0F), 10.0F * 0.05F);
  EXPECT_EQ(near_error_feature(-0.02F, 10.0F), 10.0F * -0.02F);
  EXPECT_EQ(near_error_feature(0.1F, 10.0F), 1.0F);
  EXPECT_EQ(near_error_feature(-3.0F, 10.0F), -1.0F);
  EXPECT_EQ(near_error_feature(0.0F, 10.0F), 0.0F);

  const float xs[] = {0.0F, 3.0F, 0.0F, 3.0F};
  const float ys[] = {0.0F, 0.0F, 3.0F, 3.0F};
  std::vector<float> with(14, -7.0F);
  std::vector<float> without(12, -7.0F);
  const Vec2 desired{0.63F, -0.004F};
  const Vec2 hand{0.6F, 0.0F};
  const float thetas[] = {0.0F, 0.5F, -2.0F, 3.0F};
  write_observation(0, 4, desired, hand, 1.0F, 0.0F, {0.1F, 0.2F}, xs, ys, thetas, 1,
                    {0.0F, 10.0F, false}, with.data(), 1);
  write_observation(0, 4, desired, hand, 1.0F, 0.0F, {0.1F, 0.2F}, xs, ys, thetas, 1, {},
                    without.data(), 1);
  for (int f = 0; f < 12; ++f) EXPECT_EQ(with[f], without[f]) << "field " << f;
  EXPECT_EQ(with[12], near_error_feature(desired.x - hand.x, 10.0F));
  EXPECT_EQ(with[13], near_error_feature(desired.y - hand.y, 10.0F));
  EXPECT_NEAR(with[12], 0.3F, 1e-5F);
  EXPECT_NEAR(with[13], -0.04F, 1e-6F);
}

TEST(ObservationLayout, PeerHeadingsFollowTheNearErrorFieldsAndRespectTheSensingRadius) {
  FormationParams p;
  p.peer_headings = true;
  EXPECT_EQ(observation_dim(p), 18);
  EXPECT_EQ(peer_heading_field(p), 12);
  EXPECT_EQ(observation_layout(p),
            "envs.v1 N=4 O=18: p_d-h(2) cos,sin(2) last_action(2) p_j-p_i "
            "for j!=i (2 each) cos,sin theta_j for j!=i (2 each)");
  p.near_error_gain = 5.0F;
  EXPECT_EQ(observation_dim(p), 20);
  EXPECT_EQ(peer_heading_field(p), 14);
  EXPECT_EQ(observation_layout(p),
            "envs.v1 N=4 O=20: p_d-h(2) cos,sin(2) last_action(2) p_j-p_i "
            "for j!=i (2 each) clamp(k(p_d-h),-1,1)(2) cos,sin theta_j for "
            "j!=i (2 each)");

  // Robot 2 is 3 m from robot 1, robot 3 and 4 farther (3 m, 4.24 m) from robot 2's view.
  const float xs[] = {0.0F, 3.0F, 0.0F, 3.0F};
  const float ys[] = {0.0F, 0.0F, 3.0F, 3.0F};
  const float thetas[] = {0.0F, 0.5F, -2.0F, 3.0F};
  std::vector<float> obs(20, -7.0F);
  write_observation(1, 4, {0.0F, 0.0F}, {0.0F, 0.0F}, 1.0F, 0.0F, {}, xs, ys, thetas, 1,
                    {3.5F, 5.0F, true}, obs.data(), 1);
  const fastmath::SinCos h0 = fastmath::sincos(thetas[0]);
  const fastmath::SinCos h3 = fastmath::sincos(thetas[3]);
  EXPECT_EQ(obs[14], h0.cos);  // robot 1 (index 0), 3 m away: sensed
  EXPECT_EQ(obs[15], h0.sin);
  EXPECT_EQ(obs[16], 0.0F);  // robot 3 (index 2), 4.24 m away: beyond 3.5 m
  EXPECT_EQ(obs[17], 0.0F);
  EXPECT_EQ(obs[18], h3.cos);  // robot 4 (index 3), 3 m away
  EXPECT_EQ(obs[19], h3.sin);
  EXPECT_EQ(obs[8], 0.0F);  // the same robot's offset is unsensed too
}

}  // namespace
}  // namespace formation::envs
