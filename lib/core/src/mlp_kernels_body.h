// The bodies of the matrix-product kernels (mlp_kernels.h), included once by each
// mlp_kernels_<isa>.cpp, which defines FORMATION_MLP_WIDTH (floats per vector: 4 for SSE2, 8 for
// AVX2, 16 for AVX-512) before the include and then FORMATION_MLP_DEFINE_ENTRY_POINTS(isa), the
// four entry points of that ISA.
//
// Why every ISA computes the same bits: each output element is one accumulator lane (or one
// scalar in a tail), initialized and summed in the order mlp_kernels.h states, whatever the lane
// or the tile; the vectors are GCC/Clang vector extensions, whose + and * round each lane as the
// scalar operation does; the translation units are built with -mno-fma -ffp-contract=off (no
// contraction) and with no fast-math flag (no reassociation). The tile sizes change which
// elements are computed together, never how one is computed.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <utility>

#include "formation/core/fastmath.h"
#include "formation/core/mlp_kernels.h"

namespace formation::detail {
namespace {  // internal linkage: an ISA's translation unit exports its entry points only

constexpr int W = FORMATION_MLP_WIDTH;
static_assert(W == 4 || W == 8 || W == 16, "row_major_ld pads to 16 floats");
using vf = float __attribute__((vector_size(4 * W)));
using vi = std::int32_t __attribute__((vector_size(4 * W)));

// Register tiles (accumulators per inner loop): AVX-512 has 32 vector registers, SSE2 and AVX2
// have 16. forward: forward_r vectors of rows x forward_c output columns; weight gradient:
// wgrad_r vectors of inputs x wgrad_c output columns; input gradient: igrad_r rows x igrad_c
// vectors of inputs. Each inner step loads r + c operands for r * c multiplies and adds.
constexpr bool wide = W == 16;
constexpr int forward_r = wide ? 4 : 2;
constexpr int forward_c = 4;
constexpr int wgrad_r = wide ? 4 : 2;
constexpr int wgrad_c = 4;
constexpr int igrad_r = 4;
constexpr int igrad_c = wide ? 4 : 2;

inline vf load(const float* p) {
  vf v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store(float* p, vf v) { std::memcpy(p, &v, sizeof v); }
// The first `lanes` (< W) lanes only.
inline void store_lanes(float* p, vf v, int lanes) {
  for (int j = 0; j < lanes; ++j) p[j] = v[j];
}
// {s, s, ..., s}: a broadcast (0 + s would turn -0 into +0).
inline vf splat(float s) {
  return [s]<int... J>(std::integer_sequence<int, J...>) { return vf{((void)J, s)...}; }
  (std::make_integer_sequence<int, W>{});
}
// z > 0 ? z : +0 per lane (the mask of a false compare is all zero bits: +0).
inline vf relu(vf z) { return reinterpret_cast<vf>(reinterpret_cast<vi>(z) & (z > splat(0.0F))); }
inline float relu(float z) { return z > 0.0F ? z : 0.0F; }
// s where y > 0, else +0.
inline vf relu_grad(vf s, vf y) {
  return reinterpret_cast<vf>(reinterpret_cast<vi>(s) & (y > splat(0.0F)));
}

// fastmath::tanh lane by lane: the same operations in the same order, each lane rounded as the
// scalar function rounds it (io_test_mlp_kernels compares the bits).
inline vf as_float(vi v) { return reinterpret_cast<vf>(v); }
inline vi as_int(vf v) { return reinterpret_cast<vi>(v); }
inline vf select(vi mask, vf a, vf b) { return as_float((mask & as_int(a)) | (~mask & as_int(b))); }
inline vf exp_0_19(vf x) {
  const vi n = __builtin_convertvector(x * splat(1.44269504088896341F) + splat(0.5F), vi);
  const vf fn = __builtin_convertvector(n, vf);
  const vf r = (x - fn * splat(0.693359375F)) - fn * splat(-2.12194440e-4F);
  vf p = splat(1.9875691500e-4F);
  p = p * r + splat(1.3981999507e-3F);
  p = p * r + splat(8.3334519073e-3F);
  p = p * r + splat(4.1665795894e-2F);
  p = p * r + splat(1.6666665459e-1F);
  p = p * r + splat(5.0000001201e-1F);
  p = (p * (r * r) + r) + splat(1.0F);
  return p * as_float((n + 127) << 23);
}
inline vf tanh(vf x) {
  const vi sign_bit = as_int(splat(-0.0F));
  const vf ax = as_float(as_int(x) & ~sign_bit);
  const vf z = x * x;
  vf p = splat(-5.70498872745e-3F);
  p = p * z + splat(2.06390887954e-2F);
  p = p * z - splat(5.37397155531e-2F);
  p = p * z + splat(1.33314422036e-1F);
  p = p * z - splat(3.33332819422e-1F);
  const vf small = p * z * x + x;
  const vf t = select(ax < splat(9.5F), ax, splat(9.5F));
  const vf large = splat(1.0F) - splat(2.0F) / (exp_0_19(t + t) + splat(1.0F));
  const vf signed_large = as_float(as_int(large) | (as_int(x) & sign_bit));
  const vf r = select(ax < splat(0.625F), small, signed_large);
  return select((x != x) | (x == splat(0.0F)), x, r);
}

// Calls body.template operator()<N>() with N == n, for a run-time n in 1..Max.
template <int Max, class Body>
inline void with_count(int n, Body&& body) {
  if constexpr (Max > 0) {
    if (n == Max) {
      body.template operator()<Max>();
    } else {
      with_count<Max - 1>(n, body);
    }
  }
}

// ---- forward: vectors of R*W consecutive rows x C output columns
// ---------------------------------

inline vf activate(Activation act, vf z) {
  switch (act) {
    case Activation::relu:
      return relu(z);
    case Activation::tanh:
      return tanh(z);
    case Activation::linear:
      break;
  }
  return z;
}
inline float activate(Activation act, float z) {
  switch (act) {
    case Activation::relu:
      return relu(z);
    case Activation::tanh:
      return fastmath::tanh(z);
    case Activation::linear:
      break;
  }
  return z;
}

template <int R, int C>
inline void forward_tile(int in, const float* x, std::int64_t ld_x, const float* w, const float* b,
                         Activation act, float* y, std::int64_t ld_y) {
  vf acc[R][C];
#pragma GCC unroll 16
  for (int c = 0; c < C; ++c) {
    const vf bc = splat(b[c]);
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) acc[r][c] = bc;
  }
  for (int i = 0; i < in; ++i) {
    vf xv[R];
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) xv[r] = load(x + i * ld_x + r * W);
#pragma GCC unroll 16
    for (int c = 0; c < C; ++c) {
      const vf wc = splat(w[i + c * in]);
#pragma GCC unroll 16
      for (int r = 0; r < R; ++r) acc[r][c] = acc[r][c] + xv[r] * wc;
    }
  }
#pragma GCC unroll 16
  for (int c = 0; c < C; ++c) {
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) store(y + c * ld_y + r * W, activate(act, acc[r][c]));
  }
}

