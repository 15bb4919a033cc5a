// Finite-difference gradient checks of the batched MLP backward, in double, for every layer kind,
// and the block-sum gradient's independence of the thread count and backend.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "formation/core/rng.h"
#include "formation/lib/nn/mlp.h"
#include "formation/par/parallel.h"

namespace formation::nn {
namespace {

using MatD = Matrix<double>;

MatD random_matrix(int r, int c, std::uint32_t index, double scale = 1.0) {
  rng::Lane lane(11, rng::Stream::test, index);
  MatD m(r, c);
  for (int j = 0; j < c; ++j)
    for (int i = 0; i < r; ++i) m(i, j) = scale * static_cast<double>(lane.next_normal());
  return m;
}

std::vector<double> random_params(const MlpShape& shape, std::uint32_t index) {
  rng::Lane lane(12, rng::Stream::test, index);
  std::vector<double> p(static_cast<std::size_t>(param_count(shape)));
  for (auto& x : p) x = 0.5 * static_cast<double>(lane.next_normal());
  return p;
}

// Loss = sum(C .* Y): dLoss/dY = C.
double loss_of(const MlpShape& shape, const std::vector<double>& params, const MatD& x,
               const MatD& c) {
  MlpWorkspace<double> ws = make_workspace<double>(shape, static_cast<int>(x.rows()), false);
  mlp_forward<double>(shape, params.data(), const_rows(x, 0, x.rows()), ws, 0);
  return (ws.out.back().array() * c.array()).sum();
}

void check_gradients(const MlpShape& shape, std::uint32_t seed_index) {
  const int n = 7;
  const MatD x = random_matrix(n, shape.input_size(), seed_index);
  const MatD c = random_matrix(n, shape.output_size(), seed_index + 100);
  std::vector<double> params = random_params(shape, seed_index);

  MlpWorkspace<double> ws = make_workspace<double>(shape, n, true);
  mlp_forward<double>(shape, params.data(), const_rows(x, 0, n), ws, 0);
  output_grad_rows(ws, 0, n) = c;
  std::vector<double> grad(params.size());
  MatD input_grad(n, shape.input_size());
  MatrixView<double> input_grad_view = rows(input_grad, 0, n);
  mlp_backward<double>(shape, params.data(), const_rows(x, 0, n), ws, 0, n, grad.data(),
                       &input_grad_view, 0);

  const double h = 1e-6;
  for (std::size_t k = 0; k < params.size(); ++k) {
    std::vector<double> plus = params;
    std::vector<double> minus = params;
    plus[k] += h;
    minus[k] -= h;
    const double fd = (loss_of(shape, plus, x, c) - loss_of(shape, minus, x, c)) / (2 * h);
    ASSERT_NEAR(grad[k], fd, 1e-6 * (1.0 + std::abs(fd))) << "parameter " << k;
  }
  for (int i = 0; i < n; ++i) {
    for (int f = 0; f < shape.input_size(); ++f) {
      MatD plus = x;
      MatD minus = x;
      plus(i, f) += h;
      minus(i, f) -= h;
      const double fd =
          (loss_of(shape, params, plus, c) - loss_of(shape, params, minus, c)) / (2 * h);
      ASSERT_NEAR(input_grad(i, f), fd, 1e-6 * (1.0 + std::abs(fd))) << "input " << i << "," << f;
    }
  }
}

TEST(MlpGradient, LinearLayerMatchesFiniteDifferences) {
  check_gradients(make_shape(4, {}, 3, Activation::linear, Activation::linear), 1);
}

TEST(MlpGradient, ReluLayerMatchesFiniteDifferences) {
  check_gradients(make_shape(4, {}, 3, Activation::relu, Activation::relu), 2);
}

TEST(MlpGradient, TanhLayerMatchesFiniteDifferences) {
  check_gradients(make_shape(4, {}, 3, Activation::tanh, Activation::tanh), 3);
}

TEST(MlpGradient, DeepMixedNetworkMatchesFiniteDifferences) {
  MlpShape shape{{5, 6, 4, 3, 2},
                 {Activation::relu, Activation::tanh, Activation::linear, Activation::tanh}};
  check_gradients(shape, 4);
}

TEST(MlpGradient, PartialInputGradientIsTheMatchingColumns) {
  const MlpShape shape = make_shape(6, {5}, 1, Activation::relu, Activation::linear);
  const int n = 4;
  const MatD x = random_matrix(n, 6, 21);
  const std::vector<double> params = random_params(shape, 21);
  MlpWorkspace<double> ws = make_workspace<double>(shape, n, true);
  MatD full(n, 6);
  MatD part(n, 2);
  for (int pass = 0; pass < 2; ++pass) {
    mlp_forward<double>(shape, params.data(), const_rows(x, 0, n), ws, 0);
    output_grad_rows(ws, 0, n).setOnes();
    MatrixView<double> view = pass == 0 ? rows(full, 0, n) : rows(part, 0, n);
    mlp_backward<double>(shape, params.data(), const_rows(x, 0, n), ws, 0, n, nullptr, &view,
                         pass == 0 ? 0 : 3);
  }
  EXPECT_EQ(part, full.middleCols(3, 2));
}

// The gradient over a 1000-row batch as a sum of 128-row block gradients in the fixed tree.
std::vector<float> block_gradient(const par::Executor& ex, const MlpShape& shape,
                                  const std::vector<float>& params, const Matrix<float>& x,
                                  const Matrix<float>& c, int block) {
  const auto batch = static_cast<int>(x.rows());
  const std::int64_t blocks = par::num_blocks_for(batch, block);
  const std::int64_t np = param_count(shape);
  MlpWorkspace<float> ws = make_workspace<float>(shape, batch, true);
  std::vector<float> partials(static_cast<std::size_t>(blocks * np));
  ex.for_each_block(blocks, [&](std::int64_t b) {
    const std::int64_t row = b * block;
    const std::int64_t n = std::min<std::int64_t>(block, batch - row);
    mlp_forward<float>(shape, params.data(), const_rows(x, row, n), ws, row);
    output_grad_rows(ws, row, n) = c.middleRows(row, n);
    mlp_backward<float>(shape, params.data(), const_rows(x, row, n), ws, row, n,
                        partials.data() + b * np);
  });
  par::tree_reduce_rows(ex, partials.data(), blocks, np, np);
  partials.resize(static_cast<std::size_t>(np));
  return partials;
}

TEST(MlpGradient, BlockSumHasTheSameBitsForEveryThreadCountAndBackend) {
  const MlpShape shape = make_shape(12, {64, 64}, 2, Activation::relu, Activation::tanh);
  std::vector<float> params(static_cast<std::size_t>(param_count(shape)));
  init_params(shape, 5, 0, 0.05F, params.data());
  const Matrix<float> x = random_matrix(1000, 12, 31).cast<float>();
  const Matrix<float> c = random_matrix(1000, 2, 32).cast<float>();
  const std::vector<float> want =
      block_gradient(par::Executor({1, par::Backend::openmp}), shape, params, x, c, 128);
  for (par::Backend backend : {par::Backend::openmp, par::Backend::tbb}) {
    for (int threads : {1, 2, 3, 8}) {
      const std::vector<float> got =
          block_gradient(par::Executor({threads, backend}), shape, params, x, c, 128);
      ASSERT_EQ(0, std::memcmp(want.data(), got.data(), want.size() * sizeof(float)))
          << "threads " << threads << " backend " << par::to_string(backend);
    }
  }
  // And it is the gradient: close to the double full-batch gradient.
  std::vector<double> pd(params.begin(), params.end());
  MlpWorkspace<double> ws = make_workspace<double>(shape, 1000, true);
  const MatD xd = x.cast<double>();
  mlp_forward<double>(shape, pd.data(), const_rows(xd, 0, 1000), ws, 0);
  output_grad_rows(ws, 0, 1000) = c.cast<double>();
  std::vector<double> gd(pd.size());
  mlp_backward<double>(shape, pd.data(), const_rows(xd, 0, 1000), ws, 0, 1000, gd.data());
  for (std::size_t k = 0; k < gd.size(); ++k) {
    ASSERT_NEAR(static_cast<double>(want[k]), gd[k], 1e-3 * (1.0 + std::abs(gd[k]))) << k;
  }
}

TEST(MlpInit, IsSeededAndWithinRange) {
  const MlpShape shape = make_shape(10, {20}, 3, Activation::relu, Activation::tanh);
  std::vector<float> a(static_cast<std::size_t>(param_count(shape)));
  std::vector<float> b = a;
  std::vector<float> c = a;
  init_params(shape, 9, 3, 0.003F, a.data());
  init_params(shape, 9, 3, 0.003F, b.data());
  init_params(shape, 9, 4, 0.003F, c.data());
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  const std::int64_t first = layer_param_count(shape, 0);
  float max_first = 0.0F;
  for (std::int64_t k = 0; k < first; ++k) max_first = std::max(max_first, std::abs(a[k]));
  EXPECT_LE(max_first, 1.0F / std::sqrt(10.0F));
  EXPECT_GT(max_first, 0.8F / std::sqrt(10.0F));
  for (std::size_t k = static_cast<std::size_t>(first); k < a.size(); ++k) {
    EXPECT_LE(std::abs(a[k]), 0.003F);
  }
}

TEST(MlpShapeHelper, BuildsTheLayers) {
  const MlpShape s = make_shape(3, {4, 5}, 2, Activation::relu, Activation::tanh);
  EXPECT_EQ(s.sizes, (std::vector<int>{3, 4, 5, 2}));
  EXPECT_EQ(s.activations,
            (std::vector<Activation>{Activation::relu, Activation::relu, Activation::tanh}));
  EXPECT_EQ(forward_flops(s, 10), 2 * (12 + 20 + 10) * 10);
  EXPECT_EQ(backward_flops(s, 10), 2 * (12 + 40 + 20) * 10);
}

}  // namespace
}  // namespace formation::nn
