#include "formation/lib/nn/mlp.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <type_traits>
#include <utility>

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

// dZ = dY * act'(Z), computed from the stored output Y = act(Z) in place: the derivatives of
// formation/core/mlp_kernels.h (relu: y > 0 ? d : +0; tanh: d (1 - y y)), elementwise.
template <class T>
void activation_backward(Activation activation, const ConstMatrixView<T>& y, MatrixView<T>& d) {
  if (activation == Activation::linear) return;
  for (Eigen::Index c = 0; c < d.cols(); ++c) {
    const T* yc = y.data() + c * y.outerStride();
    T* dc = d.data() + c * d.outerStride();
    if (activation == Activation::relu) {
      for (Eigen::Index k = 0; k < d.rows(); ++k) dc[k] = yc[k] > T(0) ? dc[k] : T(0);
    } else {
      for (Eigen::Index k = 0; k < d.rows(); ++k) dc[k] = dc[k] * (T(1) - yc[k] * yc[k]);
    }
  }
}

}  // namespace

template <class T>
MlpWorkspace<T> make_workspace(const MlpShape& shape, int max_rows, bool with_backward,
                               KernelIsa isa) {
  validate(shape);
  if (max_rows < 1) throw std::invalid_argument("mlp workspace: max_rows must be >= 1");
  MlpWorkspace<T> ws;
  ws.max_rows = max_rows;
  ws.kernels = &mlp_kernels(isa);
  for (int l = 0; l < shape.num_layers(); ++l) {
    const int out = shape.sizes[static_cast<std::size_t>(l) + 1];
    ws.out.emplace_back(Matrix<T>::Zero(max_rows, out));
    // Float keeps the hidden layers' gradients row-major (below), the output layer's only here.
    const bool kept = std::is_same_v<T, double> || l + 1 == shape.num_layers();
    if (with_backward) ws.delta.emplace_back(kept ? Matrix<T>::Zero(max_rows, out) : Matrix<T>());
  }
  if (with_backward && std::is_same_v<T, float>) {
    int widest = 0;
    for (int size : shape.sizes) widest = std::max(widest, size);
    ws.input_ld = row_major_ld(widest);
    ws.delta_ld = row_major_ld(widest);
    const auto n = static_cast<std::size_t>(max_rows) * static_cast<std::size_t>(ws.input_ld);
    ws.input_rm.assign(n, T(0));
    for (std::vector<T>& d : ws.delta_rm) d.assign(n, T(0));
  }
  return ws;
}