template <int R>
inline void forward_rows(int in, int out, const float* x, std::int64_t ld_x, const float* w,
                         const float* b, Activation act, float* y, std::int64_t ld_y) {
  int o = 0;
  for (; o + forward_c <= out; o += forward_c) {
    forward_tile<R, forward_c>(in, x, ld_x, w + static_cast<std::int64_t>(o) * in, b + o, act,
                               y + o * ld_y, ld_y);
  }
  with_count<forward_c - 1>(out - o, [&]<int C>() {
    forward_tile<R, C>(in, x, ld_x, w + static_cast<std::int64_t>(o) * in, b + o, act, y + o * ld_y,
                       ld_y);
  });
}

// One row (fewer than W rows left): the same sums in scalar code, 8 output columns at a time.
inline void forward_row(int in, int out, const float* x, std::int64_t ld_x, const float* w,
                        const float* b, Activation act, float* y, std::int64_t ld_y) {
  constexpr int group = 8;
  for (int o0 = 0; o0 < out; o0 += group) {
    const int m = std::min(group, out - o0);
    float acc[group];
    for (int c = 0; c < m; ++c) acc[c] = b[o0 + c];
    for (int i = 0; i < in; ++i) {
      const float xi = x[i * ld_x];
      for (int c = 0; c < m; ++c) {
        acc[c] = acc[c] + xi * w[i + static_cast<std::int64_t>(o0 + c) * in];
      }
    }
    for (int c = 0; c < m; ++c) y[(o0 + c) * ld_y] = activate(act, acc[c]);
  }
}

