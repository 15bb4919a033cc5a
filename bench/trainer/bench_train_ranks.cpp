// BM_TrainIterationRanks: one iteration of the main job's loop (the default config: B = 64
// formations, U = 2 updates of batch 256 in blocks of 128), with each update's gradient blocks
// spread over the MPI ranks this binary was started with (formation train under mpirun), on 1 or
// 2 threads per rank. Compare, on the same cores:
//
//   build/release/bench/trainer/bench_trainer_ranks --benchmark_format=json          # 1 process
//   mpirun -np 2 build/release/bench/trainer/bench_trainer_ranks --benchmark_format=json
//
// The iteration count is fixed (every rank must run the same number of collective updates), and
// only rank 0 reports. items = formation-steps; "ranks" names the group size.
#include <benchmark/benchmark.h>

#include <string_view>
#include <vector>

#include "formation/trainer/config.h"
#include "formation/trainer/mpi_ranks.h"
#include "formation/trainer/trainer_state.h"

namespace {

const formation::trainer::MpiRanks* g_ranks = nullptr;

void BM_TrainIterationRanks(benchmark::State& bench) {
  formation::trainer::TrainConfig config;  // the main job's defaults
  config.run.threads = static_cast<int>(bench.range(0));
  config.run.warmup_iterations = 0;
  formation::trainer::TrainerState state(config);
  const formation::par::RankGroup* ranks = g_ranks->size() > 1 ? g_ranks : nullptr;
  // Warm: the replay holds a minibatch, every workspace is sized.
  for (int i = 0; i < 8; ++i) formation::trainer::train_iteration(state, ranks);
  for (auto _ : bench) formation::trainer::train_iteration(state, ranks);
  bench.SetItemsProcessed(bench.iterations() * config.run.formations);
  bench.counters["ranks"] = g_ranks->size();
  bench.counters["B"] = config.run.formations;
}
BENCHMARK(BM_TrainIterationRanks)
    ->Arg(1)
    ->Arg(2)
    ->ArgName("threads")
    ->Iterations(400)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Rank r > 0 runs every benchmark with rank 0 (the collectives need it) and reports nothing.
class SilentReporter : public benchmark::BenchmarkReporter {
 public:
  bool ReportContext(const Context& /*context*/) override { return true; }
  void ReportRuns(const std::vector<Run>& /*runs*/) override {}
};

}  // namespace

int main(int argc, char** argv) {
  const formation::trainer::MpiRanks ranks;  // joins MPI under mpirun
  g_ranks = &ranks;
  // Only rank 0 may write --benchmark_out: the others drop the flag.
  std::vector<char*> args(argv, argv + argc);
  if (ranks.rank() != 0) {
    std::erase_if(args,
                  [](const char* a) { return std::string_view(a).starts_with("--benchmark_out"); });
  }
  int count = static_cast<int>(args.size());
  args.push_back(nullptr);
  benchmark::Initialize(&count, args.data());
  if (ranks.rank() == 0) {
    benchmark::RunSpecifiedBenchmarks();
  } else {
    SilentReporter silent;
    benchmark::RunSpecifiedBenchmarks(&silent);
  }
  benchmark::Shutdown();
  return 0;
}
