// BM_EnvStepRoofline: the memory system's ceiling for BM_EnvStep. It moves exactly the bytes
// one batched step moves per formation (the same structure-of-arrays rows of B floats, the same
// blocks of 256 formations through par::Executor) and does no arithmetic worth the name, so
// its items_per_second (formations per second) is the most any step with this data layout can
// reach on this machine, and bytes_per_second is the bandwidth it gets.
//
// Bytes per formation-step of FormationBatch::step for N = 4 (observation 12 floats per agent),
// counted from step_kernel_body.h, as the program reads and writes them:
//   read only     actions 8 floats, the old heading cos/sin (observation fields 2
//                 and 3 of s, their only home) 8 floats                          64 B
//   read + write  x, y, theta, estimate x/y/theta, episode_return: 7 per robot =
//                 28 floats; episode_step, min distance, time to formation
//                 (3 x 4 B) + collided (1 B) per formation                      125 B each way
//   write only    observations (48 floats: the applied action and the new
//                 cos/sin included), rewards (4 floats); formation error,
//                 collision pairs (2 x 4 B), episode_end (1 B)                  217 B
//   total         189 B read + 342 B written = 531 B
// (a write-allocating cache also reads the 217 write-only bytes before writing them; the
// roofline pays that the same way the step does.) The model below uses whole floats:
// 16 read-only + 31 read-write + 54 write-only = 188 B read + 340 B written = 528 B.
// (Why the state keeps no copies of cos/sin, the applied action and (v, omega): docs/envs.md,
// "One home for derived data".)
//
// nt:1 writes the write-only rows with non-temporal (streaming) stores instead, which skip the
// write-allocate read: it measures what that read costs, not a ceiling the step could use. The
// step keeps ordinary stores on purpose: its outputs are read right after it (the policy reads
// the observations, the trainer the rewards), and streaming stores would send them to DRAM
// just before that read.
//
//   build/release/bench/envs/bench_envs --benchmark_filter=Roofline
#include <benchmark/benchmark.h>

#include <immintrin.h>

#include <algorithm>
#include <vector>

#include "formation/core/page_spread_allocator.h"
#include "formation/par/parallel.h"

namespace formation::envs {
namespace {

constexpr int kReadOnlyRows = 16;
constexpr int kReadWriteRows = 31;
constexpr int kWriteOnlyRows = 54;
constexpr int kBytesPerFormation = 4 * (kReadOnlyRows + 2 * kReadWriteRows + kWriteOnlyRows);
constexpr std::int64_t kBlock = 256;

// dst[0, len) = src[0, len) with streaming stores; dst is 32-byte aligned (rows of a
// SpreadVector start at a multiple of 64 B and blocks at multiples of 256 floats).
__attribute__((target("avx"))) void stream_copy(float* __restrict dst, const float* __restrict src,
                                                std::int64_t len) {
  std::int64_t k = 0;
  for (; k + 8 <= len; k += 8) _mm256_stream_ps(dst + k, _mm256_loadu_ps(src + k));
  for (; k < len; ++k) dst[k] = src[k];
}

void BM_EnvStepRoofline(benchmark::State& state) {
  const std::int64_t b = state.range(0);
  const int threads = static_cast<int>(state.range(1));
  const bool streaming = state.range(2) != 0;
  if (streaming && !__builtin_cpu_supports("avx")) {
    state.SkipWithError("nt:1 needs AVX, which this CPU does not have");
    return;
  }
  SpreadVector<float> read_only(static_cast<std::size_t>(kReadOnlyRows * b), 1.0F);
  SpreadVector<float> read_write(static_cast<std::size_t>(kReadWriteRows * b), 0.0F);
  SpreadVector<float> write_only(static_cast<std::size_t>(kWriteOnlyRows * b), 0.0F);
  const par::Executor executor({threads, par::Backend::tbb});
  const std::int64_t blocks = par::num_blocks_for(b, kBlock);
  const auto pass = [&] {
    executor.for_each_block(blocks, [&](std::int64_t block) {
      const std::int64_t k0 = block * kBlock;
      const std::int64_t len = std::min(kBlock, b - k0);
      const float* __restrict in = read_only.data() + k0;
      float* __restrict rw = read_write.data() + k0;
      float* __restrict out = write_only.data() + k0;
      for (int r = 0; r < kReadWriteRows; ++r) {
        float* __restrict row = rw + r * b;
        const float* __restrict src = in + (r % kReadOnlyRows) * b;
#pragma GCC ivdep
        for (std::int64_t k = 0; k < len; ++k) row[k] += src[k];
      }
      for (int r = 0; r < kWriteOnlyRows; ++r) {
        float* __restrict row = out + r * b;
        const float* __restrict src = rw + (r % kReadWriteRows) * b;
        if (streaming) {
          stream_copy(row, src, len);
          continue;
        }
#pragma GCC ivdep
        for (std::int64_t k = 0; k < len; ++k) row[k] = src[k];
      }
      if (streaming) _mm_sfence();
    });
  };
  for (int t = 0; t < 3; ++t) pass();
  for (auto _ : state) {
    pass();
    benchmark::ClobberMemory();
  }
  benchmark::DoNotOptimize(write_only.data());
  state.SetItemsProcessed(state.iterations() * b);
  state.SetBytesProcessed(state.iterations() * b * kBytesPerFormation);
  state.counters["bytes_per_formation"] = kBytesPerFormation;
  state.counters["threads"] = threads;
}
BENCHMARK(BM_EnvStepRoofline)
    ->ArgNames({"B", "threads", "nt"})
    ->ArgsProduct({{1024, 16384, 262144}, {1, 2}, {0, 1}})
    ->UseRealTime()
    ->MeasureProcessCPUTime();

}  // namespace
}  // namespace formation::envs