inline void forward_body(std::int64_t n, int in, int out, const float* x, std::int64_t ld_x,
                         const float* w, const float* b, Activation act, float* y,
                         std::int64_t ld_y) {
  constexpr int tile_rows = forward_r * W;
  // A row tile of x read by several column tiles is first copied into one contiguous piece when
  // x's columns are far apart (a minibatch's or the env's, 1024 or B floats): at such strides its
  // column pieces share a few L1 sets and evict each other between the column tiles (a block of
  // a workspace, 128 rows, does not need it). The copy changes no value.
  constexpr int packed_floats = 8192;
  constexpr std::int64_t far_apart = 512;  // floats
  alignas(64) float packed[packed_floats];
  const bool pack = out > forward_c && in * tile_rows <= packed_floats && ld_x >= far_apart;
  std::int64_t k = 0;
  for (; k + tile_rows <= n; k += tile_rows) {
    if (pack) {
      for (int i = 0; i < in; ++i) {
#pragma GCC unroll 16
        for (int r = 0; r < forward_r; ++r) {
          store(packed + i * tile_rows + r * W, load(x + k + i * ld_x + r * W));
        }
      }
      forward_rows<forward_r>(in, out, packed, tile_rows, w, b, act, y + k, ld_y);
    } else {
      forward_rows<forward_r>(in, out, x + k, ld_x, w, b, act, y + k, ld_y);
    }
  }
  with_count<forward_r - 1>(static_cast<int>((n - k) / W), [&]<int R>() {
    forward_rows<R>(in, out, x + k, ld_x, w, b, act, y + k, ld_y);
    k += R * W;
  });
  for (; k < n; ++k) forward_row(in, out, x + k, ld_x, w, b, act, y + k, ld_y);
}

// ---- to_row_major: W x W tiles transposed in registers ------------------------------------------

// Interleaves the first (High = false) or second halves of a and b: a0 b0 a1 b1 ...
template <bool High, int... J>
inline vf interleave(vf a, vf b, std::integer_sequence<int, J...>) {
  constexpr int half = High ? W / 2 : 0;
  return __builtin_shufflevector(a, b, (J % 2 == 0 ? half + J / 2 : W + half + J / 2)...);
}

// Transposes the W x W tile v (v[c] = column c, W rows) into v[k] = row k: log2(W) rounds of
// out[2i] = interleave_low(in[i], in[i + W/2]), out[2i + 1] = interleave_high(...) (a perfect
// shuffle; each round doubles the runs of one column's elements).
inline void transpose_tile(vf (&v)[W]) {
  constexpr auto lanes = std::make_integer_sequence<int, W>{};
  for (int round = 1; round < W; round *= 2) {
    vf out[W];
#pragma GCC unroll 16
    for (int i = 0; i < W / 2; ++i) {
      out[2 * i] = interleave<false>(v[i], v[i + W / 2], lanes);
      out[2 * i + 1] = interleave<true>(v[i], v[i + W / 2], lanes);
    }
#pragma GCC unroll 16
    for (int i = 0; i < W; ++i) v[i] = out[i];
  }
}

inline void to_row_major_body(std::int64_t n, int cols, const float* a, std::int64_t ld_a, float* t,
                              std::int64_t ld_t) {
  const std::int64_t padded = row_major_ld(cols);
  std::int64_t k0 = 0;
  for (; k0 + W <= n; k0 += W) {
    int c0 = 0;
    for (; c0 + W <= cols; c0 += W) {
      vf v[W];
#pragma GCC unroll 16
      for (int c = 0; c < W; ++c) v[c] = load(a + k0 + (c0 + c) * ld_a);
      transpose_tile(v);
#pragma GCC unroll 16
      for (int k = 0; k < W; ++k) store(t + (k0 + k) * ld_t + c0, v[k]);
    }
    for (int c = c0; c < cols; ++c) {
      for (int k = 0; k < W; ++k) t[(k0 + k) * ld_t + c] = a[k0 + k + c * ld_a];
    }
  }
  for (std::int64_t k = k0; k < n; ++k) {
    for (int c = 0; c < cols; ++c) t[k * ld_t + c] = a[k + c * ld_a];
  }
  for (std::int64_t k = 0; k < n; ++k) {
    for (std::int64_t c = cols; c < padded; ++c) t[k * ld_t + c] = 0.0F;
  }
}

// ---- weight gradient: R vectors of inputs x C output columns, summed over every row
// ----------------

