// Learner benchmarks (Google Benchmark; run with --benchmark_format=json). Arg = threads.
//   BM_GemmReference      the matrix-multiply peak on a batch-1024 64x64 layer's shape
//                         (Y = X W, 1024x64 * 64x64, Eigen), one independent product per thread
//   BM_GemmMlpLayers      the BM_Gemm: exactly the matrix products of one forward +
//                         backward of the batch-1024 critic {56, 64, 64, 1} (net 0) or actor
//                         {12, 64, 64, 2} (net 1), each in its best Eigen form, one copy per thread
//   BM_MlpForwardBackward forward + backward (weight gradients, block sums, fixed-tree reduce) of
//                         the 4-agent critic {56, 64, 64, 1} over a batch of 1024 in blocks of 128
//   BM_MaddpgUpdate/<mode> one full update (args: threads, gradient block size) of 4 agents,
//   obs_dim 12, batch 1024, 64x64 networks
// Arg tbb: 0 = OpenMP backend, 1 = TBB.
// items_per_second = products, passes or updates per second; `flops` = FLOPs of the matrix
// products (2 per multiply-add) per second.
#include <benchmark/benchmark.h>

#include <vector>

#include "formation/core/rng.h"
#include "formation/lib/maddpg/maddpg.h"
#include "formation/lib/nn/mlp.h"
#include "formation/par/parallel.h"

