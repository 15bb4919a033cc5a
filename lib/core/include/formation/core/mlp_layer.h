// One MLP layer, forward: the single definition that training (formation::lib), the actor export
// checks and inference on the robots (mlp_inference.h) all call, so that the same parameters and
// the same input batch give the same bits everywhere.
//
// The convention (keep it; bit-equality between learner and robot depends on it):
//   W = Eigen::Map<const Eigen::MatrixXf>(params, in, out)          (column-major, in x out)
//   b = Eigen::Map<const Eigen::VectorXf>(params + in*out, out)
//   Y.noalias() = X * W;            X is batch x in, samples are rows
//   Y.rowwise() += b.transpose();
//   relu: Y = Y.cwiseMax(0);   tanh: Y = Y.array().tanh();   linear: nothing
// in that order, with no fused or reordered variant. The parameter layout is mlp_shape.h's.
//
// Bits are promised for the same batch (row count): Eigen picks its product kernel from the
// shapes at run time (a 1-row X goes through its matrix-vector kernel, small products through a
// coefficient loop), so row k of a 1024-row forward need not equal a 1-row forward of that row.
// docs/io.md ("MLP forward") says how large the difference is.
//
// X and Y bind through Eigen::Ref with an outer stride, so column blocks of a column-major matrix
// (for example the observation columns of a minibatch) are used in place. Passing an expression
// that Ref<const MatrixXf> cannot bind directly (a transpose, a row-major matrix, a product)
// makes Eigen evaluate it into a temporary: that allocates. Y must not alias X.
#pragma once

#include <Eigen/Core>

#include "formation/core/mlp_shape.h"

namespace formation {

// Y = X W + 1 b^T for the layer whose parameters start at `layer_params`.
inline void mlp_layer_affine(const Eigen::Ref<const Eigen::MatrixXf>& x, const float* layer_params,
                             int in, int out, Eigen::Ref<Eigen::MatrixXf> y) {
  const Eigen::Map<const Eigen::MatrixXf> w(layer_params, in, out);
  const Eigen::Map<const Eigen::VectorXf> b(layer_params + static_cast<std::ptrdiff_t>(in) * out,
                                            out);
  y.noalias() = x * w;
  y.rowwise() += b.transpose();
}

// Applies the activation in place.
inline void mlp_layer_activate(Activation activation, Eigen::Ref<Eigen::MatrixXf> y) {
  switch (activation) {
    case Activation::relu:
      y = y.cwiseMax(0.0F);
      break;
    case Activation::tanh:
      y = y.array().tanh().matrix();
      break;
    case Activation::linear:
      break;
  }
}

// Y = act(X W + 1 b^T): affine then activation.
inline void mlp_forward_layer(const Eigen::Ref<const Eigen::MatrixXf>& x, const float* layer_params,
                              int in, int out, Activation activation,
                              Eigen::Ref<Eigen::MatrixXf> y) {
  mlp_layer_affine(x, layer_params, in, out, y);
  mlp_layer_activate(activation, y);
}

// Layer `layer` of `shape` over the flat parameter vector `params` (param_count(shape) floats).
inline void mlp_forward_layer(const MlpShape& shape, const float* params, int layer,
                              const Eigen::Ref<const Eigen::MatrixXf>& x,
                              Eigen::Ref<Eigen::MatrixXf> y) {
  const auto l = static_cast<std::size_t>(layer);
  mlp_forward_layer(x, params + param_offset(shape, layer), shape.sizes[l], shape.sizes[l + 1],
                    shape.activations[l], y);
}

}  // namespace formation