template <int R, int C>
inline void weight_grad_tile(std::int64_t n, int lanes, const float* x, std::int64_t ld_x,
                             const float* d, std::int64_t ld_d, float* g, int ld_g) {
  vf acc[R][C];
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r) {
#pragma GCC unroll 16
    for (int c = 0; c < C; ++c) acc[r][c] = splat(0.0F);
  }
  for (std::int64_t k = 0; k < n; ++k) {
    vf xv[R];
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) xv[r] = load(x + k * ld_x + r * W);
#pragma GCC unroll 16
    for (int c = 0; c < C; ++c) {
      const vf dc = splat(d[k * ld_d + c]);
#pragma GCC unroll 16
      for (int r = 0; r < R; ++r) acc[r][c] = acc[r][c] + xv[r] * dc;
    }
  }
  // `lanes`: inputs of this tile that exist (the last vector may be part padding).
#pragma GCC unroll 16
  for (int c = 0; c < C; ++c) {
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) {
      float* to = g + static_cast<std::int64_t>(c) * ld_g + r * W;
      if ((r + 1) * W <= lanes) {
        store(to, acc[r][c]);
      } else {
        store_lanes(to, acc[r][c], lanes - r * W);
      }
    }
  }
}

template <int R>
inline void weight_grad_inputs(std::int64_t n, int in, int out, int i0, const float* x,
                               std::int64_t ld_x, const float* d, std::int64_t ld_d, float* g_w) {
  const int lanes = std::min(R * W, in - i0);
  int o = 0;
  for (; o + wgrad_c <= out; o += wgrad_c) {
    weight_grad_tile<R, wgrad_c>(n, lanes, x + i0, ld_x, d + o, ld_d,
                                 g_w + i0 + static_cast<std::int64_t>(o) * in, in);
  }
  with_count<wgrad_c - 1>(out - o, [&]<int C>() {
    weight_grad_tile<R, C>(n, lanes, x + i0, ld_x, d + o, ld_d,
                           g_w + i0 + static_cast<std::int64_t>(o) * in, in);
  });
}

// Bias gradient: vectors of output columns, summed over every row.
template <int R>
inline void bias_grad_tile(std::int64_t n, int lanes, const float* d, std::int64_t ld_d,
                           float* g_b) {
  vf acc[R];
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r) acc[r] = splat(0.0F);
  for (std::int64_t k = 0; k < n; ++k) {
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) acc[r] = acc[r] + load(d + k * ld_d + r * W);
  }
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r) {
    if ((r + 1) * W <= lanes) {
      store(g_b + r * W, acc[r]);
    } else {
      store_lanes(g_b + r * W, acc[r], lanes - r * W);
    }
  }
}

inline void weight_grad_body(std::int64_t n, int in, int out, const float* x, std::int64_t ld_x,
                             const float* d, std::int64_t ld_d, float* g_w, float* g_b) {
  const int vectors = (in + W - 1) / W;
  int v = 0;
  for (; v + wgrad_r <= vectors; v += wgrad_r) {
    weight_grad_inputs<wgrad_r>(n, in, out, v * W, x, ld_x, d, ld_d, g_w);
  }
  with_count<wgrad_r - 1>(vectors - v, [&]<int R>() {
    weight_grad_inputs<R>(n, in, out, v * W, x, ld_x, d, ld_d, g_w);
  });
  constexpr int bias_r = 4;
  const int bias_vectors = (out + W - 1) / W;
  int bv = 0;
  for (; bv + bias_r <= bias_vectors; bv += bias_r) {
    bias_grad_tile<bias_r>(n, std::min(bias_r * W, out - bv * W), d + bv * W, ld_d, g_b + bv * W);
  }
  with_count<bias_r - 1>(bias_vectors - bv, [&]<int R>() {
    bias_grad_tile<R>(n, out - bv * W, d + bv * W, ld_d, g_b + bv * W);
  });
}

// ---- input gradient: R rows x C vectors of inputs, summed over every output column
// -----------------

