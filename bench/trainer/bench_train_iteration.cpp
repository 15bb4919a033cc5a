// BM_TrainIteration: one iteration of the batch-parallel loop (act with noise on B = 4096
// formations, step them, store 4096 transitions, U updates of the default learner), on 1 and 2
// threads. items = formation-steps; the "updates" counter is gradient updates per second.
#include <benchmark/benchmark.h>

#include "formation/trainer/config.h"
#include "formation/trainer/trainer_state.h"

namespace {

void BM_TrainIteration(benchmark::State& bench) {
  formation::trainer::TrainConfig config;  // the tuned defaults
  config.run.formations = 4096;
  config.run.threads = static_cast<int>(bench.range(0));
  config.run.warmup_iterations = 0;
  config.run.replay_capacity = 200000;  // the buffer's size does not change the work per iteration
  formation::trainer::TrainerState state(config);
  for (int i = 0; i < 3; ++i) formation::trainer::train_iteration(state);  // warm, buffer filled
  const std::int64_t updates_before = state.counters.updates;
  for (auto _ : bench) formation::trainer::train_iteration(state);
  bench.SetItemsProcessed(bench.iterations() * config.run.formations);
  bench.counters["updates"] = benchmark::Counter(
      static_cast<double>(state.counters.updates - updates_before), benchmark::Counter::kIsRate);
  bench.counters["B"] = config.run.formations;
  bench.counters["U"] = config.run.updates_per_iteration;
}
BENCHMARK(BM_TrainIteration)
    ->Arg(1)
    ->Arg(2)
    ->ArgName("threads")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
