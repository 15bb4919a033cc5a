// Forward-only MLP over a flat parameter vector (layout of mlp_shape.h): the actor on the robot
// and evaluation. Every layer goes through forward_layer (mlp_kernels.h), the kernels the
// learner's training forward and act() use, whose sums are fixed by the shapes: the same
// parameters give the same bits for a sample whether it comes alone (the robot, forward_one), in
// any batch, or in a training block, on every instruction set.
//
// Allocation-free after construction: two activation buffers of max_batch x (widest layer) are
// allocated once and used in turn. Not thread-safe: one MlpInference per thread.
#pragma once

#include <Eigen/Core>

#include <span>
#include <vector>

#include "formation/core/kernel_isa.h"
#include "formation/core/mlp_kernels.h"
#include "formation/core/mlp_shape.h"

namespace formation {

class MlpInference {
 public:
  // Validates the shape (validate(MlpShape)), params.size() == param_count(shape),
  // 1 <= max_batch <= 1'000'000 and the kernel path (the same bits on each); throws
  // std::invalid_argument naming the bad value.
  MlpInference(MlpShape shape, std::vector<float> params, int max_batch = 1,
               KernelIsa isa = KernelIsa::automatic);

  // x: batch x input_size (samples are rows), batch in 1..max_batch. Returns batch x output_size,
  // a view into internal storage valid until the next call.
  Eigen::Map<const Eigen::MatrixXf> forward(const Eigen::Ref<const Eigen::MatrixXf>& x);

  // Batch 1: x has input_size() floats, out receives output_size() floats. The robot's path.
  void forward_one(std::span<const float> x, std::span<float> out);

  // Replaces the parameters (same count) without reallocating.
  void set_params(std::span<const float> params);

  const MlpShape& shape() const { return shape_; }
  std::span<const float> params() const { return params_; }
  int input_size() const { return shape_.input_size(); }
  int output_size() const { return shape_.output_size(); }
  int max_batch() const { return max_batch_; }
  KernelIsa kernel_isa() const { return kernels_->isa; }

 private:
  const MlpKernels* kernels_;
  MlpShape shape_;
  std::vector<float> params_;
  int max_batch_;
  int max_width_;
  std::vector<float> buffer_a_;
  std::vector<float> buffer_b_;
};

}  // namespace formation