// The weights of a panel of inputs, transposed and zero-padded: wp[o * P + c] = w[i0 + c, o0 + o].
// `first_chunk`: the sums start at +0 (else from the partial sums in e, stored as floats, which is
// exact); `last_chunk`: the activation derivative is applied.
template <int R, int C>
inline void input_grad_tile(int outs, const float* d, std::int64_t ld_d, const float* wp, int p,
                            const float* y, std::int64_t ld_y, Activation act, bool first_chunk,
                            bool last_chunk, float* e, std::int64_t ld_e) {
  vf acc[R][C];
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r) {
#pragma GCC unroll 16
    for (int c = 0; c < C; ++c) acc[r][c] = first_chunk ? splat(0.0F) : load(e + r * ld_e + c * W);
  }
  for (int o = 0; o < outs; ++o) {
    vf wv[C];
#pragma GCC unroll 16
    for (int c = 0; c < C; ++c) wv[c] = load(wp + o * p + c * W);
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) {
      const vf dr = splat(d[r * ld_d + o]);
#pragma GCC unroll 16
      for (int c = 0; c < C; ++c) acc[r][c] = acc[r][c] + dr * wv[c];
    }
  }
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r) {
#pragma GCC unroll 16
    for (int c = 0; c < C; ++c) {
      vf s = acc[r][c];
      if (last_chunk && act != Activation::linear) {
        const vf yv = load(y + r * ld_y + c * W);
        s = act == Activation::relu ? relu_grad(s, yv) : s * (splat(1.0F) - yv * yv);
      }
      store(e + r * ld_e + c * W, s);
    }
  }
}

template <int C>
inline void input_grad_rows(std::int64_t n, int outs, const float* d, std::int64_t ld_d,
                            const float* wp, int p, const float* y, std::int64_t ld_y,
                            Activation act, bool first_chunk, bool last_chunk, float* e,
                            std::int64_t ld_e) {
  std::int64_t k = 0;
  for (; k + igrad_r <= n; k += igrad_r) {
    input_grad_tile<igrad_r, C>(outs, d + k * ld_d, ld_d, wp, p, y + k * ld_y, ld_y, act,
                                first_chunk, last_chunk, e + k * ld_e, ld_e);
  }
  with_count<igrad_r - 1>(static_cast<int>(n - k), [&]<int R>() {
    input_grad_tile<R, C>(outs, d + k * ld_d, ld_d, wp, p, y + k * ld_y, ld_y, act, first_chunk,
                          last_chunk, e + k * ld_e, ld_e);
  });
}

inline void input_grad_panels(std::int64_t n, int in, int out, const float* d, std::int64_t ld_d,
                              const float* w, int first, int cols, const float* y,
                              std::int64_t ld_y, Activation act, float* e, std::int64_t ld_e) {
  constexpr int p = igrad_c * W;  // inputs per panel
  constexpr int chunk = 128;      // output columns per panel copy
  alignas(64) float wp[chunk * p];
  // y is read at the same offsets as e; a linear layer below reads nothing.
  static const float no_y[1] = {0.0F};
  for (int c0 = 0; c0 < cols; c0 += p) {
    const int pc = std::min(p, cols - c0);
    const int vectors = (pc + W - 1) / W;
    for (int o0 = 0; o0 < out; o0 += chunk) {
      const int outs = std::min(chunk, out - o0);
      for (int o = 0; o < outs; ++o) {
        const float* wo = w + static_cast<std::int64_t>(o0 + o) * in + first + c0;
        float* to = wp + o * p;
        for (int c = 0; c < pc; ++c) to[c] = wo[c];
        for (int c = pc; c < vectors * W; ++c) to[c] = 0.0F;
      }
      const bool first_chunk = o0 == 0;
      const bool last_chunk = o0 + outs == out;
      const float* yp = act == Activation::linear ? no_y : y + c0;
      const std::int64_t ld = act == Activation::linear ? 0 : ld_y;
      with_count<igrad_c>(vectors, [&]<int C>() {
        input_grad_rows<C>(n, outs, d + o0, ld_d, wp, p, yp, ld, act, first_chunk, last_chunk,
                           e + c0, ld_e);
      });
    }
  }
  // The padding of e up to row_major_ld(cols), past the vectors written above.
  const std::int64_t written = (cols + W - 1) / W * W;
  const std::int64_t padded = row_major_ld(cols);
  for (std::int64_t k = 0; k < n; ++k) {
    for (std::int64_t c = written; c < padded; ++c) e[k * ld_e + c] = 0.0F;
  }
}

