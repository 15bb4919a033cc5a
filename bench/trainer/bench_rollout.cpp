// BM_Rollout: acting and stepping, the rollout half of an iteration at large B: maddpg::act (the
// actors' forward with exploration noise) on B = 16384 formations of the default 4 robots, then
// FormationBatch::step with those actions, on one kernel path for both (isa 0 = baseline, the
// build's -march; 1 = AVX2; 2 = AVX-512; the label names it, a path this CPU lacks is skipped);
// tbb 0 = OpenMP, 1 = TBB. items = formation-steps; `flops` = the actors' matrix-product FLOPs
// per second (2 per multiply-add), to hold against BM_GemmReference's rate on the same path.
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "formation/core/kernel_isa.h"
#include "formation/core/rng.h"
#include "formation/envs/formation_batch.h"
#include "formation/lib/maddpg/maddpg.h"
#include "formation/lib/nn/mlp.h"
#include "formation/trainer/config.h"

namespace {

using formation::KernelIsa;
namespace maddpg = formation::maddpg;

constexpr KernelIsa kIsas[] = {KernelIsa::baseline, KernelIsa::avx2, KernelIsa::avx512};

void BM_Rollout(benchmark::State& bench) {
  const int formations = static_cast<int>(bench.range(0));
  const int threads = static_cast<int>(bench.range(1));
  const auto backend =
      bench.range(2) == 0 ? formation::par::Backend::openmp : formation::par::Backend::tbb;
  const KernelIsa isa = kIsas[bench.range(3)];
  if (!formation::kernel_isa_available(isa)) {
    bench.SkipWithError(
        (std::string(formation::to_string(isa)) + " is not available on this CPU").c_str());
    return;
  }
  bench.SetLabel(formation::to_string(isa));
  formation::trainer::TrainConfig config;  // the main job's environment and networks
  config.run.formations = formations;
  const maddpg::MaddpgConfig learner_config = formation::trainer::learner_config(config);
  maddpg::MaddpgLearner learner = maddpg::make_learner(learner_config, isa);
  formation::envs::FormationBatch batch(config.env, formations, config.run.seed,
                                        formation::rng::Stream::initial_state,
                                        config.run.env_block_size, isa);
  const formation::par::Executor executor({threads, backend});
  std::vector<float> actions(static_cast<std::size_t>(batch.action_size()));
  std::int64_t step = 0;
  const auto rollout_step = [&] {
    maddpg::act(learner, executor, batch.observations().data(), formations, step, true,
                actions.data());
    batch.step(executor, actions);
    ++step;
  };
  for (int t = 0; t < 3; ++t) rollout_step();  // warm-up
  for (auto _ : bench) {
    rollout_step();
    benchmark::DoNotOptimize(batch.rewards().data());
    benchmark::ClobberMemory();
  }
  double flops = 0.0;
  for (int i = 0; i < learner_config.num_agents; ++i) {
    flops += static_cast<double>(
        formation::nn::forward_flops(maddpg::actor_shape(learner, i), formations));
  }
  bench.SetItemsProcessed(bench.iterations() * formations);
  bench.counters["flops"] =
      benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
  bench.counters["formations"] = formations;
  bench.counters["threads"] = threads;
}
BENCHMARK(BM_Rollout)
    ->ArgNames({"B", "threads", "tbb", "isa"})
    ->ArgsProduct({{16384}, {1, 2}, {0, 1}, {0, 1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
