// The same formation driven two ways: by the batched environment (FormationBatch, the actor run
// on its observations) and by four deploy controllers, one per robot, each seeing only its own
// pose, its peers' broadcasts (poses and estimates) and its own consensus state. Every
// observation, action, (v, ω), next pose and next estimate must be bitwise equal: both sides
// call the same robot_model.h functions in the same order, in one build.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <vector>

#include "formation/deploy/agent_model.h"
#include "formation/deploy/robot_controller.h"
#include "formation/envs/formation_batch.h"
#include "test_actor.h"

namespace fd = formation::deploy;
namespace fe = formation::envs;

namespace {

void expect_bitwise(float a, float b, const char* what, int step, int robot) {
  EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0)
      << what << " differs at step " << step << ", robot " << robot << ": " << a << " vs " << b;
}

struct Fixture {
  fe::FormationParams params;
  formation::ActorExport actors;
  std::filesystem::path file;
  Fixture(std::uint64_t seed, fe::GraphKind graph, float near_error_gain = 0.0F,
          bool peer_headings = false) {
    params.graph = graph;
    params.near_error_gain = near_error_gain;
    params.peer_headings = peer_headings;
    actors = fd::testing::random_actor_export(params, seed);
    file = fd::testing::temp_path("equivalence_" + std::to_string(seed) + ".bin");
    formation::save_actor_export(file, actors);
  }
  ~Fixture() { std::filesystem::remove(file); }
};

// Runs `steps` steps of one formation of `batch_size` (formation `k` is compared).
void run_equivalence(std::uint64_t seed, fe::GraphKind graph, int batch_size, int k, int steps,
                     float near_error_gain = 0.0F, bool peer_headings = false) {
  Fixture f(seed, graph, near_error_gain, peer_headings);
  const int n = f.params.num_robots;
  const int dim = fe::observation_dim(f.params);
  formation::par::Executor executor;
  fe::FormationBatch batch(f.params, batch_size, seed);
  batch.set_record_twist(true);  // (v, omega) are compared too
  const std::int64_t b = batch_size;

  // The batch side's policies.
  std::vector<formation::ActorPolicy> policies;
  for (int i = 0; i < n; ++i) policies.emplace_back(f.actors, i);

  // The deploy side: one RobotController per robot. Its gate is irrelevant here (the env has
  // none): the model's (v, ω) before the gate is compared.
  std::vector<fd::RobotController> controllers;
  for (int i = 0; i < n; ++i) {
    fd::ControllerOptions o;
    o.checkpoint = f.file.string();
    o.robot = i;
    o.expected_robots = n;
    controllers.emplace_back(o);
  }

  const fe::FormationState& s = batch.state();
  const auto at = [&](int i) { return static_cast<std::size_t>(i * b + k); };
  std::vector<float> actions(static_cast<std::size_t>(batch.action_size()), 0.0F);
  std::vector<float> obs(static_cast<std::size_t>(dim));
  double now = 0.0;
  for (int step = 0; step < steps; ++step) {
    now += 0.1;
    // Every robot's odometry and broadcast (the broadcast carries the estimate the robot holds).
    for (int i = 0; i < n; ++i) {
      controllers[static_cast<std::size_t>(i)].on_own_pose(
          now, {s.robot_x[at(i)], s.robot_y[at(i)], s.robot_theta[at(i)]});
    }
    std::vector<fd::ReferenceEstimate> held;
    for (int i = 0; i < n; ++i) held.push_back(controllers[static_cast<std::size_t>(i)].estimate());
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        if (j == i) continue;
        controllers[static_cast<std::size_t>(i)].on_peer(
            now, j, {s.robot_x[at(j)], s.robot_y[at(j)], s.robot_theta[at(j)]},
            held[static_cast<std::size_t>(j)]);
      }
    }
    // The deploy estimates before the step are the env's.
    for (int i = 0; i < n; ++i) {
      expect_bitwise(static_cast<float>(held[static_cast<std::size_t>(i)].x), s.estimate_x[at(i)],
                     "estimate x", step, i);
      expect_bitwise(static_cast<float>(held[static_cast<std::size_t>(i)].theta),
                     s.estimate_theta[at(i)], "estimate theta", step, i);
    }
    // The batch side: the actor on the env's observation.
    const std::span<const float> all_obs = batch.observations();
    for (int i = 0; i < n; ++i) {
      for (int feat = 0; feat < dim; ++feat) {
        obs[static_cast<std::size_t>(feat)] =
            all_obs[static_cast<std::size_t>((i * dim + feat) * b + k)];
      }
      float a[2];
      policies[static_cast<std::size_t>(i)].act(obs, a);
      actions[static_cast<std::size_t>((i * 2 + 0) * b + k)] = a[0];
      actions[static_cast<std::size_t>((i * 2 + 1) * b + k)] = a[1];
    }
    // The deploy side.
    std::vector<fd::TickResult> ticks;
    for (int i = 0; i < n; ++i) ticks.push_back(controllers[static_cast<std::size_t>(i)].tick(now));
    batch.step(executor, actions);
    ASSERT_EQ(batch.episode_end()[static_cast<std::size_t>(k)], 0) << "keep within one episode";
    for (int i = 0; i < n; ++i) {
      const fd::TickResult& r = ticks[static_cast<std::size_t>(i)];
      ASSERT_EQ(r.state, fd::GateState::running) << "step " << step << " robot " << i;
      const fe::Vec2 applied = batch.robot(i, k).last_action;
      expect_bitwise(static_cast<float>(r.action_x), applied.x, "a_x", step, i);
      expect_bitwise(static_cast<float>(r.action_y), applied.y, "a_y", step, i);
      expect_bitwise(static_cast<float>(r.v_model), s.last_v[at(i)], "v", step, i);
      expect_bitwise(static_cast<float>(r.omega_model), s.last_omega[at(i)], "omega", step, i);
      // The robot's own next pose by the model: what the env integrated.
      const fd::Pose2D p = controllers[static_cast<std::size_t>(i)].own_pose();
      const fe::Pose moved = fe::integrate_unicycle(
          {static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.theta)},
          {static_cast<float>(r.v_model), static_cast<float>(r.omega_model)}, f.params.dt);
      expect_bitwise(moved.x, s.robot_x[at(i)], "next x", step, i);
      expect_bitwise(moved.theta, s.robot_theta[at(i)], "next theta", step, i);
      // And the consensus update.
      const fd::ReferenceEstimate e = controllers[static_cast<std::size_t>(i)].estimate();
      expect_bitwise(static_cast<float>(e.x), s.estimate_x[at(i)], "next estimate x", step, i);
      expect_bitwise(static_cast<float>(e.y), s.estimate_y[at(i)], "next estimate y", step, i);
      expect_bitwise(static_cast<float>(e.theta), s.estimate_theta[at(i)], "next estimate theta",
                     step, i);
    }
    if (::testing::Test::HasFailure()) return;
  }
}

}  // namespace

