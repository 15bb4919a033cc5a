#include "formation/lib/nn/adam.h"

#include <cmath>

#include "formation/core/optimizer_kernels.h"

namespace formation::nn {

AdamState make_adam_state(std::int64_t num_params) {
  AdamState state;
  state.m.assign(static_cast<std::size_t>(num_params), 0.0F);
  state.v.assign(static_cast<std::size_t>(num_params), 0.0F);
  return state;
}

namespace {

struct StepScalars {
  float step_size;             // lr / (1 - beta1^t)
  float inv_sqrt_correction2;  // 1 / sqrt(1 - beta2^t)
};

// Counts the step, advances the running beta powers (kept in the state, so a checkpoint
// reproduces the step exactly) and returns the bias corrections of this step.
StepScalars advance_step(const AdamConfig& config, AdamState& state) {
  state.step += 1;
  state.beta1_power *= static_cast<double>(config.beta1);
  state.beta2_power *= static_cast<double>(config.beta2);
  return {static_cast<float>(static_cast<double>(config.lr) / (1.0 - state.beta1_power)),
          static_cast<float>(1.0 / std::sqrt(1.0 - state.beta2_power))};
}

}  // namespace

void adam_step(const AdamConfig& config, AdamState& state, float* params, const float* grad,
               std::int64_t n) {
  const auto [step_size, inv_sqrt_correction2] = advance_step(config, state);
  const float b1 = config.beta1;
  const float b2 = config.beta2;
  const float one_minus_b1 = 1.0F - b1;
  const float one_minus_b2 = 1.0F - b2;
  float* m = state.m.data();
  float* v = state.v.data();
  for (std::int64_t k = 0; k < n; ++k) {
    const float g = grad[k];
    m[k] = b1 * m[k] + one_minus_b1 * g;
    v[k] = b2 * v[k] + one_minus_b2 * (g * g);
    const float denom = std::sqrt(v[k]) * inv_sqrt_correction2 + config.eps;
    params[k] -= step_size * (m[k] / denom);
  }
}

void scaled_adam_polyak_step(const AdamConfig& config, AdamState& state, float* params, float* grad,
                             std::int64_t n, float grad_scale, float* target, float tau,
                             KernelIsa isa) {
  const auto [step_size, inv_sqrt_correction2] = advance_step(config, state);
  AdamPolyakStep step{};
  step.grad_scale = grad_scale;
  step.beta1 = config.beta1;
  step.beta2 = config.beta2;
  step.one_minus_beta1 = 1.0F - config.beta1;
  step.one_minus_beta2 = 1.0F - config.beta2;
  step.step_size = step_size;
  step.inv_sqrt_correction2 = inv_sqrt_correction2;
  step.eps = config.eps;
  step.tau = tau;
  step.keep = 1.0F - tau;
  optimizer_kernels(isa).adam_polyak(n, params, grad, state.m.data(), state.v.data(), target, step);
}

float clip_scale(double norm, double max_norm) {
  return max_norm > 0.0 && norm > max_norm ? static_cast<float>(max_norm / norm) : 1.0F;
}

double clip_grad_norm(float* grad, std::int64_t n, double max_norm) {
  // One row: the sum leaves grad as it is.
  const double norm =
      std::sqrt(optimizer_kernels(KernelIsa::baseline).sum_rows_and_squares(grad, n, n, 1));
  if (max_norm > 0.0 && norm > max_norm) {
    const float scale = clip_scale(norm, max_norm);
    for (std::int64_t k = 0; k < n; ++k) grad[k] *= scale;
  }
  return norm;
}

void polyak_update(float* target, const float* source, std::int64_t n, float tau) {
  const float keep = 1.0F - tau;
  for (std::int64_t k = 0; k < n; ++k) target[k] = keep * target[k] + tau * source[k];
}

}  // namespace formation::nn
