// Counter-based random streams. Every draw is a pure function of (seed, stream, index, counter):
// nothing depends on which thread, rank or block asks, or in which order.
//
// The generator is Philox4x32-10 (Random123, Debian's librandom123-dev). The uniform and normal
// transforms are our own (std::*_distribution differs between standard libraries) and use only
// integer arithmetic and the project's own polynomial log/sincos, so they are the same on every
// machine of a build.
#pragma once

#include <Random123/philox.h>

#include <array>
#include <cstdint>

#include "formation/core/fastmath.h"

namespace formation::rng {

// One stream per purpose. Values are part of the checkpoint format: never renumber.
enum class Stream : std::uint32_t {
  initial_state = 1,  // env resets, index = formation
  exploration = 2,    // action noise, index = formation
  minibatch = 3,      // replay sampling, index = update block
  net_init = 4,       // network initialization, index = network id
  evaluation = 5,     // held-out initial states, index = episode
  policy_sample = 6,  // sampling from Gaussian policy approximations
  approx_minibatch = 7,  // replay sampling of the approximations' latest samples, index = block
  pose_noise = 8,     // env: noise on observed poses, index = formation (envs/deploy_effects.h)
  actuation = 9,      // env: per-episode actuation scale and latency, index = formation
  target_smoothing = 10,  // matd3: target-policy smoothing noise, index = minibatch row
  exploration_scale = 11,  // per-formation factor of the exploration std, index = formation
  smoothness = 12,    // the actors' smoothness term: perturbed observations, index = minibatch row
  test = 100,         // tests and benchmarks
};

// Four independent 32-bit words for one (seed, stream, index, counter).
inline std::array<std::uint32_t, 4> philox_words(std::uint64_t seed, Stream stream,
                                                 std::uint32_t index, std::uint64_t counter) {
  using Philox = r123::Philox4x32_R<10>;
  const Philox::ctr_type ctr = {{static_cast<std::uint32_t>(counter),
                                 static_cast<std::uint32_t>(counter >> 32U), index,
                                 static_cast<std::uint32_t>(stream)}};
  const Philox::key_type key = {
      {static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32U)}};
  const Philox::ctr_type out = Philox()(ctr, key);
  return {out[0], out[1], out[2], out[3]};
}

// Uniform in [0, 1) with 24 random bits: every value is exactly representable as a float.
inline float uniform01(std::uint32_t word) {
  return static_cast<float>(word >> 8U) * 0x1.0p-24F;
}

// Uniform in (0, 1) with 23 random bits (k + 0.5 needs one more bit): safe for log().
inline float uniform_open01(std::uint32_t word) {
  return (static_cast<float>(word >> 9U) + 0.5F) * 0x1.0p-23F;
}

// Uniform in [lo, hi).
inline float uniform(std::uint32_t word, float lo, float hi) {
  return lo + (hi - lo) * uniform01(word);
}

// Two independent standard normals from two words (Box-Muller with our own log and sincos).
inline std::array<float, 2> normal_pair(std::uint32_t word_a, std::uint32_t word_b) {
  const float radius = fastmath::sqrt(-2.0F * fastmath::log(uniform_open01(word_a)));
  const float angle = 6.28318530717958647692F * uniform01(word_b) - 3.14159265358979323846F;
  const fastmath::SinCos sc = fastmath::sincos(angle);
  return {radius * sc.cos, radius * sc.sin};
}

// A sequential view of one (seed, stream, index) lane: draw k uses counter `base + k/4`.
// A lane is a value type: copying it forks nothing, and its position is explicit in `counter`.
struct Lane {
  std::uint64_t seed = 0;
  Stream stream = Stream::test;
  std::uint32_t index = 0;
  std::uint64_t counter = 0;  // next Philox block to use
  std::array<std::uint32_t, 4> words{};
  int used = 4;  // words of `words` already handed out

  Lane() = default;
  Lane(std::uint64_t seed_, Stream stream_, std::uint32_t index_, std::uint64_t counter_ = 0)
      : seed(seed_), stream(stream_), index(index_), counter(counter_) {}

  std::uint32_t next_word() {
    if (used == 4) {
      words = philox_words(seed, stream, index, counter++);
      used = 0;
    }
    return words[static_cast<std::size_t>(used++)];
  }
  float next_uniform01() { return uniform01(next_word()); }
  float next_uniform(float lo, float hi) { return uniform(next_word(), lo, hi); }
  float next_normal() {
    const std::uint32_t a = next_word();
    const std::uint32_t b = next_word();
    return normal_pair(a, b)[0];
  }
  // Uniform integer in [0, n) without modulo bias worth noting for n << 2^32 (Lemire's method).
  std::uint32_t next_below(std::uint32_t n) {
    return static_cast<std::uint32_t>((static_cast<std::uint64_t>(next_word()) * n) >> 32U);
  }
};

}  // namespace formation::rng