namespace {

// The double forward of one layer (the gradient checks' reference math).
void layer_forward_double(const MlpShape& shape, const double* params, int layer,
                          const ConstMatrixView<double>& x, MatrixView<double> y) {
  y.noalias() = x * weight(shape, params, layer);
  y.rowwise() += bias(shape, params, layer);
  switch (shape.activations[static_cast<std::size_t>(layer)]) {
    case Activation::linear:
      break;
    case Activation::relu:
      y = y.cwiseMax(0.0);
      break;
    case Activation::tanh:
      y = y.array().tanh();
      break;
  }
}

void mlp_backward_double(const MlpShape& shape, const double* params,
                         const ConstMatrixView<double>& x, MlpWorkspace<double>& ws,
                         std::int64_t row, std::int64_t n, double* param_grad,
                         MatrixView<double>* input_grad, int input_col) {
  for (int l = shape.num_layers() - 1; l >= 0; --l) {
    const auto li = static_cast<std::size_t>(l);
    MatrixView<double> d = workspace_rows(ws.delta[li], row, n);
    activation_backward(shape.activations[li], workspace_rows(std::as_const(ws.out[li]), row, n),
                        d);
    const ConstMatrixView<double> dz = workspace_rows(std::as_const(ws.delta[li]), row, n);
    const ConstMatrixView<double> in =
        l == 0
            ? ConstMatrixView<double>(x.data(), n, x.cols(), Eigen::OuterStride<>(x.outerStride()))
            : workspace_rows(std::as_const(ws.out[li - 1]), row, n);
    if (param_grad != nullptr) {
      const int in_size = shape.sizes[li];
      const int out_size = shape.sizes[li + 1];
      double* g = param_grad + param_offset(shape, l);
      Eigen::Map<Matrix<double>>(g, in_size, out_size).noalias() = in.transpose() * dz;
      Eigen::Map<Eigen::Matrix<double, 1, Eigen::Dynamic>>(
          g + static_cast<std::int64_t>(in_size) * out_size, out_size) = dz.colwise().sum();
    }
    const auto w = weight(shape, params, l);
    if (l > 0) {
      workspace_rows(ws.delta[li - 1], row, n).noalias() = dz * w.transpose();
    } else if (input_grad != nullptr) {
      input_grad->noalias() = dz * w.middleRows(input_col, input_grad->cols()).transpose();
    }
  }
}

// The float backward through the kernels (mlp_kernels.h): the gradient dLoss/dZ of each layer is
// kept row-major (what the weight- and input-gradient kernels read), starting from the caller's
// column-major dLoss/dOutput; each layer's input is copied row-major once, and serves both its
// weight gradient and the activation derivative of the layer below.
void mlp_backward_float(const MlpShape& shape, const float* params, const ConstMatrixView<float>& x,
                        MlpWorkspace<float>& ws, std::int64_t row, std::int64_t n,
                        float* param_grad, MatrixView<float>* input_grad, int input_col) {
  const MlpKernels& k = *ws.kernels;
  const int top = shape.num_layers() - 1;
  const auto ti = static_cast<std::size_t>(top);
  MatrixView<float> d_top = workspace_rows(ws.delta[ti], row, n);
  activation_backward(shape.activations[ti], workspace_rows(std::as_const(ws.out[ti]), row, n),
                      d_top);
  const std::int64_t dld = ws.delta_ld;
  const std::int64_t xld = ws.input_ld;
  float* x_rm = ws.input_rm.data() + row * xld;
  const auto delta_of = [&](int l) {
    return ws.delta_rm[static_cast<std::size_t>(l) % 2].data() + row * dld;
  };
  k.to_row_major(n, shape.sizes[ti + 1], d_top.data(), n, delta_of(top), dld);
  for (int l = top; l >= 0; --l) {
    const auto li = static_cast<std::size_t>(l);
    const int in = shape.sizes[li];
    const int out = shape.sizes[li + 1];
    const float* w = params + param_offset(shape, l);
    const float* d = delta_of(l);
    const bool below_has_activation = l > 0 && shape.activations[li - 1] != Activation::linear;
    if (param_grad != nullptr || below_has_activation) {
      if (l == 0) {
        k.to_row_major(n, in, x.data(), x.outerStride(), x_rm, xld);
      } else {
        k.to_row_major(n, in, ws.out[li - 1].data() + row * in, n, x_rm, xld);
      }
    }
    if (param_grad != nullptr) {
      float* g = param_grad + param_offset(shape, l);
      k.weight_grad(n, in, out, x_rm, xld, d, dld, g, g + static_cast<std::int64_t>(in) * out);
    }
    if (l > 0) {
      k.input_grad(n, in, out, d, dld, w, 0, in, x_rm, xld, shape.activations[li - 1],
                   delta_of(l - 1), dld);
    } else if (input_grad != nullptr) {
      // Row-major into the free input copy, then into the caller's column-major view.
      const auto cols = static_cast<int>(input_grad->cols());
      k.input_grad(n, in, out, d, dld, w, input_col, cols, nullptr, 0, Activation::linear, x_rm,
                   xld);
      for (int c = 0; c < cols; ++c) {
        float* to = input_grad->data() + c * input_grad->outerStride();
        for (std::int64_t r = 0; r < n; ++r) to[r] = x_rm[r * xld + c];
      }
    }
  }
}

}  // namespace

template <class T>
void mlp_forward(const MlpShape& shape, const T* params, const ConstMatrixView<T>& x,
                 MlpWorkspace<T>& ws, std::int64_t row) {
  const std::int64_t n = x.rows();
  for (int l = 0; l < shape.num_layers(); ++l) {
    const auto li = static_cast<std::size_t>(l);
    MatrixView<T> y = workspace_rows(ws.out[li], row, n);
    const ConstMatrixView<T> in =
        l == 0 ? x : workspace_rows(std::as_const(ws.out[li - 1]), row, n);
    if constexpr (std::is_same_v<T, float>) {
      forward_layer(*ws.kernels, shape, params, l, n, in.data(), in.outerStride(), y.data(), n);
    } else {
      layer_forward_double(shape, params, l, in, y);
    }
  }
}

template <class T>
void mlp_backward(const MlpShape& shape, const T* params, const ConstMatrixView<T>& x,
                  MlpWorkspace<T>& ws, std::int64_t row, std::int64_t n, T* param_grad,
                  MatrixView<T>* input_grad, int input_col) {
  if constexpr (std::is_same_v<T, float>) {
    mlp_backward_float(shape, params, x, ws, row, n, param_grad, input_grad, input_col);
  } else {
    mlp_backward_double(shape, params, x, ws, row, n, param_grad, input_grad, input_col);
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
  template MlpWorkspace<T> make_workspace<T>(const MlpShape&, int, bool, KernelIsa);              \
  template void mlp_forward<T>(const MlpShape&, const T*, const ConstMatrixView<T>&,              \
                               MlpWorkspace<T>&, std::int64_t);                                   \
  template void mlp_backward<T>(const MlpShape&, const T*, const ConstMatrixView<T>&,             \
                                MlpWorkspace<T>&, std::int64_t, std::int64_t, T*, MatrixView<T>*, \
                                int);
FORMATION_NN_INSTANTIATE(float)
FORMATION_NN_INSTANTIATE(double)
#undef FORMATION_NN_INSTANTIATE

}  // namespace formation::nn
