#include "formation/core/mlp_inference.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <span>
#include <vector>

#include "formation/core/rng.h"
#include "support/alloc_counter.h"

namespace formation {
namespace {

std::vector<float> random_floats(std::size_t n, std::uint32_t index, float scale) {
  rng::Lane lane(11, rng::Stream::test, index);
  std::vector<float> v(n);
  for (float& x : v) x = scale * lane.next_uniform(-1.0F, 1.0F);
  return v;
}

MlpShape actor_shape() {
  return {{12, 64, 64, 2}, {Activation::relu, Activation::relu, Activation::tanh}};
}
MlpShape odd_shape() {
  return {{5, 7, 3, 4}, {Activation::tanh, Activation::linear, Activation::relu}};
}

// Straight from the definition in mlp_shape.h, in double.
std::vector<double> reference_forward(const MlpShape& shape, const std::vector<float>& params,
                                      const std::vector<float>& x_rowmajor, int batch) {
  std::vector<double> cur(x_rowmajor.begin(), x_rowmajor.end());
  std::size_t offset = 0;
  for (int l = 0; l < shape.num_layers(); ++l) {
    const int in = shape.sizes[static_cast<std::size_t>(l)];
    const int out = shape.sizes[static_cast<std::size_t>(l) + 1];
    std::vector<double> next(static_cast<std::size_t>(batch * out));
    for (int k = 0; k < batch; ++k) {
      for (int j = 0; j < out; ++j) {
        double s = static_cast<double>(params[offset + static_cast<std::size_t>(in * out + j)]);
        for (int i = 0; i < in; ++i) {
          // W(i, j) of the column-major in x out matrix.
          s += cur[static_cast<std::size_t>(k * in + i)] *
               static_cast<double>(params[offset + static_cast<std::size_t>(j * in + i)]);
        }
        switch (shape.activations[static_cast<std::size_t>(l)]) {
          case Activation::relu:
            s = std::max(s, 0.0);
            break;
          case Activation::tanh:
            s = std::tanh(s);
            break;
          case Activation::linear:
            break;
        }
        next[static_cast<std::size_t>(k * out + j)] = s;
      }
    }
    offset += static_cast<std::size_t>(in * out + out);
    cur = std::move(next);
  }
  return cur;
}

Eigen::MatrixXf to_matrix(const std::vector<float>& rowmajor, int batch, int cols) {
  Eigen::MatrixXf m(batch, cols);
  for (int k = 0; k < batch; ++k) {
    for (int i = 0; i < cols; ++i) m(k, i) = rowmajor[static_cast<std::size_t>(k * cols + i)];
  }
  return m;
}

TEST(MlpInference, MatchesADoubleReference) {
  for (const MlpShape& shape : {actor_shape(), odd_shape()}) {
    const auto params = random_floats(static_cast<std::size_t>(param_count(shape)), 1, 0.4F);
    for (int batch : {1, 3, 200}) {
      const auto x = random_floats(static_cast<std::size_t>(batch * shape.input_size()), 2, 2.0F);
      MlpInference net(shape, params, 256);
      const Eigen::MatrixXf y = net.forward(to_matrix(x, batch, shape.input_size()));
      const std::vector<double> ref = reference_forward(shape, params, x, batch);
      ASSERT_EQ(y.rows(), batch);
      ASSERT_EQ(y.cols(), shape.output_size());
      for (int k = 0; k < batch; ++k) {
        for (int j = 0; j < shape.output_size(); ++j) {
          const double r = ref[static_cast<std::size_t>(k * shape.output_size() + j)];
          EXPECT_NEAR(static_cast<double>(y(k, j)), r, 1e-5 * std::max(1.0, std::abs(r)))
              << k << "," << j;
        }
      }
    }
  }
}

// The kernels' sums are fixed by the shapes (mlp_kernels.h): a sample gives the same bits alone
// (the robot) and as row k of a batch of any size, in a vector lane or in a scalar tail.
TEST(MlpInference, RowKOfABatchIsTheOneRowForward) {
  for (const MlpShape& shape : {actor_shape(), odd_shape()}) {
    const auto params = random_floats(static_cast<std::size_t>(param_count(shape)), 3, 0.3F);
    const int in = shape.input_size();
    const int out = shape.output_size();
    MlpInference one(shape, params, 1);
    MlpInference batched(shape, params, 1024);
    for (int batch : {2, 17, 64, 1000}) {
      const auto x = random_floats(static_cast<std::size_t>(batch * in), 4, 2.0F);
      const Eigen::MatrixXf xm = to_matrix(x, batch, in);
      const Eigen::MatrixXf y = batched.forward(xm);
      for (int k = 0; k < batch; ++k) {
        const Eigen::VectorXf row = xm.row(k).transpose();
        std::vector<float> got(static_cast<std::size_t>(out));
        one.forward_one(std::span<const float>(row.data(), static_cast<std::size_t>(in)), got);
        for (int j = 0; j < out; ++j) {
          ASSERT_EQ(std::bit_cast<std::uint32_t>(got[static_cast<std::size_t>(j)]),
                    std::bit_cast<std::uint32_t>(y(k, j)))
              << "batch " << batch << " row " << k << " output " << j;
        }
      }
    }
  }
}

// Every compiled kernel path this CPU runs gives the baseline's bits.
TEST(MlpInference, EveryKernelPathHasTheBaselineBits) {
  const MlpShape shape = actor_shape();
  const auto params = random_floats(static_cast<std::size_t>(param_count(shape)), 6, 0.3F);
  const int batch = 333;
  const Eigen::MatrixXf x =
      to_matrix(random_floats(static_cast<std::size_t>(batch * 12), 7, 3.0F), batch, 12);
  MlpInference baseline(shape, params, batch, KernelIsa::baseline);
  ASSERT_EQ(baseline.kernel_isa(), KernelIsa::baseline);
  const Eigen::MatrixXf want = baseline.forward(x);
  int compared = 0;
  for (KernelIsa isa : {KernelIsa::avx2, KernelIsa::avx512, KernelIsa::automatic}) {
    if (!kernel_isa_available(isa)) {
      std::printf("skipped %s: not available on this CPU or build\n", to_string(isa));
      continue;
    }
    MlpInference net(shape, params, batch, isa);
    EXPECT_EQ(net.kernel_isa(), resolve_kernel_isa(isa));
    const Eigen::MatrixXf got = net.forward(x);
    EXPECT_EQ(std::memcmp(got.data(), want.data(), sizeof(float) * want.size()), 0)
        << to_string(isa);
    ++compared;
  }
  EXPECT_GT(compared, 0);
}

TEST(MlpInference, ForwardOneIsTheBatchOneForward) {
  const MlpShape shape = actor_shape();
  const auto params = random_floats(static_cast<std::size_t>(param_count(shape)), 5, 0.3F);
  MlpInference net(shape, params, 1);
  MlpInference batched(shape, params, 8);
  for (std::uint32_t trial = 0; trial < 20; ++trial) {
    const auto x = random_floats(12, 100 + trial, 3.0F);
    float out[2];
    net.forward_one(x, out);
    const Eigen::MatrixXf y = batched.forward(Eigen::Map<const Eigen::MatrixXf>(x.data(), 1, 12));
    EXPECT_EQ(std::memcmp(out, y.data(), sizeof out), 0);
    EXPECT_LE(std::abs(out[0]), 1.0F);
    EXPECT_LE(std::abs(out[1]), 1.0F);
  }
}

TEST(MlpInference, AcceptsColumnBlocksInPlace) {
  // Agent 1's observations are columns [12, 24) of a joint minibatch matrix.
  const MlpShape shape = actor_shape();
  const auto params = random_floats(static_cast<std::size_t>(param_count(shape)), 6, 0.3F);
  const Eigen::MatrixXf joint =
      to_matrix(random_floats(static_cast<std::size_t>(50 * 48), 7, 1.0F), 50, 48);
  const Eigen::MatrixXf agent1 = joint.middleCols(12, 12);
  MlpInference a(shape, params, 64), b(shape, params, 64);
  const Eigen::MatrixXf from_block = a.forward(joint.middleCols(12, 12));
  const Eigen::MatrixXf from_copy = b.forward(agent1);
  EXPECT_EQ(std::memcmp(from_block.data(), from_copy.data(), sizeof(float) * from_copy.size()), 0);
}

TEST(MlpInference, ForwardDoesNotAllocate) {
  const MlpShape shape = actor_shape();
  const auto params = random_floats(static_cast<std::size_t>(param_count(shape)), 8, 0.3F);
  MlpInference net(shape, params, 1024);
  const Eigen::MatrixXf x1 = to_matrix(random_floats(12, 9, 1.0F), 1, 12);
  const Eigen::MatrixXf x64 = to_matrix(random_floats(64 * 12, 9, 1.0F), 64, 12);
  const Eigen::MatrixXf x1024 = to_matrix(random_floats(1024 * 12, 9, 1.0F), 1024, 12);
  const std::vector<float> obs = random_floats(12, 10, 1.0F);
  float action[2];
  float checksum = 0.0F;
  test::AllocStats stats;
  {
    test::AllocCounter counter;
    for (int i = 0; i < 10; ++i) {
      net.forward_one(obs, action);
      checksum += action[0];
      checksum += net.forward(x1)(0, 0);
      checksum += net.forward(x64)(0, 0);
      checksum += net.forward(x1024)(0, 0);
    }
    stats = counter.stats();
  }
  EXPECT_EQ(stats.calls, 0) << stats.bytes << " bytes, largest " << stats.largest;
  EXPECT_TRUE(std::isfinite(checksum));
}

TEST(MlpInference, SetParamsReplacesWeights) {
  const MlpShape shape = odd_shape();
  const auto p1 = random_floats(static_cast<std::size_t>(param_count(shape)), 11, 0.5F);
  const auto p2 = random_floats(static_cast<std::size_t>(param_count(shape)), 12, 0.5F);
  MlpInference a(shape, p1, 4), b(shape, p2, 4);
  a.set_params(p2);
  const Eigen::MatrixXf x = to_matrix(random_floats(5, 13, 1.0F), 1, 5);
  const Eigen::MatrixXf ya = a.forward(x);
  const Eigen::MatrixXf yb = b.forward(x);
  EXPECT_EQ(ya, yb);
  EXPECT_THROW(a.set_params(std::vector<float>(3)), std::invalid_argument);
}

TEST(MlpInference, RejectsBadArguments) {
  const MlpShape shape = actor_shape();
  const auto params = random_floats(static_cast<std::size_t>(param_count(shape)), 14, 0.3F);
  try {
    MlpInference net(shape, std::vector<float>(10), 1);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "mlp: 10 parameters for a shape that needs 5122");
  }
  EXPECT_THROW(MlpInference(shape, params, 0), std::invalid_argument);
  EXPECT_THROW(MlpInference(MlpShape{{12, 0, 2}, {Activation::relu, Activation::tanh}}, {}, 1),
               std::invalid_argument);
  MlpInference net(shape, params, 4);
  EXPECT_THROW(net.forward(Eigen::MatrixXf::Zero(5, 12)), std::invalid_argument);
  EXPECT_THROW(net.forward(Eigen::MatrixXf::Zero(1, 11)), std::invalid_argument);
  float out[2];
  EXPECT_THROW(net.forward_one(std::vector<float>(11), out), std::invalid_argument);
}

}  // namespace
}  // namespace formation