TEST(DeployEquivalence, FourControllersMatchTheBatchOnTheRing) {
  run_equivalence(11, fe::GraphKind::ring, 1, 0, 90);
}

TEST(DeployEquivalence, MatchesFormationOfALargerBatchOnTheCompleteGraph) {
  run_equivalence(12, fe::GraphKind::complete, 37, 29, 90);
}

TEST(DeployEquivalence, MatchesFormationWithTheNearErrorFields) {
  run_equivalence(14, fe::GraphKind::ring, 21, 5, 90, 10.0F);
}

TEST(DeployEquivalence, MatchesFormationWithThePeerHeadings) {
  run_equivalence(15, fe::GraphKind::ring, 21, 7, 90, 0.0F, true);
}

TEST(DeployEquivalence, AgentModelObservationIsTheBatchObservation) {
  Fixture f(13, fe::GraphKind::line, 2.0F, true);  // with both optional field groups
  const fe::FormationModel model = fe::make_model(f.params);
  formation::par::Executor executor;
  fe::FormationBatch batch(f.params, 1, 13);
  const int n = f.params.num_robots, dim = fe::observation_dim(f.params);
  ASSERT_EQ(dim, 2 * n + 6 + 2 * (n - 1));
  const fe::FormationState& s = batch.state();
  for (int i = 0; i < n; ++i) {
    fd::AgentModel agent(f.actors, model, i, {});
    for (int j = 0; j < n; ++j) {
      agent.set_pose(
          j, {s.robot_x[static_cast<std::size_t>(j)], s.robot_y[static_cast<std::size_t>(j)],
              s.robot_theta[static_cast<std::size_t>(j)]});
    }
    agent.initialize_estimate();
    agent.act();
    for (int feat = 0; feat < dim; ++feat) {
      expect_bitwise(agent.observation()[static_cast<std::size_t>(feat)],
                     batch.observations()[static_cast<std::size_t>(i * dim + feat)], "observation",
                     0, i);
    }
  }
}
