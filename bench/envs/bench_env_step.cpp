// BM_EnvStep: formation-steps per second of FormationBatch::step (limits, integration,
// consensus, observations, rewards, auto-reset all included), B formations x threads x backend
// (tbb:0 = OpenMP, tbb:1 = TBB) x compiled step (isa:0 = baseline, the build's -march; 1 = AVX2;
// 2 = AVX-512; the label names it, a path this CPU lacks is skipped). The CPU column is the whole
// process (MeasureProcessCPUTime).
// Actions are precomputed outside the timing (a fixed random set, reused every step).
// BM_EnvStepReference: the scalar reference step, one formation at a time, one thread.
//
//   build/release/bench/envs/bench_envs --benchmark_format=json
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "formation/core/rng.h"
#include "formation/envs/formation_batch.h"
#include "formation/envs/reference_step.h"

namespace formation::envs {
namespace {

std::vector<float> random_actions(std::int64_t size) {
  std::vector<float> act(static_cast<std::size_t>(size));
  rng::Lane lane(1, rng::Stream::test, 0);
  for (float& a : act) a = lane.next_uniform(-1.2F, 1.2F);
  return act;
}

constexpr KernelIsa kIsas[] = {KernelIsa::baseline, KernelIsa::avx2, KernelIsa::avx512};

void BM_EnvStep(benchmark::State& state) {
  const int b = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const par::Backend backend = state.range(2) == 0 ? par::Backend::openmp : par::Backend::tbb;
  const KernelIsa isa = kIsas[state.range(3)];
  if (!kernel_isa_available(isa)) {
    state.SkipWithError((std::string(to_string(isa)) + " is not available on this CPU").c_str());
    return;
  }
  FormationBatch batch(FormationParams{}, b, 1, rng::Stream::initial_state, 256, isa);
  state.SetLabel(to_string(batch.kernel_isa()));
  const par::Executor executor({threads, backend});
  const std::vector<float> actions = random_actions(batch.action_size());
  for (int t = 0; t < 5; ++t) batch.step(executor, actions);  // warm-up
  for (auto _ : state) {
    batch.step(executor, actions);
    benchmark::DoNotOptimize(batch.rewards().data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * b);
  state.counters["formations"] = b;
  state.counters["threads"] = threads;
}
BENCHMARK(BM_EnvStep)
    ->ArgNames({"B", "threads", "tbb", "isa"})
    ->ArgsProduct({{1, 64, 1024, 16384, 262144}, {1, 2}, {0, 1}, {0, 1, 2}})
    ->UseRealTime()
    ->MeasureProcessCPUTime();

void BM_EnvStepReference(benchmark::State& state) {
  const int b = static_cast<int>(state.range(0));
  const FormationModel model = make_model(FormationParams{});
  std::vector<ReferenceFormation> formations(static_cast<std::size_t>(b));
  for (int k = 0; k < b; ++k) {
    reference_initial_state(model, 1, rng::Stream::initial_state, static_cast<std::uint32_t>(k), 0,
                            formations[static_cast<std::size_t>(k)]);
  }
  const std::vector<float> actions = random_actions(8);
  for (auto _ : state) {
    for (ReferenceFormation& f : formations) {
      ReferenceStepResult r = reference_step(model, f, actions.data());
      if (r.episode_end) f.episode_step = 0;  // keep inside the horizon; the pose keeps going
      benchmark::DoNotOptimize(r.rewards.data());
    }
  }
  state.SetItemsProcessed(state.iterations() * b);
}
BENCHMARK(BM_EnvStepReference)->ArgName("B")->Arg(1024)->UseRealTime()->MeasureProcessCPUTime();

}  // namespace
}  // namespace formation::envs

BENCHMARK_MAIN();