namespace formation {
namespace {

nn::Matrix<float> random_matrix(int rows, int cols, std::uint32_t index) {
  rng::Lane lane(1, rng::Stream::test, index);
  nn::Matrix<float> m(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) m(i, j) = lane.next_normal();
  return m;
}

void set_counters(benchmark::State& state, double flops_per_iteration) {
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  state.counters["flops"] =
      benchmark::Counter(flops_per_iteration, benchmark::Counter::kIsIterationInvariantRate);
}

par::Backend backend_arg(const benchmark::State& state, int index) {
  return state.range(index) == 0 ? par::Backend::openmp : par::Backend::tbb;
}

// Args: threads, tbb, kind. kind 0: Y = X W (1024x64 * 64x64), 1: dW = X^T dY, 2: dX = dY W^T
// (io's BM_Gemm kinds at rows 1024). With 2 threads each thread runs its own product.
void BM_GemmReference(benchmark::State& state) {
  const auto threads = static_cast<int>(state.range(0));
  const auto kind = state.range(2);
  par::Executor ex({threads, backend_arg(state, 1)});
  std::vector<nn::Matrix<float>> x, w, dy, y, dw;
  for (int t = 0; t < threads; ++t) {
    x.push_back(random_matrix(1024, 64, static_cast<std::uint32_t>(t)));
    w.push_back(random_matrix(64, 64, static_cast<std::uint32_t>(100 + t)));
    dy.push_back(random_matrix(1024, 64, static_cast<std::uint32_t>(200 + t)));
    y.push_back(nn::Matrix<float>::Zero(1024, 64));
    dw.push_back(nn::Matrix<float>::Zero(64, 64));
  }
  for (auto _ : state) {
    ex.for_each_block(threads, [&](std::int64_t t) {
      const auto k = static_cast<std::size_t>(t);
      if (kind == 0) {
        y[k].noalias() = x[k] * w[k];
      } else if (kind == 1) {
        dw[k].noalias() = x[k].transpose() * dy[k];
      } else {
        y[k].noalias() = dy[k] * w[k].transpose();
      }
    });
    benchmark::DoNotOptimize(y[0].data());
    benchmark::DoNotOptimize(dw[0].data());
    benchmark::ClobberMemory();
  }
  set_counters(state, 2.0 * 1024 * 64 * 64 * threads);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * threads);
}
BENCHMARK(BM_GemmReference)
    ->ArgsProduct({{1, 2}, {0, 1}, {0}})
    ->ArgsProduct({{1}, {0}, {1, 2}})
    ->ArgNames({"threads", "tbb", "kind"})
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

// The matrix products of one forward + backward of an MLP over a batch, each in its best Eigen
// form, as the issue defines BM_Gemm ("the layer shapes of a batch-1024 64x64 MLP"): per layer
// Y_l = X_l W_l, the weight gradient dW_l = X_l^T D_l and, for every layer but the first, the
// input gradient D_{l-1} = D_l W_l^T (backward_flops' set). One-column factors are Eigen vectors
// (matrix-vector and outer products instead of a GEMM with a dimension of 1). No bias, activation
// or other elementwise work: the products only. With 2 threads each thread runs its own copy.
struct MlpProducts {
  std::vector<nn::Matrix<float>> x;   // x[l]: rows x sizes[l], input of layer l
  std::vector<nn::Matrix<float>> w;   // in x out
  std::vector<nn::Matrix<float>> d;   // d[l]: rows x sizes[l+1], gradient of layer l's output
  std::vector<nn::Matrix<float>> dw;  // in x out
  std::vector<nn::Matrix<float>> y;   // rows x out
  std::vector<nn::Matrix<float>> dx;  // rows x in
};

MlpProducts make_products(const MlpShape& shape, int rows, std::uint32_t seed) {
  MlpProducts p;
  for (int l = 0; l < shape.num_layers(); ++l) {
    const int in = shape.sizes[static_cast<std::size_t>(l)];
    const int out = shape.sizes[static_cast<std::size_t>(l) + 1];
    const auto k = seed * 100 + static_cast<std::uint32_t>(l) * 4;
    p.x.push_back(random_matrix(rows, in, k));
    p.w.push_back(random_matrix(in, out, k + 1));
    p.d.push_back(random_matrix(rows, out, k + 2));
    p.dw.push_back(nn::Matrix<float>::Zero(in, out));
    p.y.push_back(nn::Matrix<float>::Zero(rows, out));
    p.dx.push_back(nn::Matrix<float>::Zero(rows, in));
  }
  return p;
}

void run_products(MlpProducts& p) {
  using Vector = Eigen::Matrix<float, Eigen::Dynamic, 1>;
  using MapVector = Eigen::Map<Vector>;
  using ConstMapVector = Eigen::Map<const Vector>;
  using ConstMapRow = Eigen::Map<const Eigen::Matrix<float, 1, Eigen::Dynamic>>;
  for (std::size_t l = 0; l < p.x.size(); ++l) {
    const auto& x = p.x[l];
    const auto& w = p.w[l];
    const auto& d = p.d[l];
    if (w.cols() == 1) {
      const ConstMapVector wv(w.data(), w.rows());
      const ConstMapVector dv(d.data(), d.rows());
      MapVector(p.y[l].data(), x.rows()).noalias() = x * wv;
      MapVector(p.dw[l].data(), w.rows()).noalias() = x.transpose() * dv;
      if (l > 0) p.dx[l].noalias() = dv * ConstMapRow(w.data(), w.rows());
    } else {
      p.y[l].noalias() = x * w;
      p.dw[l].noalias() = x.transpose() * d;
      if (l > 0) p.dx[l].noalias() = d * w.transpose();
    }
  }
}

// Args: threads, tbb, net (0: the 4-agent critic {56, 64, 64, 1}, 1: the actor {12, 64, 64, 2}).
void BM_GemmMlpLayers(benchmark::State& state) {
  const auto threads = static_cast<int>(state.range(0));
  par::Executor ex({threads, backend_arg(state, 1)});
  const MlpShape shape = state.range(2) == 0
                             ? nn::make_shape(56, {64, 64}, 1, Activation::relu, Activation::linear)
                             : nn::make_shape(12, {64, 64}, 2, Activation::relu, Activation::tanh);
  const int rows = 1024;
  std::vector<MlpProducts> copies;
  for (int t = 0; t < threads; ++t) {
    copies.push_back(make_products(shape, rows, static_cast<std::uint32_t>(t)));
  }
  for (auto _ : state) {
    ex.for_each_block(threads,
                      [&](std::int64_t t) { run_products(copies[static_cast<std::size_t>(t)]); });
    for (const MlpProducts& p : copies) {
      benchmark::DoNotOptimize(p.y.back().data());
      benchmark::DoNotOptimize(p.dw.front().data());
    }
    benchmark::ClobberMemory();
  }
  set_counters(state,
               static_cast<double>(threads) * static_cast<double>(nn::forward_flops(shape, rows) +
                                                                  nn::backward_flops(shape, rows)));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * threads);
}
BENCHMARK(BM_GemmMlpLayers)
    ->ArgsProduct({{1, 2}, {0, 1}, {0, 1}})
    ->ArgNames({"threads", "tbb", "net"})
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

void BM_MlpForwardBackward(benchmark::State& state) {
  const auto threads = static_cast<int>(state.range(0));
  par::Executor ex({threads, backend_arg(state, 1)});
  const MlpShape shape = nn::make_shape(56, {64, 64}, 1, Activation::relu, Activation::linear);
  const int batch = 1024;
  const int block = 128;
  const std::int64_t blocks = batch / block;
  const std::int64_t np = param_count(shape);
  std::vector<float> params(static_cast<std::size_t>(np));
  nn::init_params(shape, 1, 0, 0.1F, params.data());
  const nn::Matrix<float> x = random_matrix(batch, 56, 7);
  nn::MlpWorkspace<float> ws = nn::make_workspace<float>(shape, batch, true);
  std::vector<float> partials(static_cast<std::size_t>(blocks * np));
  for (auto _ : state) {
    ex.for_each_block(blocks, [&](std::int64_t b) {
      const std::int64_t row = b * block;
      nn::mlp_forward<float>(shape, params.data(), nn::const_rows(x, row, block), ws, row);
      nn::output_grad_rows(ws, row, block).setConstant(1.0F / batch);
      nn::mlp_backward<float>(shape, params.data(), nn::const_rows(x, row, block), ws, row, block,
                              partials.data() + b * np);
    });
    par::tree_reduce_rows(ex, partials.data(), blocks, np, np);
    benchmark::DoNotOptimize(partials.data());
  }
  set_counters(state, static_cast<double>(nn::forward_flops(shape, batch) +
                                          nn::backward_flops(shape, batch)));
}
BENCHMARK(BM_MlpForwardBackward)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->ArgNames({"threads", "tbb"})
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

