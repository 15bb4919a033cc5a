// BM_TrainIteration: one iteration of the batch-parallel loop (act with noise on B = 4096
// formations, step them, store 4096 transitions, U updates of the default learner), on 1 and 2
// threads, on one kernel path of the env step and the networks (isa 0 = baseline, the build's
// -march; 1 = AVX2; 2 = AVX-512; the label names it, a path this CPU lacks is skipped). items =
// formation-steps; the "updates" counter is gradient updates per second.
#include <benchmark/benchmark.h>

#include <string>

#include "formation/core/kernel_isa.h"
#include "formation/trainer/config.h"
#include "formation/trainer/trainer_state.h"

namespace {

using formation::KernelIsa;

constexpr KernelIsa kIsas[] = {KernelIsa::baseline, KernelIsa::avx2, KernelIsa::avx512};

void BM_TrainIteration(benchmark::State& bench) {
  const KernelIsa isa = kIsas[bench.range(1)];
  if (!formation::kernel_isa_available(isa)) {
    bench.SkipWithError(
        (std::string(formation::to_string(isa)) + " is not available on this CPU").c_str());
    return;
  }
  bench.SetLabel(formation::to_string(isa));
  formation::trainer::TrainConfig config;  // the tuned defaults
  config.run.formations = 4096;
  config.run.threads = static_cast<int>(bench.range(0));
  config.run.kernel_isa = isa;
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
    ->ArgsProduct({{1, 2}, {0, 1, 2}})
    ->ArgNames({"threads", "isa"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
