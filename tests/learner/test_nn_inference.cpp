// The training forward has the bits of io's MlpInference (the robots' path) for the same rows,
// also when the rows are a strided block of a larger minibatch.
#include <gtest/gtest.h>

#include "formation/core/mlp_inference.h"
#include "formation/core/rng.h"
#include "formation/lib/nn/mlp.h"

namespace formation::nn {
namespace {

TEST(MlpForward, HasTheInferenceBitsOnStridedBlocks) {
  const MlpShape shape = make_shape(12, {64, 64}, 2, Activation::relu, Activation::tanh);
  std::vector<float> params(static_cast<std::size_t>(param_count(shape)));
  init_params(shape, 2, 9, 0.5F, params.data());
  const int batch = 1024;
  const int block = 128;
  Matrix<float> x(batch, 12);
  rng::Lane lane(1, rng::Stream::test, 0);
  for (int j = 0; j < 12; ++j)
    for (int i = 0; i < batch; ++i) x(i, j) = lane.next_normal();
  MlpWorkspace<float> ws = make_workspace<float>(shape, batch, false);
  MlpInference inference(shape, params, block);
  for (int b = 0; b < batch / block; ++b) {
    mlp_forward<float>(shape, params.data(), const_rows(x, b * block, block), ws, b * block);
    const Matrix<float> contiguous = x.middleRows(b * block, block);
    const Eigen::Map<const Eigen::MatrixXf> want = inference.forward(contiguous);
    const ConstMatrixView<float> got = output_rows(ws, b * block, block);
    for (int c = 0; c < 2; ++c)
      for (int k = 0; k < block; ++k) ASSERT_EQ(got(k, c), want(k, c)) << b << " " << k;
  }
}

}  // namespace
}  // namespace formation::nn
