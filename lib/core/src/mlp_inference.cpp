#include "formation/core/mlp_inference.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace formation {

MlpInference::MlpInference(MlpShape shape, std::vector<float> params, int max_batch, KernelIsa isa)
    : kernels_(&mlp_kernels(isa)),
      shape_(std::move(shape)),
      params_(std::move(params)),
      max_batch_(max_batch),
      max_width_(0) {
  validate(shape_);
  if (static_cast<std::int64_t>(params_.size()) != param_count(shape_)) {
    throw std::invalid_argument("mlp: " + std::to_string(params_.size()) +
                                " parameters for a shape that needs " +
                                std::to_string(param_count(shape_)));
  }
  if (max_batch < 1 || max_batch > 1'000'000) {
    throw std::invalid_argument("mlp: max_batch " + std::to_string(max_batch) +
                                " is outside the valid range 1..1000000");
  }
  for (std::size_t l = 1; l < shape_.sizes.size(); ++l) {
    max_width_ = std::max(max_width_, shape_.sizes[l]);
  }
  const auto n = static_cast<std::size_t>(max_batch_) * static_cast<std::size_t>(max_width_);
  buffer_a_.assign(n, 0.0F);
  buffer_b_.assign(n, 0.0F);
}

Eigen::Map<const Eigen::MatrixXf> MlpInference::forward(
    const Eigen::Ref<const Eigen::MatrixXf>& x) {
  const auto batch = static_cast<int>(x.rows());
  if (batch < 1 || batch > max_batch_ || x.cols() != input_size()) {
    throw std::invalid_argument(
        "mlp: input is " + std::to_string(x.rows()) + "x" + std::to_string(x.cols()) +
        ", expected 1.." + std::to_string(max_batch_) + " rows of " + std::to_string(input_size()));
  }
  float* out = buffer_a_.data();
  float* spare = buffer_b_.data();
  const int layers = shape_.num_layers();
  for (int l = 0; l < layers; ++l) {
    if (l == 0) {
      forward_layer(*kernels_, shape_, params_.data(), l, batch, x.data(), x.outerStride(), out,
                    batch);
    } else {
      forward_layer(*kernels_, shape_, params_.data(), l, batch, spare, batch, out, batch);
    }
    std::swap(out, spare);
  }
  // After the swap the last output is in `spare`.
  return Eigen::Map<const Eigen::MatrixXf>(spare, batch, output_size());
}

void MlpInference::forward_one(std::span<const float> x, std::span<float> out) {
  if (static_cast<int>(x.size()) != input_size() || static_cast<int>(out.size()) != output_size()) {
    throw std::invalid_argument("mlp: forward_one got " + std::to_string(x.size()) +
                                " inputs and " + std::to_string(out.size()) +
                                " outputs, expected " + std::to_string(input_size()) + " and " +
                                std::to_string(output_size()));
  }
  const Eigen::Map<const Eigen::MatrixXf> xm(x.data(), 1, input_size());
  const Eigen::Map<const Eigen::MatrixXf> y = forward(xm);
  std::copy_n(y.data(), out.size(), out.data());
}

void MlpInference::set_params(std::span<const float> params) {
  if (params.size() != params_.size()) {
    throw std::invalid_argument("mlp: set_params got " + std::to_string(params.size()) +
                                " parameters, expected " + std::to_string(params_.size()));
  }
  std::copy(params.begin(), params.end(), params_.begin());
}

}  // namespace formation
