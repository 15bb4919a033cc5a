// The bodies of the optimizer kernels (optimizer_kernels.h), included once by each
// optimizer_kernels_<isa>.cpp, which defines FORMATION_OPTIMIZER_WIDTH (floats per vector: 4 for
// SSE2, 8 for AVX2, 16 for AVX-512) before the include and then
// FORMATION_OPTIMIZER_DEFINE_ENTRY_POINTS(isa).
//
// Why every ISA computes the same bits: each element (and each of the 16 partial sums of
// squares) is one lane or one scalar in a tail, and gets the operations optimizer_kernels.h
// states in that order; the vectors are GCC/Clang vector extensions, whose + - * / round each
// lane as the scalar operation does, and the vector square root is the instruction set's
// correctly rounded one; no contraction (-mno-fma -ffp-contract=off), no fast-math flag.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>

#if defined(__SSE2__)
#include <immintrin.h>
#endif

#include "formation/core/optimizer_kernels.h"

namespace formation::detail {
namespace {  // internal linkage: an ISA's translation unit exports its entry points only

constexpr int W = FORMATION_OPTIMIZER_WIDTH;
using vf = float __attribute__((vector_size(4 * W)));
// The 16 partial sums of squares and the 16 floats they take per step (as many vectors of the
// ISA as that needs; only ever local variables, never passed, so no ABI depends on them).
using vf16 = float __attribute__((vector_size(64)));
using vd16 = double __attribute__((vector_size(128)));

inline vf load(const float* p) {
  vf v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store(float* p, vf v) { std::memcpy(p, &v, sizeof v); }
// {s, s, ..., s}: a broadcast (0 + s would turn -0 into +0).
inline vf splat(float s) {
  return [s]<int... J>(std::integer_sequence<int, J...>) { return vf{((void)J, s)...}; }
  (std::make_integer_sequence<int, W>{});
}
// The correctly rounded square root of every lane.
inline vf sqrt(vf x) {
#if FORMATION_OPTIMIZER_WIDTH == 16 && defined(__AVX512F__)
  // The zero-masked form with every lane selected: _mm512_sqrt_ps trips GCC 12's
  // -Wmaybe-uninitialized on its undefined pass-through operand.
  return reinterpret_cast<vf>(_mm512_maskz_sqrt_ps(0xFFFF, reinterpret_cast<__m512>(x)));
#elif FORMATION_OPTIMIZER_WIDTH == 8 && defined(__AVX__)
  return reinterpret_cast<vf>(_mm256_sqrt_ps(reinterpret_cast<__m256>(x)));
#elif FORMATION_OPTIMIZER_WIDTH == 4 && defined(__SSE2__)
  return reinterpret_cast<vf>(_mm_sqrt_ps(reinterpret_cast<__m128>(x)));
#else
  vf r;
  for (int j = 0; j < W; ++j) r[j] = std::sqrt(x[j]);
  return r;
#endif
}

// ---- block sum and sum of squares -----------------------------------------------------------

// out[i] = left[i] + right[i], i < len; left may be out.
inline void add(const float* left, const float* right, float* out, std::int64_t len) {
  std::int64_t i = 0;
  for (; i + W <= len; i += W) store(out + i, load(left + i) + load(right + i));
  for (; i < len; ++i) out[i] = left[i] + right[i];
}

// The chunk of elements the tree runs over at a time, and the most levels below the root it has
// (num_rows < 2^32): one scratch chunk per level.
constexpr std::int64_t chunk = 256;
constexpr int max_depth = 32;

// Where the tree value of rows [begin, end) of a chunk of len elements is: a row itself (a single
// row: no copy, no write) or `out`. The left subtree computes into `out` as well and the right
// one into scratch[depth] (the level below uses the next chunk of scratch), so only the root's
// `out`, row 0, is a row that is written: the other rows are read once, and the partial sums
// stay in the same few L1 lines.
const float* tree_value(const float* rows, std::int64_t stride, std::int64_t begin,
                        std::int64_t end, std::int64_t len, float* out, float* scratch) {
  if (end - begin == 1) return rows + begin * stride;
  const std::int64_t mid = begin + (end - begin) / 2;
  const float* left = tree_value(rows, stride, begin, mid, len, out, scratch + chunk);
  const float* right = tree_value(rows, stride, mid, end, len, scratch, scratch + chunk);
  add(left, right, out, len);
  return out;
}

inline double sum_rows_and_squares_body(float* rows, std::int64_t n, std::int64_t stride,
                                        std::int64_t num_rows) {
  // A chunk is a multiple of 16, so element k is in partial sum k mod 16.
  static_assert(chunk % 16 == 0);
  alignas(64) float scratch[max_depth * chunk];
  vd16 squares{};  // +0
  for (std::int64_t k0 = 0; k0 < n; k0 += chunk) {
    const std::int64_t len = std::min(chunk, n - k0);
    const float* g = tree_value(rows + k0, stride, 0, num_rows, len, rows + k0, scratch);
    std::int64_t i = 0;
    for (; i + 16 <= len; i += 16) {
      vf16 x;
      std::memcpy(&x, g + i, sizeof x);
      const vd16 d = __builtin_convertvector(x, vd16);
      squares = squares + d * d;
    }
    for (; i < len; ++i) {
      const auto d = static_cast<double>(g[i]);
      squares[i % 16] = squares[i % 16] + d * d;
    }
  }
  double s[16];
  for (int j = 0; j < 16; ++j) s[j] = squares[j];
  for (int width = 1; width < 16; width *= 2) {
    for (int j = 0; j < 16; j += 2 * width) s[j] = s[j] + s[j + width];
  }
  return s[0];
}

// ---- Adam + Polyak --------------------------------------------------------------------------

inline void adam_polyak_body(std::int64_t n, float* params, float* grad, float* m, float* v,
                             float* target, const AdamPolyakStep& s) {
  const vf grad_scale = splat(s.grad_scale);
  const vf beta1 = splat(s.beta1);
  const vf beta2 = splat(s.beta2);
  const vf one_minus_beta1 = splat(s.one_minus_beta1);
  const vf one_minus_beta2 = splat(s.one_minus_beta2);
  const vf step_size = splat(s.step_size);
  const vf inv_sqrt_correction2 = splat(s.inv_sqrt_correction2);
  const vf eps = splat(s.eps);
  const vf tau = splat(s.tau);
  const vf keep = splat(s.keep);
  std::int64_t k = 0;
  for (; k + W <= n; k += W) {
    const vf g = load(grad + k) * grad_scale;
    store(grad + k, g);
    const vf mk = beta1 * load(m + k) + one_minus_beta1 * g;
    const vf vk = beta2 * load(v + k) + one_minus_beta2 * (g * g);
    store(m + k, mk);
    store(v + k, vk);
    const vf denom = sqrt(vk) * inv_sqrt_correction2 + eps;
    const vf p = load(params + k) - step_size * (mk / denom);
    store(params + k, p);
    store(target + k, keep * load(target + k) + tau * p);
  }
  for (; k < n; ++k) {
    const float g = grad[k] * s.grad_scale;
    grad[k] = g;
    const float mk = s.beta1 * m[k] + s.one_minus_beta1 * g;
    const float vk = s.beta2 * v[k] + s.one_minus_beta2 * (g * g);
    m[k] = mk;
    v[k] = vk;
    const float denom = std::sqrt(vk) * s.inv_sqrt_correction2 + s.eps;
    const float p = params[k] - s.step_size * (mk / denom);
    params[k] = p;
    target[k] = s.keep * target[k] + s.tau * p;
  }
}

}  // namespace
}  // namespace formation::detail

// The entry points of one ISA: [[gnu::flatten]] inlines everything they call, so that no
// out-of-line copy of a shared inline function compiled for this ISA can be the one the linker
// keeps for the other paths (tests/envs/check_kernel_symbols).
#define FORMATION_OPTIMIZER_DEFINE_ENTRY_POINTS(isa)                                            \
  namespace formation::detail {                                                                 \
  [[gnu::flatten]] double optimizer_sum_rows_and_squares_##isa(float* rows, std::int64_t n,     \
                                                               std::int64_t stride,             \
                                                               std::int64_t num_rows) {         \
    return sum_rows_and_squares_body(rows, n, stride, num_rows);                                \
  }                                                                                             \
  [[gnu::flatten]] void optimizer_adam_polyak_##isa(std::int64_t n, float* params, float* grad, \
                                                    float* m, float* v, float* target,          \
                                                    const AdamPolyakStep& step) {               \
    adam_polyak_body(n, params, grad, m, v, target, step);                                      \
  }                                                                                             \
  }
