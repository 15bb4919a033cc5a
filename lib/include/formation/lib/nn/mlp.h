// Batched multilayer perceptron math over the flat parameter layout of formation/core/mlp_shape.h.
//
// Samples are rows. A network is an MlpShape plus one flat parameter vector; layer l's weights
// are the (in x out) column-major matrix at param_offset(shape, l) followed by its bias. The
// functions here work on a block of rows [row, row + n) of a minibatch: the caller cuts the
// minibatch into fixed-size blocks (the block size is a configuration value, never derived from
// the thread count), runs one block per task, lets each block write its weight gradient into its
// own row of a (num_blocks x num_params) buffer and sums the rows with par::tree_reduce_rows. So
// gradients have the same bits on any thread count.
//
// The float functions run the matrix-product kernels of formation/core/mlp_kernels.h (the
// workspace names the instruction set), whose summation order is fixed by the shapes: the bits
// do not depend on the vector width, the thread count or how many rows a call gets. The double
// instantiation is the same math on Eigen, for the finite-difference gradient checks; float and
// double are instantiated in lib/src/nn/mlp.cpp.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <vector>

#include "formation/core/kernel_isa.h"
#include "formation/core/mlp_kernels.h"
#include "formation/core/mlp_shape.h"

namespace formation::nn {

template <class T>
using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;  // column-major
// A (rows x cols) column-major view with any leading dimension: a block of rows of a batch
// matrix, or one agent's slice of an environment's SoA observation array.
template <class T>
using ConstMatrixView = Eigen::Map<const Matrix<T>, 0, Eigen::OuterStride<>>;
template <class T>
using MatrixView = Eigen::Map<Matrix<T>, 0, Eigen::OuterStride<>>;

// Rows [row, row + n) of a column-major matrix whose columns are `ld` apart.
template <class T>
ConstMatrixView<T> const_rows(const T* data, std::int64_t ld, std::int64_t row, std::int64_t n,
                              std::int64_t cols) {
  return ConstMatrixView<T>(data + row, n, cols, Eigen::OuterStride<>(ld));
}
template <class T>
MatrixView<T> rows(T* data, std::int64_t ld, std::int64_t row, std::int64_t n, std::int64_t cols) {
  return MatrixView<T>(data + row, n, cols, Eigen::OuterStride<>(ld));
}
template <class T>
ConstMatrixView<T> const_rows(const Matrix<T>& m, std::int64_t row, std::int64_t n) {
  return const_rows(m.data(), m.rows(), row, n, m.cols());
}
template <class T>
MatrixView<T> rows(Matrix<T>& m, std::int64_t row, std::int64_t n) {
  return rows(m.data(), m.rows(), row, n, m.cols());
}

// Activations (and, for training, their gradients) of every layer for up to max_rows samples.
// Allocated once; blocks of rows are used by independent tasks. Storage is block-major: rows
// [row, row + n) of a layer are one contiguous (n x width) column-major matrix at offset
// row * width, so a block touches one dense piece of memory. Read a block back with the same
// (row, n) it was written with.
template <class T>
struct MlpWorkspace {
  int max_rows = 0;
  const MlpKernels* kernels = nullptr;  // float: the instruction set's kernels
  std::vector<Matrix<T>> out;  // out[l]: storage for max_rows x sizes[l+1], output of layer l
  // delta[l]: like out[l]; none if forward-only. Float holds only the last one (the caller's
  // dLoss/dOutput; the others are 0 x 0); double keeps every layer's gradient here.
  std::vector<Matrix<T>> delta;
  // Float backward: the padded row-major copies the gradient kernels read (mlp_kernels.h), rows
  // [row, row + n) at row * ld: a layer's input, and the gradients dLoss/dZ of two adjacent
  // layers in turn.
  std::vector<T> input_rm;
  std::int64_t input_ld = 0;
  std::array<std::vector<T>, 2> delta_rm;
  std::int64_t delta_ld = 0;
};

// The block of rows [row, row + n) of one workspace matrix (see MlpWorkspace).
template <class T>
ConstMatrixView<T> workspace_rows(const Matrix<T>& m, std::int64_t row, std::int64_t n) {
  return ConstMatrixView<T>(m.data() + row * m.cols(), n, m.cols(), Eigen::OuterStride<>(n));
}
template <class T>
MatrixView<T> workspace_rows(Matrix<T>& m, std::int64_t row, std::int64_t n) {
  return MatrixView<T>(m.data() + row * m.cols(), n, m.cols(), Eigen::OuterStride<>(n));
}

// `isa` picks the float kernels (a path this CPU lacks throws std::invalid_argument).
template <class T>
MlpWorkspace<T> make_workspace(const MlpShape& shape, int max_rows, bool with_backward,
                               KernelIsa isa = KernelIsa::automatic);

// The output of the network for rows [row, row + n) after mlp_forward.
template <class T>
ConstMatrixView<T> output_rows(const MlpWorkspace<T>& ws, std::int64_t row, std::int64_t n) {
  return workspace_rows(ws.out.back(), row, n);
}
// Where the caller writes dLoss/dOutput for rows [row, row + n) before mlp_backward.
template <class T>
MatrixView<T> output_grad_rows(MlpWorkspace<T>& ws, std::int64_t row, std::int64_t n) {
  return workspace_rows(ws.delta.back(), row, n);
}

// Forward for the n rows of x (n x input_size), storing activations in rows [row, row + n) of ws.
// Float: the robots' MlpInference computes the same bits for any of these rows.
template <class T>
void mlp_forward(const MlpShape& shape, const T* params, const ConstMatrixView<T>& x,
                 MlpWorkspace<T>& ws, std::int64_t row);

// Backward for the rows [row, row + n) after mlp_forward on the same rows and x, with
// dLoss/dOutput in output_grad_rows(ws, row, n) (clobbered). Optional outputs:
//  - param_grad: overwritten with this block's gradient in the flat parameter layout;
//  - input_grad: overwritten with dLoss/dx for input columns [input_col, input_col +
//    input_grad->cols()) only (the critic's action columns in the actor update).
template <class T>
void mlp_backward(const MlpShape& shape, const T* params, const ConstMatrixView<T>& x,
                  MlpWorkspace<T>& ws, std::int64_t row, std::int64_t n, T* param_grad,
                  MatrixView<T>* input_grad = nullptr, int input_col = 0);

// FLOPs (2 per multiply-add) of the matrix products of one forward over `samples` rows, and of
// one backward with weight gradients (X^T dZ) and input gradients of every layer but the first.
std::int64_t forward_flops(const MlpShape& shape, std::int64_t samples);
std::int64_t backward_flops(const MlpShape& shape, std::int64_t samples);

// Seeded initialization from rng::Stream::net_init, index = net_id: every weight and bias
// uniform in +-1/sqrt(fan_in) (PyTorch's default for a linear layer), except the last layer,
// uniform in +-final_layer_range (small, so a fresh tanh actor is not saturated).
void init_params(const MlpShape& shape, std::uint64_t seed, std::uint32_t net_id,
                 float final_layer_range, float* params);

// Shape helper: {in, hidden..., out} with `hidden_activation` on hidden layers and
// `output_activation` on the last one.
MlpShape make_shape(int in, const std::vector<int>& hidden, int out, Activation hidden_activation,
                    Activation output_activation);

}  // namespace formation::nn
