// Optimizer pieces over one flat parameter vector: Adam with bias correction, global
// gradient-norm clipping and Polyak averaging. Each has one fixed order of operations per element
// (and the norm's sum of squares the fixed order of core/optimizer_kernels.h), so it has the same
// bits on any thread count and kernel path (parallelism is over networks, not inside one).
#pragma once

#include <cstdint>
#include <vector>

#include "formation/core/kernel_isa.h"

namespace formation::nn {

struct AdamConfig {
  float lr = 1e-2F;
  float beta1 = 0.9F;
  float beta2 = 0.999F;
  float eps = 1e-8F;
};

// Moments and the running powers beta^t (kept by multiplication, not pow(), so the bias
// correction is exact to reproduce from a checkpoint).
struct AdamState {
  std::vector<float> m;
  std::vector<float> v;
  std::int64_t step = 0;
  double beta1_power = 1.0;
  double beta2_power = 1.0;
};

AdamState make_adam_state(std::int64_t num_params);

// One step, PyTorch's formulation:
//   m = b1 m + (1 - b1) g;  v = b2 v + (1 - b2) g^2;
//   p -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)
void adam_step(const AdamConfig& config, AdamState& state, float* params, const float* grad,
               std::int64_t n);

// Scales grad so its Euclidean norm is at most max_norm (no-op if max_norm <= 0). The norm is the
// square root of the double sum of squares of OptimizerKernels::sum_rows_and_squares (16 partial
// sums by index mod 16, core/optimizer_kernels.h). Returns the norm before clipping.
double clip_grad_norm(float* grad, std::int64_t n, double max_norm);

// The factor clip_grad_norm scales by for a gradient of Euclidean norm `norm`: 1 if max_norm <= 0
// or norm <= max_norm, else max_norm / norm.
float clip_scale(double norm, double max_norm);

// clip_grad_norm's scaling by grad_scale (in place), adam_step and polyak_update(target, params)
// fused into one pass over the parameters on kernel path `isa` (OptimizerKernels::adam_polyak),
// with the same bits as the three calls in turn on every path.
void scaled_adam_polyak_step(const AdamConfig& config, AdamState& state, float* params, float* grad,
                             std::int64_t n, float grad_scale, float* target, float tau,
                             KernelIsa isa);

// target = (1 - tau) target + tau source, element by element.
void polyak_update(float* target, const float* source, std::int64_t n, float tau);

}  // namespace formation::nn
