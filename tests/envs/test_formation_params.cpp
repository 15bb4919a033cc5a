// Every validation message, exact text: key, bad value, valid range.
#include "formation/envs/formation_params.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>

#include "envs_test_util.h"
#include "formation/envs/analytic_controller.h"
#include "formation/envs/formation_batch.h"

namespace formation::envs {
namespace {

std::string message_of(const FormationParams& params) {
  try {
    validate(params);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

FormationParams with(const std::function<void(FormationParams&)>& change) {
  FormationParams p;
  change(p);
  return p;
}

TEST(FormationParams, EveryDeployEffectIsOffByDefault) {
  const DeployEffects fx = FormationParams{}.deploy;
  EXPECT_FALSE(fx.gate);
  EXPECT_EQ(fx.observation_delay_steps, 0);
  EXPECT_EQ(fx.pose_noise_xy, 0.0F);
  EXPECT_EQ(fx.pose_noise_theta, 0.0F);
  EXPECT_EQ(fx.actuation_scale_min, 1.0F);
  EXPECT_EQ(fx.actuation_scale_max, 1.0F);
  EXPECT_EQ(fx.actuation_latency_min_steps, 0);
  EXPECT_EQ(fx.actuation_latency_max_steps, 0);
  // The gate's values are deploy/'s GateLimits defaults (deploy/safety_gate.h).
  EXPECT_EQ(fx.gate_v_max, 0.7F);
  EXPECT_EQ(fx.gate_omega_max, 1.0F);
  EXPECT_EQ(fx.gate_accel_max, 1.0F);
  EXPECT_EQ(fx.gate_alpha_max, 2.0F);
}

TEST(FormationParams, DefaultsAreValidAndMatchTheDesignCard) {
  const FormationParams p;
  EXPECT_NO_THROW(validate(p));
  EXPECT_EQ(p.num_robots, 4);
  EXPECT_EQ(p.dt, 0.1F);
  EXPECT_EQ(p.hand_offset, 0.6F);
  EXPECT_EQ(p.v_max, 1.0F);
  EXPECT_EQ(p.omega_max, 1.0F);
  EXPECT_EQ(p.graph, GraphKind::ring);
  ASSERT_EQ(p.offsets.size(), 4U);
  EXPECT_EQ(p.offsets[1].x, -1.5F);
  EXPECT_EQ(p.offsets[2].y, -1.5F);
  EXPECT_EQ(p.consensus_gain, 2.0F);
  EXPECT_EQ(p.reference_gain, 2.0F);
  EXPECT_EQ(p.informed, std::vector<int>{0});
  EXPECT_EQ(p.control_weight, 0.01F);
  EXPECT_EQ(p.r_safe, 0.6F);
  EXPECT_EQ(p.r_col, 0.4F);
  EXPECT_EQ(p.horizon, 100);
  EXPECT_EQ(p.initial_half_width, 3.0F);
  EXPECT_EQ(p.initial_min_distance, 0.6F);
}

TEST(FormationParams, EveryBuiltInGraphIsValidForFourRobots) {
  for (GraphKind kind : {GraphKind::ring, GraphKind::complete, GraphKind::line, GraphKind::star}) {
    EXPECT_NO_THROW(validate(with([&](FormationParams& p) { p.graph = kind; })));
  }
}

TEST(FormationParams, GraphEdges) {
  const FormationModel ring = make_model(FormationParams{});
  ASSERT_EQ(ring.edges.size(), 4U);
  EXPECT_EQ(ring.degree, (std::vector<int>{2, 2, 2, 2}));
  // Robot 0's neighbours in the ring 0-1-2-3-0, increasing order.
  EXPECT_EQ(ring.neighbours[0], 1);
  EXPECT_EQ(ring.neighbours[1], 3);
  const FormationModel star =
      make_model(with([](FormationParams& p) { p.graph = GraphKind::star; }));
  EXPECT_EQ(star.degree, (std::vector<int>{3, 1, 1, 1}));
  const FormationModel line =
      make_model(with([](FormationParams& p) { p.graph = GraphKind::line; }));
  EXPECT_EQ(line.degree, (std::vector<int>{1, 2, 2, 1}));
  const FormationModel complete =
      make_model(with([](FormationParams& p) { p.graph = GraphKind::complete; }));
  EXPECT_EQ(complete.edges.size(), 6U);
  EXPECT_EQ(ring.informed, (std::vector<std::uint8_t>{1, 0, 0, 0}));
  EXPECT_EQ(ring.informed_gain[0], 2.0F);
  EXPECT_EQ(ring.informed_gain[1], 0.0F);
  EXPECT_EQ(ring.observation_dim, 12);
  EXPECT_EQ(ring.reference_table.size(), 101U);
}

struct Case {
  const char* name;
  std::function<void(FormationParams&)> change;
  const char* message;
};

TEST(FormationParams, EveryValidationMessage) {
  const Case cases[] = {
      {"N<2", [](FormationParams& p) { p.num_robots = 1; },
       "robots: 1 is outside the valid range [2, 64]"},
      {"N>64", [](FormationParams& p) { p.num_robots = 65; },
       "robots: 65 is outside the valid range [2, 64]"},
      {"dt=0", [](FormationParams& p) { p.dt = 0.0F; }, "dt: 0 is outside the valid range (0, 10]"},
      {"dt<0", [](FormationParams& p) { p.dt = -0.1F; },
       "dt: -0.1 is outside the valid range (0, 10]"},
      {"dt nan", [](FormationParams& p) { p.dt = NAN; },
       "dt: nan is outside the valid range (0, 10]"},
      {"d", [](FormationParams& p) { p.hand_offset = 0.0F; },
       "hand-offset: 0 is outside the valid range (0, 10]"},
      {"v_max", [](FormationParams& p) { p.v_max = -1.0F; },
       "v-max: -1 is outside the valid range (0, 100]"},
      {"omega_max", [](FormationParams& p) { p.omega_max = 0.0F; },
       "omega-max: 0 is outside the valid range (0, 100]"},
      {"turn per step", [](FormationParams& p) { p.omega_max = 20.0F; },
       "omega-max: dt * omega-max = 2 is outside the valid range (0, 1] (at most 1 rad of turn per "
       "step)"},
      {"offset count", [](FormationParams& p) { p.offsets.pop_back(); },
       "offsets: 3 entries for robots = 4 (need exactly one per robot)"},
      {"offset count N", [](FormationParams& p) { p.num_robots = 5; },
       "offsets: 4 entries for robots = 5 (need exactly one per robot)"},
      {"coincident", [](FormationParams& p) { p.offsets[3] = p.offsets[1]; },
       "offsets: robots 1 and 3 share the offset (-1.5, 1.5) (offsets must be distinct)"},
      {"offset inf", [](FormationParams& p) { p.offsets[2].x = INFINITY; },
       "offsets: inf is outside the valid range 2..64 pairs of numbers in [-1000, 1000]"},
      {"custom empty", [](FormationParams& p) { p.graph = GraphKind::custom; },
       "edges: empty (a custom graph needs at least one edge)"},
      {"self loop",
       [](FormationParams& p) {
         p.graph = GraphKind::custom;
         p.edges = {{0, 1}, {1, 1}};
       },
       "edges: edge (1, 1) is a self loop"},
      {"out of range",
       [](FormationParams& p) {
         p.graph = GraphKind::custom;
         p.edges = {{0, 4}};
       },
       "edges: edge (0, 4) names robot 4, outside the valid range 0..3"},
      {"negative robot",
       [](FormationParams& p) {
         p.graph = GraphKind::custom;
         p.edges = {{-1, 2}};
       },
       "edges: -1 is outside the valid range 0..4096 pairs of integers in [0, 63]"},
      {"duplicate",
       [](FormationParams& p) {
         p.graph = GraphKind::custom;
         p.edges = {{0, 1}, {1, 2}, {1, 0}};
       },
       "edges: edge (1, 0) appears twice"},
      {"disconnected",
       [](FormationParams& p) {
         p.graph = GraphKind::custom;
         p.edges = {{0, 1}, {2, 3}};
       },
       "graph: disconnected (robot 2 cannot reach robot 0); the communication graph must be "
       "connected"},
      {"edges without custom",
       [](FormationParams& p) {
         p.edges = {{0, 1}};
       },
       "edges: 1 entries given but graph is not custom (edges are read only for graph = custom)"},
      {"none informed", [](FormationParams& p) { p.informed.clear(); },
       "informed: 0 items is outside the valid range 1..64 integers in [0, 63]"},
      {"informed range", [](FormationParams& p) { p.informed = {5}; },
       "informed: robot 5 is outside the valid range 0..3"},
      {"informed twice",
       [](FormationParams& p) {
         p.informed = {2, 2};
       },
       "informed: robot 2 is listed twice"},
      {"kappa 0", [](FormationParams& p) { p.consensus_gain = 0.0F; },
       "consensus-gain: 0 is outside the valid range (0, 1000]"},
      {"kappa0 0", [](FormationParams& p) { p.reference_gain = -2.0F; },
       "reference-gain: -2 is outside the valid range (0, 1000]"},
      {"unstable", [](FormationParams& p) { p.consensus_gain = 5.0F; },
       "consensus-gain: dt * (consensus-gain * degree + reference-gain * informed) = 1.2 for robot "
       "0 (degree 2) is outside the stable range [0, 1)"},
      {"unstable hub",
       [](FormationParams& p) {
         p.graph = GraphKind::star;
         p.informed = {1};
         p.dt = 0.2F;
       },
       "consensus-gain: dt * (consensus-gain * degree + reference-gain * informed) = 1.2 for robot "
       "0 (degree 3) is outside the stable range [0, 1)"},
      {"theta0", [](FormationParams& p) { p.reference.theta0 = 4.0F; },
       "reference-theta0: 4 is outside the valid range [-3.1415927, 3.1415927]"},
      {"line vx", [](FormationParams& p) { p.reference.vx = NAN; },
       "reference-vx: nan is outside the valid range [-100, 100]"},
      {"circle radius",
       [](FormationParams& p) {
         p.reference.kind = ReferenceKind::circle;
         p.reference.radius = 0.0F;
       },
       "reference-radius: 0 is outside the valid range (0, 1e+06] (reference = circle)"},
      {"circle speed",
       [](FormationParams& p) {
         p.reference.kind = ReferenceKind::circle;
         p.reference.angular_speed = 20.0F;
       },
       "reference-angular-speed: 20 is outside the valid range |w| * dt < 1"},
      {"error weight", [](FormationParams& p) { p.error_weight = -1.0F; },
       "error-weight: -1 is outside the valid range [0, 1e+06]"},
      {"collision weight", [](FormationParams& p) { p.collision_weight = -0.5F; },
       "collision-weight: -0.5 is outside the valid range [0, 1e+06]"},
      {"control weight", [](FormationParams& p) { p.control_weight = -0.01F; },
       "control-weight: -0.01 is outside the valid range [0, 1e+06]"},
      {"precision weight", [](FormationParams& p) { p.precision_weight = -1.0F; },
       "precision-weight: -1 is outside the valid range [0, 1e+06]"},
      {"precision radius", [](FormationParams& p) { p.precision_radius = 0.0F; },
       "precision-radius: 0 is outside the valid range (0, 1e+06]"},
      {"r_safe", [](FormationParams& p) { p.r_safe = 0.0F; },
       "r-safe: 0 is outside the valid range (0, 100]"},
      {"r_col > r_safe", [](FormationParams& p) { p.r_col = 0.7F; },
       "r-col: 0.7 is outside the valid range (0, r-safe = 0.6]"},
      {"horizon", [](FormationParams& p) { p.horizon = 0; },
       "horizon: 0 is outside the valid range [1, 1000000]"},
      {"box", [](FormationParams& p) { p.initial_half_width = 0.0F; },
       "initial-half-width: 0 is outside the valid range (0, 10000]"},
      {"box too small", [](FormationParams& p) { p.initial_half_width = 0.1F; },
       "initial-half-width: 0.1 is outside the valid range [0.3, 10000] for robots = 4 and "
       "initial-min-distance = 0.6"},
      {"initial_min_distance", [](FormationParams& p) { p.initial_min_distance = -1.0F; },
       "initial-min-distance: -1 is outside the valid range (0, 10000]"},
      {"attempts", [](FormationParams& p) { p.max_initial_attempts = 0; },
       "max-initial-attempts: 0 is outside the valid range [1, 100000]"},
      {"attempts for N = 64",
       [](FormationParams& p) {
         p.num_robots = 64;
         p.offsets = circle_offsets(64, 10.0F);
         p.graph = GraphKind::line;
         p.max_initial_attempts = 30000;
       },
       "max-initial-attempts: 30000 is outside the valid range [1, 21845] for robots = 64"},
      {"sensing", [](FormationParams& p) { p.sensing_radius = -1.0F; },
       "sensing-radius: -1 is outside the valid range [0, 1e+06]"},
      {"threshold", [](FormationParams& p) { p.formation_threshold = 0.0F; },
       "formation-threshold: 0 is outside the valid range (0, 100]"},
      {"gate v", [](FormationParams& p) { p.deploy.gate_v_max = 3.0F; },
       "gate-v-max: 3 is outside the valid range (0, 2.2]"},
      {"gate omega", [](FormationParams& p) { p.deploy.gate_omega_max = 0.0F; },
       "gate-omega-max: 0 is outside the valid range (0, 8.7]"},
      {"gate accel", [](FormationParams& p) { p.deploy.gate_accel_max = 11.0F; },
       "gate-accel-max: 11 is outside the valid range (0, 10]"},
      {"gate alpha", [](FormationParams& p) { p.deploy.gate_alpha_max = -1.0F; },
       "gate-alpha-max: -1 is outside the valid range (0, 20]"},
      {"delay", [](FormationParams& p) { p.deploy.observation_delay_steps = 11; },
       "observation-delay-steps: 11 is outside the valid range [0, 10]"},
      {"noise xy", [](FormationParams& p) { p.deploy.pose_noise_xy = -0.1F; },
       "pose-noise-xy: -0.1 is outside the valid range [0, 1]"},
      {"noise theta", [](FormationParams& p) { p.deploy.pose_noise_theta = 1.5F; },
       "pose-noise-theta: 1.5 is outside the valid range [0, 1]"},
      {"scale 0", [](FormationParams& p) { p.deploy.actuation_scale_min = 0.0F; },
       "actuation-scale-min: 0 is outside the valid range (0, 2]"},
      {"scale min > max", [](FormationParams& p) { p.deploy.actuation_scale_min = 1.2F; },
       "actuation-scale-min: 1.2 is outside the valid range (0, actuation-scale-max = 1]"},
      {"scaled turn",
       [](FormationParams& p) {
         p.omega_max = 8.0F;
         p.deploy.actuation_scale_max = 1.5F;
       },
       "actuation-scale-max: dt * omega-max * actuation-scale-max = 1.2 is outside the valid range "
       "(0, 1] (at most 1 rad of turn per step)"},
      {"latency", [](FormationParams& p) { p.deploy.actuation_latency_max_steps = 11; },
       "actuation-latency-max-steps: 11 is outside the valid range [0, 10]"},
      {"latency min > max", [](FormationParams& p) { p.deploy.actuation_latency_min_steps = 2; },
       "actuation-latency-min-steps: 2 is outside the valid range [0, "
       "actuation-latency-max-steps = 0]"},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(message_of(with(c.change)), c.message) << c.name;
  }
}

TEST(FormationParams, BatchConstructionValidates) {
  FormationParams disconnected;
  disconnected.graph = GraphKind::custom;
  disconnected.edges = {{0, 1}, {2, 3}};
  EXPECT_THROW(FormationBatch(disconnected, 4, 1), std::invalid_argument);
  try {
    FormationBatch batch(FormationParams{}, 0, 1);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "num_formations: 0 is outside the valid range 1..16777216");
  }
  try {
    FormationBatch batch(FormationParams{}, 8, 1, rng::Stream::initial_state, 0);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "block_size: 0 is outside the valid range 1..65536");
  }
  FormationBatch batch(FormationParams{}, 8, 1);
  std::vector<float> too_few(10);
  const par::Executor executor;
  try {
    batch.step(executor, too_few);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "actions: 10 floats, expected num_robots * 2 * num_formations = 64");
  }
}

using testing::message_of_call;

TEST(FormationParams, KindNames) {
  for (const auto& [name, kind] : graph_kind_names) EXPECT_EQ(to_string(kind), name);
  for (const auto& [name, kind] : reference_kind_names) EXPECT_EQ(to_string(kind), name);
  EXPECT_EQ(to_string(static_cast<GraphKind>(99)), "?");
}

TEST(FormationParams, ControllerValidationMessages) {
  AnalyticControllerParams c;
  EXPECT_NO_THROW(validate(c));
  c.gain = 0.0F;
  EXPECT_EQ(message_of_call([&] { validate(c); }),
            "controller.gain: 0 is outside the valid range (0, inf)");
  c = {};
  c.avoidance = true;
  c.avoidance_radius = -1.0F;
  EXPECT_EQ(message_of_call([&] { validate(c); }),
            "controller.avoidance_radius: -1 is outside the valid range (0, inf)");
  c = {};
  c.avoidance = true;
  c.avoidance_gain = NAN;
  EXPECT_EQ(message_of_call([&] { validate(c); }),
            "controller.avoidance_gain: nan is outside the valid range (0, inf)");
}

TEST(FormationParams, ReferenceTrajectories) {
  ReferenceParams line;
  line.kind = ReferenceKind::line;
  line.x0 = 1.0F;
  line.vx = 0.5F;
  line.vy = -0.25F;
  const ReferencePoint at2 = reference_at(line, 2.0);
  EXPECT_FLOAT_EQ(at2.x, 2.0F);
  EXPECT_FLOAT_EQ(at2.y, -0.5F);
  EXPECT_EQ(at2.vx, 0.5F);
  ReferenceParams circle;
  circle.kind = ReferenceKind::circle;
  circle.radius = 2.0F;
  circle.angular_speed = 0.5F;
  const ReferencePoint c = reference_at(circle, M_PI);  // a quarter turn
  EXPECT_NEAR(c.x, 0.0F, 1e-6F);
  EXPECT_NEAR(c.y, 2.0F, 1e-6F);
  EXPECT_NEAR(c.theta, M_PI / 2, 1e-6);
  EXPECT_NEAR(c.vx, -1.0F, 1e-6F);  // speed R w = 1, tangent to the circle
  EXPECT_NEAR(c.vy, 0.0F, 1e-6F);
  EXPECT_EQ(c.omega, 0.5F);
}

}  // namespace
}  // namespace formation::envs
