#include "formation/lib/nn/adam.h"

#include <cmath>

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
                             std::int64_t n, float grad_scale, float* target, float tau) {
  const auto [step_size, inv_sqrt_correction2] = advance_step(config, state);
  const float b1 = config.beta1;
  const float b2 = config.beta2;
  const float one_minus_b1 = 1.0F - b1;
  const float one_minus_b2 = 1.0F - b2;
  const float eps = config.eps;
  const float keep = 1.0F - tau;
  float* m = state.m.data();
  float* v = state.v.data();
  for (std::int64_t k = 0; k < n; ++k) {
    const float g = grad[k] * grad_scale;
    grad[k] = g;
    const float mk = b1 * m[k] + one_minus_b1 * g;
    const float vk = b2 * v[k] + one_minus_b2 * (g * g);
    m[k] = mk;
    v[k] = vk;
    const float denom = std::sqrt(vk) * inv_sqrt_correction2 + eps;
    const float p = params[k] - step_size * (mk / denom);
    params[k] = p;
    target[k] = keep * target[k] + tau * p;
  }
}

float clip_scale(double norm, double max_norm) {
  return max_norm > 0.0 && norm > max_norm ? static_cast<float>(max_norm / norm) : 1.0F;
}

double clip_grad_norm(float* grad, std::int64_t n, double max_norm) {
  double sum = 0.0;
  for (std::int64_t k = 0; k < n; ++k) {
    const auto g = static_cast<double>(grad[k]);
    sum += g * g;
  }
  const double norm = std::sqrt(sum);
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
