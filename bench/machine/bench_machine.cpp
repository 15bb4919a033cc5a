// The machine's own ceilings, so that every other figure can be read against them:
//
// BM_VectorFmaPeak: 256-bit fused multiply-adds per second on 1 and 2 threads (10 independent
// chains per thread, enough to cover the FMA latency on every x86 we know, so the rate is the
// FMA pipes' throughput). `flops` counts 16 per FMA (8 lanes x 2). Two threads at twice one
// thread's rate mean two real cores; a rate that halves between runs means a neighbour of the
// VM is sharing the core at that moment (why docs/benchmarks.md quotes minima of alternating
// runs).
//
// BM_DependentAddClock: a chain of dependent 64-bit integer adds, one cycle each on every x86,
// so `items_per_second` is the core clock in Hz while it runs (the basis of the cycle counts in
// docs/envs.md).
//
// The FMA kernel is compiled for AVX2+FMA by a function attribute and runs only where the CPU
// has both (the rest of the build stays at its -march).
//
//   build/release/bench/machine/bench_machine --benchmark_format=json
#include <benchmark/benchmark.h>

#include <cstdint>
#include <immintrin.h>
#include <vector>

#include "formation/par/parallel.h"

namespace formation {
namespace {

constexpr int kChains = 10;

[[gnu::target("avx2,fma")]] [[gnu::noinline]] float fma_chains(std::int64_t iterations,
                                                               float seed) {
  __m256 acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = _mm256_set1_ps(seed + 1e-3F * static_cast<float>(c));
  const __m256 scale = _mm256_set1_ps(0.9999999F);
  const __m256 shift = _mm256_set1_ps(1e-7F);
  for (std::int64_t n = 0; n < iterations; ++n) {
    for (int c = 0; c < kChains; ++c) acc[c] = _mm256_fmadd_ps(acc[c], scale, shift);
  }
  __m256 sum = acc[0];
  for (int c = 1; c < kChains; ++c) sum = _mm256_add_ps(sum, acc[c]);
  alignas(32) float lanes[8];
  _mm256_store_ps(lanes, sum);
  return lanes[0];
}

void BM_VectorFmaPeak(benchmark::State& state) {
  if (!__builtin_cpu_supports("avx2") || !__builtin_cpu_supports("fma")) {
    state.SkipWithError("this CPU has no AVX2+FMA");
    return;
  }
  const int threads = static_cast<int>(state.range(0));
  const par::Executor executor({threads, par::Backend::openmp});
  constexpr std::int64_t kIterations = 1 << 22;  // ~40 M FMAs per thread: milliseconds per run
  std::vector<float> sink(static_cast<std::size_t>(threads));
  for (auto _ : state) {
    executor.for_each_block(threads, [&](std::int64_t block) {
      sink[static_cast<std::size_t>(block)] =
          fma_chains(kIterations, 1.0F + static_cast<float>(block));
    });
    benchmark::DoNotOptimize(sink.data());
  }
  const double fmas = static_cast<double>(state.iterations()) * threads * kIterations * kChains;
  state.SetItemsProcessed(static_cast<std::int64_t>(fmas));
  state.counters["flops"] = benchmark::Counter(fmas * 16.0, benchmark::Counter::kIsRate);
  state.counters["threads"] = threads;
}
BENCHMARK(BM_VectorFmaPeak)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime();

void BM_DependentAddClock(benchmark::State& state) {
  constexpr std::int64_t kAdds = 1 << 24;
  std::uint64_t x = 1;
  for (auto _ : state) {
    for (std::int64_t n = 0; n < kAdds; n += 16) {
      // 16 dependent adds per loop trip: the loop's own counter and branch run beside them.
      asm volatile(
          "add $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\t"
          "add $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\t"
          "add $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\t"
          "add $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\tadd $1, %0"
          : "+r"(x));
    }
  }
  benchmark::DoNotOptimize(x);
  state.SetItemsProcessed(state.iterations() * kAdds);
}
BENCHMARK(BM_DependentAddClock)->UseRealTime();

}  // namespace
}  // namespace formation

BENCHMARK_MAIN();
