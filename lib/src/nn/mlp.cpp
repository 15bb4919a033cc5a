#include "formation/lib/nn/mlp.h"

#include <bit>
#include <cmath>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "formation/core/mlp_layer.h"
#include "formation/core/rng.h"

namespace formation::nn {

namespace {

template <class T>
Eigen::Map<const Matrix<T>> weight(const MlpShape& shape, const T* params, int layer) {
  const int in = shape.sizes[static_cast<std::size_t>(layer)];
  const int out = shape.sizes[static_cast<std::size_t>(layer) + 1];
  return Eigen::Map<const Matrix<T>>(params + param_offset(shape, layer), in, out);
}

template <class T>
Eigen::Map<const Eigen::Matrix<T, 1, Eigen::Dynamic>> bias(const MlpShape& shape, const T* params,
                                                           int layer) {
  const int in = shape.sizes[static_cast<std::size_t>(layer)];
  const int out = shape.sizes[static_cast<std::size_t>(layer) + 1];
  return Eigen::Map<const Eigen::Matrix<T, 1, Eigen::Dynamic>>(
      params + param_offset(shape, layer) + static_cast<std::int64_t>(in) * out, out);
}

// dZ = dY * act'(Z), computed from the stored output Y = act(Z) in place.
template <class T>
void activation_backward(Activation activation, const ConstMatrixView<T>& y, MatrixView<T>& d) {
  switch (activation) {
    case Activation::linear:
      break;
    case Activation::relu:
      // A plain loop with a conditional select: GCC turns it into a compare-and-mask vector
      // loop. Eigen's select() compiled to a scalar branch here (a random sign pattern
      // mispredicts, which made it a fifth of the update's time).
      for (Eigen::Index c = 0; c < d.cols(); ++c) {
        const T* yc = y.data() + c * y.outerStride();
        T* dc = d.data() + c * d.outerStride();
        for (Eigen::Index k = 0; k < d.rows(); ++k) dc[k] = yc[k] > T(0) ? dc[k] : T(0);
      }
      break;
    case Activation::tanh:
      d.array() *= (T(1) - y.array().square());
      break;
  }
}

// Whether Y = X W + 1 b^T can be computed as "Y = 1 b^T; Y += X W" with the bits of the robots'
// definition (core/mlp_layer.h: "Y = X W; Y += 1 b^T"), saving the zero-fill of Y and one pass
// over it. Eigen's GEMM and GEMV kernels accumulate every coefficient in a register starting from
// +0 over the whole depth and add it to the destination once, as acc * alpha + dst with alpha = 1:
// the robots get (acc + 0) + b, this gets acc + b, and the two are equal because a sum started at
// +0 is never -0. That holds when the product takes the GEMM/GEMV path (Eigen evaluates products
// with rows + cols + depth < 20 coefficient-wise, without the +0), with more than one row (a 1-row
// X goes through the row-major GEMV), and when the depth is one pass: GEMV splits depths >= 128
// into column blocks and GEMM's depth block kc is ~680 here (>= 300 for any L1 of 16 KiB and
// more). tests/learner/test_nn_inference checks the bits against MlpInference.
bool bias_first_is_exact(int in, std::int64_t rows, int out) {
  return rows >= 8 && in < 128 && in + rows + out >= 20;
}

// d = act'(y) * (0 + g w^T): the input gradient of a one-output layer (g = dL/dz, n x 1; w its
// in x 1 weights) fused with the activation gradient of the layer below. Eigen runs g w^T as a
// depth-1 GEMM: a zero-fill, acc = 0 + g_k w_c, dst = acc * 1 + 0, then our pass over d for the
// activation; this loop gives the same bits (0 + g_k w_c is not -0, so "+ 0" and "* 1" are exact)
// in one pass. Same preconditions as the GEMM path (1 + n + in >= 20, n >= 2).
template <class T>
void outer_product_backward(Activation activation, const T* g, const T* w,
                            const ConstMatrixView<T>& y, MatrixView<T>& d) {
  using Bits = std::conditional_t<std::is_same_v<T, float>, std::uint32_t, std::uint64_t>;
  const Eigen::Index n = d.rows();
  for (Eigen::Index c = 0; c < d.cols(); ++c) {
    const T* yc = y.data() + c * y.outerStride();
    T* dc = d.data() + c * d.outerStride();
    const T wc = w[c];
    switch (activation) {
      case Activation::linear:
        for (Eigen::Index k = 0; k < n; ++k) dc[k] = T(0) + g[k] * wc;
        break;
      case Activation::relu:
        // The select on the bits: a floating-point "y > 0 ? 0 + g w : 0" stays a scalar branch
        // (GCC may not speculate the multiply under -ftrapping-math); v & 0 is +0, as the select.
        for (Eigen::Index k = 0; k < n; ++k) {
          const T v = T(0) + g[k] * wc;
          const Bits mask = yc[k] > T(0) ? ~Bits{0} : Bits{0};
          dc[k] = std::bit_cast<T>(static_cast<Bits>(std::bit_cast<Bits>(v) & mask));
        }
        break;
      case Activation::tanh:
        for (Eigen::Index k = 0; k < n; ++k) dc[k] = (T(0) + g[k] * wc) * (T(1) - yc[k] * yc[k]);
        break;
    }
  }
}

}  // namespace

template <class T>
MlpWorkspace<T> make_workspace(const MlpShape& shape, int max_rows, bool with_backward) {
  validate(shape);
  if (max_rows < 1) throw std::invalid_argument("mlp workspace: max_rows must be >= 1");
  MlpWorkspace<T> ws;
  ws.max_rows = max_rows;
  for (int l = 0; l < shape.num_layers(); ++l) {
    const int out = shape.sizes[static_cast<std::size_t>(l) + 1];
    ws.out.emplace_back(Matrix<T>::Zero(max_rows, out));
    if (with_backward) ws.delta.emplace_back(Matrix<T>::Zero(max_rows, out));
  }
  return ws;
}

template <class T>
void layer_forward(const MlpShape& shape, const T* params, int layer, const ConstMatrixView<T>& x,
                   MatrixView<T> y) {
  if constexpr (std::is_same_v<T, float>) {
    const auto l = static_cast<std::size_t>(layer);
    const int out = shape.sizes[l + 1];
    if (bias_first_is_exact(shape.sizes[l], x.rows(), out)) {
      // The robots' definition (formation/core/mlp_layer.h) with the bias written first, with
      // the same bits (see bias_first_is_exact).
      const auto b = bias(shape, params, layer);
      for (Eigen::Index c = 0; c < out; ++c) y.col(c).setConstant(b(c));
      y.noalias() += x * weight(shape, params, layer);
      mlp_layer_activate(shape.activations[l], y);
    } else {
      // The robots' definition: training and inference share bits.
      mlp_forward_layer(shape, params, layer, x, y);
    }
  } else {
    // The same sequence of operations in double, for the gradient checks.
    y.noalias() = x * weight(shape, params, layer);
    y.rowwise() += bias(shape, params, layer);
    switch (shape.activations[static_cast<std::size_t>(layer)]) {
      case Activation::linear:
        break;
      case Activation::relu:
        y = y.cwiseMax(T(0));
        break;
      case Activation::tanh:
        y = y.array().tanh();
        break;
    }
  }
}

template <class T>
void mlp_forward(const MlpShape& shape, const T* params, const ConstMatrixView<T>& x,
                 MlpWorkspace<T>& ws, std::int64_t row) {
  const std::int64_t n = x.rows();
  for (int l = 0; l < shape.num_layers(); ++l) {
    MatrixView<T> y = workspace_rows(ws.out[static_cast<std::size_t>(l)], row, n);
    if (l == 0) {
      layer_forward(shape, params, l, x, y);
    } else {
      layer_forward(shape, params, l,
                    workspace_rows(std::as_const(ws.out[static_cast<std::size_t>(l) - 1]), row, n),
                    y);
    }
  }
}

template <class T>
void mlp_backward(const MlpShape& shape, const T* params, const ConstMatrixView<T>& x,
                  MlpWorkspace<T>& ws, std::int64_t row, std::int64_t n, T* param_grad,
                  MatrixView<T>* input_grad, int input_col) {
  bool delta_ready = false;  // delta[l] already holds dL/dZ (fused into the layer above)
  for (int l = shape.num_layers() - 1; l >= 0; --l) {
    const auto li = static_cast<std::size_t>(l);
    MatrixView<T> d = workspace_rows(ws.delta[li], row, n);
    if (!delta_ready) {
      activation_backward(shape.activations[li], workspace_rows(std::as_const(ws.out[li]), row, n),
                          d);
    }
    delta_ready = false;
    const ConstMatrixView<T> dz = workspace_rows(std::as_const(ws.delta[li]), row, n);
    const ConstMatrixView<T> in =
        l == 0 ? ConstMatrixView<T>(x.data(), n, x.cols(), Eigen::OuterStride<>(x.outerStride()))
               : workspace_rows(std::as_const(ws.out[li - 1]), row, n);
    if (param_grad != nullptr) {
      const int in_size = shape.sizes[li];
      const int out_size = shape.sizes[li + 1];
      T* g = param_grad + param_offset(shape, l);
      Eigen::Map<Matrix<T>>(g, in_size, out_size).noalias() = in.transpose() * dz;
      Eigen::Map<Eigen::Matrix<T, 1, Eigen::Dynamic>>(
          g + static_cast<std::int64_t>(in_size) * out_size, out_size) = dz.colwise().sum();
    }
    const auto w = weight(shape, params, l);
    if (l > 0 && shape.sizes[li + 1] == 1 && n >= 2 && 1 + n + shape.sizes[li] >= 20) {
      MatrixView<T> d_below = workspace_rows(ws.delta[li - 1], row, n);
      outer_product_backward(shape.activations[li - 1], dz.data(), w.data(),
                             workspace_rows(std::as_const(ws.out[li - 1]), row, n), d_below);
      delta_ready = true;
    } else if (l > 0) {
      workspace_rows(ws.delta[li - 1], row, n).noalias() = dz * w.transpose();
    } else if (input_grad != nullptr) {
      input_grad->noalias() = dz * w.middleRows(input_col, input_grad->cols()).transpose();
    }
  }
}

std::int64_t forward_flops(const MlpShape& shape, std::int64_t samples) {
  std::int64_t macs = 0;
  for (int l = 0; l < shape.num_layers(); ++l) {
    macs += static_cast<std::int64_t>(shape.sizes[static_cast<std::size_t>(l)]) *
            shape.sizes[static_cast<std::size_t>(l) + 1];
  }
  return 2 * macs * samples;
}

std::int64_t backward_flops(const MlpShape& shape, std::int64_t samples) {
  std::int64_t macs = 0;
  for (int l = 0; l < shape.num_layers(); ++l) {
    const std::int64_t w = static_cast<std::int64_t>(shape.sizes[static_cast<std::size_t>(l)]) *
                           shape.sizes[static_cast<std::size_t>(l) + 1];
    macs += l == 0 ? w : 2 * w;
  }
  return 2 * macs * samples;
}

void init_params(const MlpShape& shape, std::uint64_t seed, std::uint32_t net_id,
                 float final_layer_range, float* params) {
  rng::Lane lane(seed, rng::Stream::net_init, net_id);
  for (int l = 0; l < shape.num_layers(); ++l) {
    const int in = shape.sizes[static_cast<std::size_t>(l)];
    const float range =
        l + 1 == shape.num_layers() ? final_layer_range : 1.0F / std::sqrt(static_cast<float>(in));
    float* p = params + param_offset(shape, l);
    const std::int64_t count = layer_param_count(shape, l);
    for (std::int64_t k = 0; k < count; ++k) p[k] = lane.next_uniform(-range, range);
  }
}

MlpShape make_shape(int in, const std::vector<int>& hidden, int out, Activation hidden_activation,
                    Activation output_activation) {
  MlpShape shape;
  shape.sizes.push_back(in);
  for (int h : hidden) {
    shape.sizes.push_back(h);
    shape.activations.push_back(hidden_activation);
  }
  shape.sizes.push_back(out);
  shape.activations.push_back(output_activation);
  validate(shape);
  return shape;
}

#define FORMATION_NN_INSTANTIATE(T)                                                               \
  template MlpWorkspace<T> make_workspace<T>(const MlpShape&, int, bool);                         \
  template void layer_forward<T>(const MlpShape&, const T*, int, const ConstMatrixView<T>&,       \
                                 MatrixView<T>);                                                  \
  template void mlp_forward<T>(const MlpShape&, const T*, const ConstMatrixView<T>&,              \
                               MlpWorkspace<T>&, std::int64_t);                                   \
  template void mlp_backward<T>(const MlpShape&, const T*, const ConstMatrixView<T>&,             \
                                MlpWorkspace<T>&, std::int64_t, std::int64_t, T*, MatrixView<T>*, \
                                int);
FORMATION_NN_INSTANTIATE(float)
FORMATION_NN_INSTANTIATE(double)
#undef FORMATION_NN_INSTANTIATE

}  // namespace formation::nn
