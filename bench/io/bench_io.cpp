// The machine's matrix-multiply peak for the learner's layer shapes (BM_Gemm) and the actor's
// inference cost (BM_ActorForward). One thread: EIGEN_DONT_PARALLELIZE is set everywhere.
//
//   build/release/bench/io/bench_io --benchmark_format=json
#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include <vector>

#include "formation/core/checkpoint_file.h"
#include "formation/core/mlp_inference.h"
#include "formation/core/rng.h"
#include "formation/lib/replay.h"

namespace {

Eigen::MatrixXf random_matrix(Eigen::Index rows, Eigen::Index cols, std::uint32_t index) {
  formation::rng::Lane lane(1, formation::rng::Stream::test, index);
  Eigen::MatrixXf m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = lane.next_uniform(-1.0F, 1.0F);
  return m;
}

// Arg 0 selects the product of one 64x64 layer over a minibatch of `rows` (arg 1) samples:
//   0 forward          Y  = X * W        (rows x 64)(64 x 64)
//   1 weight gradient  dW = X^T * dY     (64 x rows)(rows x 64)
//   2 input gradient   dX = dY * W^T     (rows x 64)(64 x 64)^T
void BM_Gemm(benchmark::State& state) {
  const auto kind = state.range(0);
  const Eigen::Index rows = state.range(1);
  const Eigen::Index width = 64;
  const Eigen::MatrixXf x = random_matrix(rows, width, 1);
  const Eigen::MatrixXf w = random_matrix(width, width, 2);
  const Eigen::MatrixXf dy = random_matrix(rows, width, 3);
  Eigen::MatrixXf out_rows(rows, width), out_w(width, width);
  for (auto _ : state) {
    switch (kind) {
      case 0:
        out_rows.noalias() = x * w;
        benchmark::DoNotOptimize(out_rows.data());
        break;
      case 1:
        out_w.noalias() = x.transpose() * dy;
        benchmark::DoNotOptimize(out_w.data());
        break;
      default:
        out_rows.noalias() = dy * w.transpose();
        benchmark::DoNotOptimize(out_rows.data());
        break;
    }
    benchmark::ClobberMemory();
  }
  const double flops_per_product = 2.0 * static_cast<double>(rows) * width * width;
  state.counters["flops"] = benchmark::Counter(
      flops_per_product * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.SetLabel(kind == 0 ? "X*W" : kind == 1 ? "X^T*dY" : "dY*W^T");
}
BENCHMARK(BM_Gemm)
    ->ArgNames({"kind", "rows"})
    ->ArgsProduct({{0, 1, 2}, {1024, 256, 128}})
    ->Unit(benchmark::kMicrosecond);

formation::MlpShape actor_shape() {
  using formation::Activation;
  return {{12, 64, 64, 2}, {Activation::relu, Activation::relu, Activation::tanh}};
}

std::vector<float> actor_params() {
  const formation::MlpShape shape = actor_shape();
  formation::rng::Lane lane(2, formation::rng::Stream::test, 0);
  std::vector<float> p(static_cast<std::size_t>(formation::param_count(shape)));
  for (float& v : p) v = 0.2F * lane.next_normal();
  return p;
}

// Actor 12 -> 64 -> 64 -> 2 (relu, relu, tanh). Arg: batch (1 uses forward_one).
void BM_ActorForward(benchmark::State& state) {
  const auto batch = static_cast<int>(state.range(0));
  formation::MlpInference net(actor_shape(), actor_params(), batch);
  const Eigen::MatrixXf x = random_matrix(batch, 12, 4);
  std::vector<float> obs(x.data(), x.data() + 12);
  float action[2];
  for (auto _ : state) {
    if (batch == 1) {
      net.forward_one(obs, action);
      benchmark::DoNotOptimize(action);
    } else {
      const auto y = net.forward(x);
      benchmark::DoNotOptimize(y.data());
    }
    benchmark::ClobberMemory();
  }
  const double flops = 2.0 * batch * (12 * 64 + 64 * 64 + 64 * 2);
  state.counters["flops"] = benchmark::Counter(flops * static_cast<double>(state.iterations()),
                                               benchmark::Counter::kIsRate);
  state.SetItemsProcessed(state.iterations() * batch);
}
BENCHMARK(BM_ActorForward)->Arg(1)->Arg(1024)->Unit(benchmark::kMicrosecond);

// The paper's replay layout: 4 agents, 12 observations, 2 actions, 10^6 slots.
formation::replay::ReplayLayout paper_replay_layout() { return {4, 12, 2, 1'000'000}; }

// Adds `batches` batches of `batch` identical transitions (their content does not matter here).
void add_constant_transitions(formation::replay::ReplayBuffer& buf,
                              const formation::replay::ReplayLayout& layout, std::int64_t batch,
                              int batches) {
  const auto per_agent = [&](std::int64_t n) {
    return static_cast<std::size_t>(layout.num_agents * n * batch);
  };
  std::vector<float> obs(per_agent(layout.obs_dim), 0.5F), act(per_agent(layout.act_dim), 0.1F),
      rew(per_agent(1), -1.0F);
  std::vector<std::uint8_t> term(static_cast<std::size_t>(batch), 0);
  for (int i = 0; i < batches; ++i) buf.add_batch({obs, act, rew, obs, term, batch, {}});
}

// Replay: sample and gather a 1024 minibatch of the paper's 4-agent layout (10^6 slots).
// Args: threads, backend (0 OpenMP, 1 TBB).
void BM_ReplaySampleGather(benchmark::State& state) {
  using namespace formation::replay;
  const ReplayLayout layout = paper_replay_layout();
  ReplayBuffer buf(layout);
  add_constant_transitions(buf, layout, 1000, 1000);
  std::vector<std::int64_t> idx(1024);
  Minibatch mb(layout, 1024);
  const auto backend =
      state.range(1) == 0 ? formation::par::Backend::openmp : formation::par::Backend::tbb;
  formation::par::Executor ex({static_cast<int>(state.range(0)), backend});
  std::uint64_t u = 0;
  for (auto _ : state) {
    buf.sample_indices(1, u++, idx);
    buf.gather(idx, ex, mb.view());
    benchmark::DoNotOptimize(mb.obs.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ReplaySampleGather)
    ->ArgNames({"threads", "tbb"})
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({2, 1})
    ->Unit(benchmark::kMicrosecond);

// Replay checkpoint of a full paper-scale buffer (4 agents, 12 observations, 10^6 transitions,
// 436 MB), in memory: save = sections + file bytes; load = validation, checksums and parse.
void BM_ReplayCheckpoint(benchmark::State& state) {
  using namespace formation::replay;
  const ReplayLayout layout = paper_replay_layout();
  ReplayBuffer buf(layout);
  add_constant_transitions(buf, layout, 10000, 100);
  const bool load = state.range(0) == 1;
  std::vector<std::byte> bytes;
  {
    formation::CheckpointWriter w(formation::CheckpointKind::learner_state);
    buf.save(w);
    bytes = w.bytes();
  }
  ReplayBuffer restored(layout);
  for (auto _ : state) {
    if (load) {
      const formation::CheckpointReader r(bytes, "bench", formation::CheckpointKind::learner_state);
      restored.load(r);
    } else {
      formation::CheckpointWriter w(formation::CheckpointKind::learner_state);
      buf.save(w);
      const std::vector<std::byte> out = w.bytes();
      benchmark::DoNotOptimize(out.data());
    }
  }
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(bytes.size()));
  state.SetLabel(load ? "load" : "save");
}
BENCHMARK(BM_ReplayCheckpoint)->Arg(0)->Arg(1)->Iterations(3)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
