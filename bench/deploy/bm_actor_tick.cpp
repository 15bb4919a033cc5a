// BM_ActorTick: one robot's control tick as the deploy node runs it: the pose and three peer
// broadcasts arrive, then observation, actor (12-64-64-2), hand-point conversion with the
// limits, safety gate and consensus update. BM_AgentAct: observation, actor and conversion only.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

#include "../../tests/deploy/test_actor.h"
#include "formation/core/actor_export.h"
#include "formation/deploy/agent_model.h"
#include "formation/deploy/robot_controller.h"

namespace fd = formation::deploy;
namespace fe = formation::envs;

static void BM_ActorTick(benchmark::State& state) {
  const fe::FormationParams params;
  const auto file = fd::testing::temp_path("bench_actor.bin");
  formation::save_actor_export(file, fd::testing::random_actor_export(params, 1));
  fd::ControllerOptions options;
  options.checkpoint = file.string();
  options.robot = 1;
  fd::RobotController controller(options);
  std::filesystem::remove(file);
  double now = 0.0;
  double sink = 0.0;
  for (auto _ : state) {
    now += 0.1;
    const double wobble = 1e-3 * static_cast<double>(static_cast<long long>(now * 10.0) % 7);
    controller.on_own_pose(now, {-1.0 + wobble, 2.0, 0.4});
    controller.on_peer(now, 0, {2.0, 2.0 - wobble, 1.0}, {0.1, 0.0, 0.0});
    controller.on_peer(now, 2, {2.0, -2.0, -1.0}, {0.0, 0.1, 0.0});
    controller.on_peer(now, 3, {-2.0, -2.0 + wobble, 2.0}, {0.0, 0.0, 0.1});
    const fd::TickResult r = controller.tick(now);
    sink += r.v + r.omega;
    benchmark::DoNotOptimize(sink);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ActorTick);

static void BM_AgentAct(benchmark::State& state) {
  const fe::FormationParams params;
  const formation::ActorExport actors = fd::testing::random_actor_export(params, 1);
  const fe::FormationModel model = fe::make_model(params);
  fd::AgentModel agent(actors, model, 1, {0, 2});
  for (int j = 0; j < 4; ++j)
    agent.set_pose(j, {static_cast<float>(j) - 1.5F, 0.5F * static_cast<float>(j), 0.3F});
  agent.initialize_estimate();
  for (auto _ : state) {
    const fd::AgentStep step = agent.act();
    benchmark::DoNotOptimize(step);
    agent.update_estimate();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AgentAct);
BENCHMARK_MAIN();