// FLOPs of the matrix products of one update (see lib/src/maddpg/update.cpp for the phases).
double update_flops(const maddpg::MaddpgLearner& learner) {
  const maddpg::MaddpgConfig& c = learner.config;
  const std::int64_t b = c.batch_size;
  double flops = 0.0;
  for (const maddpg::AgentNets& nets : learner.agents) {
    const MlpShape& actor = nets.actor.shape;
    const MlpShape& critic = nets.critic.shape;
    flops += static_cast<double>(nn::forward_flops(actor, b));   // target actor
    flops += static_cast<double>(nn::forward_flops(critic, b));  // target critic
    flops += static_cast<double>(nn::forward_flops(critic, b) + nn::backward_flops(critic, b));
    flops += static_cast<double>(nn::forward_flops(actor, b) + nn::forward_flops(critic, b));
    // Critic backward to the own action columns only, without weight gradients.
    double macs = static_cast<double>(c.act_dim) * critic.sizes[1];
    for (int l = 1; l < critic.num_layers(); ++l) {
      macs += static_cast<double>(critic.sizes[static_cast<std::size_t>(l)]) *
              critic.sizes[static_cast<std::size_t>(l) + 1];
    }
    flops += 2.0 * macs * static_cast<double>(b);
    flops += static_cast<double>(nn::backward_flops(actor, b));
    for (const maddpg::TrainedNet& approx : nets.approx) {
      if (approx.params.empty()) continue;
      flops += static_cast<double>(2 * nn::forward_flops(approx.shape, b) +
                                   nn::backward_flops(approx.shape, b));
    }
  }
  return flops;
}

void BM_MaddpgUpdate(benchmark::State& state, maddpg::Algo algo, maddpg::PolicyKnowledge mode) {
  const auto threads = static_cast<int>(state.range(0));
  par::Executor ex({threads, backend_arg(state, 2)});
  maddpg::MaddpgConfig c;
  c.num_agents = 4;
  c.obs_dim = 12;
  c.batch_size = 1024;
  c.block_size = static_cast<int>(state.range(1));
  c.algo = algo;
  c.policy_knowledge = mode;
  maddpg::MaddpgLearner learner = maddpg::make_learner(c);
  const int b = c.batch_size;
  const nn::Matrix<float> obs = random_matrix(b, c.num_agents * c.obs_dim, 1);
  const nn::Matrix<float> next = random_matrix(b, c.num_agents * c.obs_dim, 2);
  const nn::Matrix<float> act = random_matrix(b, c.num_agents * c.act_dim, 3).array().tanh();
  const nn::Matrix<float> rew = random_matrix(b, c.num_agents, 4);
  const nn::Matrix<float> terminal = nn::Matrix<float>::Zero(b, 1);
  const maddpg::MinibatchView mb{b,          b,           obs.data(),     act.data(),
                                 rew.data(), next.data(), terminal.data()};
  maddpg::update(learner, ex, mb);  // warm-up
  for (auto _ : state) {
    const maddpg::UpdateMetrics m = maddpg::update(learner, ex, mb);
    benchmark::DoNotOptimize(m.critic_loss);
  }
  set_counters(state, update_flops(learner));
}
BENCHMARK_CAPTURE(BM_MaddpgUpdate, known, maddpg::Algo::maddpg, maddpg::PolicyKnowledge::known)
    ->ArgsProduct({{1, 2}, {128}, {0, 1}})
    ->ArgNames({"threads", "block", "tbb"})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MaddpgUpdate, inferred, maddpg::Algo::maddpg,
                  maddpg::PolicyKnowledge::inferred)
    ->ArgsProduct({{1, 2}, {128}, {0, 1}})
    ->ArgNames({"threads", "block", "tbb"})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
// The gradient block size is part of the numerics (config.block_size); these show its cost.
BENCHMARK_CAPTURE(BM_MaddpgUpdate, known_blocks, maddpg::Algo::maddpg,
                  maddpg::PolicyKnowledge::known)
    ->ArgsProduct({{1, 2}, {64, 256}, {0}})
    ->ArgNames({"threads", "block", "tbb"})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MaddpgUpdate, ddpg, maddpg::Algo::ddpg, maddpg::PolicyKnowledge::known)
    ->ArgsProduct({{1, 2}, {128}, {0, 1}})
    ->ArgNames({"threads", "block", "tbb"})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace formation

BENCHMARK_MAIN();
