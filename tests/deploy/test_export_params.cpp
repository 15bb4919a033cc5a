// The environment parameters an actor export carries survive the round trip exactly, and a bad
// value is reported with its key.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "formation/deploy/agent_model.h"
#include "test_actor.h"

namespace fd = formation::deploy;
namespace fe = formation::envs;

TEST(ExportParams, RoundTripIsExact) {
  fe::FormationParams p;
  p.num_robots = 5;
  p.offsets = fe::circle_offsets(5, 1.7F);
  p.dt = 0.05F;
  p.hand_offset = 0.45F;
  p.v_max = 0.8F;
  p.omega_max = 1.3F;
  p.graph = fe::GraphKind::custom;
  p.edges = {{0, 1}, {1, 2}, {2, 3}, {3, 4}, {4, 0}, {0, 2}};
  p.consensus_gain = 1.5F;
  p.reference_gain = 2.5F;
  p.informed = {0, 3};
  p.reference.kind = fe::ReferenceKind::circle;
  p.reference.x0 = 0.1F;
  p.reference.y0 = -0.3F;
  p.reference.theta0 = 0.7F;
  p.reference.radius = 1.9F;
  p.reference.angular_speed = 0.13F;
  p.reference.phase = 0.3F;
  p.sensing_radius = 4.0F;
  p.horizon = 321;
  formation::ActorExport a = fd::testing::random_actor_export(p, 3);
  const fe::FormationParams q = fd::formation_params_from_export(a);
  EXPECT_EQ(q.num_robots, p.num_robots);
  EXPECT_EQ(std::memcmp(&q.dt, &p.dt, sizeof(float)), 0);
  EXPECT_EQ(q.hand_offset, p.hand_offset);
  EXPECT_EQ(q.v_max, p.v_max);
  EXPECT_EQ(q.omega_max, p.omega_max);
  EXPECT_EQ(q.graph, p.graph);
  ASSERT_EQ(q.edges.size(), p.edges.size());
  for (std::size_t k = 0; k < p.edges.size(); ++k) {
    EXPECT_EQ(q.edges[k].a, p.edges[k].a);
    EXPECT_EQ(q.edges[k].b, p.edges[k].b);
  }
  ASSERT_EQ(q.offsets.size(), p.offsets.size());
  for (std::size_t k = 0; k < p.offsets.size(); ++k) {
    EXPECT_EQ(q.offsets[k].x, p.offsets[k].x);
    EXPECT_EQ(q.offsets[k].y, p.offsets[k].y);
  }
  EXPECT_EQ(q.consensus_gain, p.consensus_gain);
  EXPECT_EQ(q.reference_gain, p.reference_gain);
  EXPECT_EQ(q.informed, p.informed);
  EXPECT_EQ(q.reference.kind, p.reference.kind);
  EXPECT_EQ(q.reference.x0, p.reference.x0);
  EXPECT_EQ(q.reference.y0, p.reference.y0);
  EXPECT_EQ(q.reference.theta0, p.reference.theta0);
  EXPECT_EQ(q.reference.radius, p.reference.radius);
  EXPECT_EQ(q.reference.angular_speed, p.reference.angular_speed);
  EXPECT_EQ(q.reference.phase, p.reference.phase);
  EXPECT_EQ(q.sensing_radius, p.sensing_radius);
  EXPECT_EQ(q.horizon, p.horizon);
}

TEST(ExportParams, BadValuesNameTheKey) {
  const auto error = [](const char* key, const char* value) {
    formation::ActorExport a = fd::testing::random_actor_export(fe::FormationParams{}, 1);
    a.env_params[key] = value;
    try {
      fd::formation_params_from_export(a);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("dt", "fast").find("dt = 'fast'"), std::string::npos);
  EXPECT_NE(error("graph", "tree").find("graph = 'tree'"), std::string::npos);
  EXPECT_NE(error("offsets", "[1, 2, 3]").find("offsets"), std::string::npos);
  EXPECT_NE(error("reference", "spiral").find("reference = 'spiral'"), std::string::npos);
  EXPECT_NE(error("dt", "-0.1").find("(0, 10]"), std::string::npos);
  EXPECT_NE(error("robots", "4x").find("robots"), std::string::npos);
  EXPECT_NE(error("r_safe", "1").find("unknown environment key 'r_safe'"), std::string::npos);
  EXPECT_TRUE(error("dt", "0.1").empty());
}

TEST(ExportParams, MissingKeyIsNamed) {
  formation::ActorExport a = fd::testing::random_actor_export(fe::FormationParams{}, 1);
  a.env_params.erase("hand-offset");
  try {
    fd::formation_params_from_export(a);
    FAIL() << "an export without hand-offset loaded";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("hand-offset: missing"), std::string::npos) << e.what();
  }
}

// Exports written before the deploy effects existed have none of their keys: they were trained
// with every effect off, which is what the missing keys read as. Any other key stays required.
TEST(ExportParams, DeployEffectKeysMayBeMissingAndReadAsOff) {
  fe::FormationParams gated;
  gated.deploy.gate = true;
  gated.deploy.gate_v_max = 0.5F;
  gated.deploy.observation_delay_steps = 2;
  formation::ActorExport a = fd::testing::random_actor_export(gated, 1);
  EXPECT_EQ(a.env_params.at("gate"), "true");
  EXPECT_EQ(a.env_params.at("gate-v-max"), "0.5");
  const fe::FormationParams back = fd::formation_params_from_export(a);
  EXPECT_TRUE(back.deploy.gate);
  EXPECT_EQ(back.deploy.gate_v_max, 0.5F);
  EXPECT_EQ(back.deploy.observation_delay_steps, 2);
  for (const char* key :
       {"gate", "gate-v-max", "gate-omega-max", "gate-accel-max", "gate-alpha-max",
        "observation-delay-steps", "pose-noise-xy", "pose-noise-theta", "actuation-scale-min",
        "actuation-scale-max", "actuation-latency-min-steps", "actuation-latency-max-steps"}) {
    ASSERT_EQ(a.env_params.erase(key), 1U) << key;
  }
  const fe::FormationParams old = fd::formation_params_from_export(a);
  EXPECT_FALSE(old.deploy.gate);
  EXPECT_EQ(old.deploy.gate_v_max, 0.7F);
  EXPECT_EQ(old.deploy.observation_delay_steps, 0);
  EXPECT_EQ(old.deploy.actuation_scale_max, 1.0F);
}

// The optional observation fields came later too: an export without their keys has the
// 12-field layout.
TEST(ExportParams, OptionalObservationKeysMayBeMissingAndReadAsOff) {
  fe::FormationParams near;
  near.near_error_gain = 10.0F;
  formation::ActorExport a = fd::testing::random_actor_export(near, 2);
  EXPECT_EQ(a.env_params.at("near-error-gain"), "10.0");
  EXPECT_EQ(fd::formation_params_from_export(a).near_error_gain, 10.0F);
  ASSERT_EQ(a.env_params.erase("near-error-gain"), 1U);
  EXPECT_EQ(fd::formation_params_from_export(a).near_error_gain, 0.0F);
  a.env_params["peer-headings"] = "true";
  EXPECT_TRUE(fd::formation_params_from_export(a).peer_headings);
  ASSERT_EQ(a.env_params.erase("peer-headings"), 1U);
  EXPECT_FALSE(fd::formation_params_from_export(a).peer_headings);
}