// A few input columns (C <= W / 2, linear: the critic's action columns in an actor update): the
// vectors run across W rows instead of the inputs, whose vectors would be mostly idle lanes. Each
// W x W tile of d (W rows x W outputs) is transposed in registers, so that vector j holds output
// o0 + j of the W rows; every element still sums its products over the outputs in index order from
// +0. n is a multiple of W; d's padding past `out` is loaded but never used.
template <int C>
inline void input_grad_rows_in_lanes(std::int64_t n, int in, int out, const float* d,
                                     std::int64_t ld_d, const float* w, int first, float* e,
                                     std::int64_t ld_e) {
  const std::int64_t padded = row_major_ld(C);
  for (std::int64_t k0 = 0; k0 < n; k0 += W) {
    vf acc[C];
#pragma GCC unroll 16
    for (int c = 0; c < C; ++c) acc[c] = splat(0.0F);
    for (int o0 = 0; o0 < out; o0 += W) {
      vf t[W];
#pragma GCC unroll 16
      for (int r = 0; r < W; ++r) t[r] = load(d + (k0 + r) * ld_d + o0);
      transpose_tile(t);
      const auto add_output = [&](int j) {
        const float* wo = w + static_cast<std::int64_t>(o0 + j) * in + first;
#pragma GCC unroll 16
        for (int c = 0; c < C; ++c) acc[c] = acc[c] + t[j] * splat(wo[c]);
      };
      if (o0 + W <= out) {
#pragma GCC unroll 16
        for (int j = 0; j < W; ++j) add_output(j);
      } else {
        for (int j = 0; j < out - o0; ++j) add_output(j);
      }
    }
    for (int r = 0; r < W; ++r) {
      float* to = e + (k0 + r) * ld_e;
#pragma GCC unroll 16
      for (int c = 0; c < C; ++c) to[c] = acc[c][r];
      for (std::int64_t c = C; c < padded; ++c) to[c] = 0.0F;
    }
  }
}

inline void input_grad_body(std::int64_t n, int in, int out, const float* d, std::int64_t ld_d,
                            const float* w, int first, int cols, const float* y, std::int64_t ld_y,
                            Activation act, float* e, std::int64_t ld_e) {
  std::int64_t done = 0;
  if (act == Activation::linear && cols > 0 && cols <= W / 2) {
    done = n / W * W;
    with_count<W / 2>(cols, [&]<int C>() {
      input_grad_rows_in_lanes<C>(done, in, out, d, ld_d, w, first, e, ld_e);
    });
  }
  if (done < n) {
    input_grad_panels(n - done, in, out, d + done * ld_d, ld_d, w, first, cols, y, ld_y, act,
                      e + done * ld_e, ld_e);
  }
}

}  // namespace
}  // namespace formation::detail

// The entry points of one ISA: [[gnu::flatten]] inlines everything they call, so that no
// out-of-line copy of a shared inline function (fastmath.h, the standard library) compiled for
// this ISA can be the one the linker keeps for the other paths (tests/envs/check_kernel_symbols).
#define FORMATION_MLP_DEFINE_ENTRY_POINTS(isa)                                                   \
  namespace formation::detail {                                                                  \
  [[gnu::flatten]] void mlp_forward_##isa(std::int64_t n, int in, int out, const float* x,       \
                                          std::int64_t ld_x, const float* w, const float* b,     \
                                          Activation act, float* y, std::int64_t ld_y) {         \
    forward_body(n, in, out, x, ld_x, w, b, act, y, ld_y);                                       \
  }                                                                                              \
  [[gnu::flatten]] void mlp_to_row_major_##isa(std::int64_t n, int cols, const float* a,         \
                                               std::int64_t ld_a, float* t, std::int64_t ld_t) { \
    to_row_major_body(n, cols, a, ld_a, t, ld_t);                                                \
  }                                                                                              \
  [[gnu::flatten]] void mlp_weight_grad_##isa(std::int64_t n, int in, int out, const float* x,   \
                                              std::int64_t ld_x, const float* d,                 \
                                              std::int64_t ld_d, float* g_w, float* g_b) {       \
    weight_grad_body(n, in, out, x, ld_x, d, ld_d, g_w, g_b);                                    \
  }                                                                                              \
  [[gnu::flatten]] void mlp_input_grad_##isa(std::int64_t n, int in, int out, const float* d,    \
                                             std::int64_t ld_d, const float* w, int first,       \
                                             int cols, const float* y, std::int64_t ld_y,        \
                                             Activation act, float* e, std::int64_t ld_e) {      \
    input_grad_body(n, in, out, d, ld_d, w, first, cols, y, ld_y, act, e, ld_e);                 \
  }                                                                                              \
  }
