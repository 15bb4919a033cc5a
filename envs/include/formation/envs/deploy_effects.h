// The deploy effects (DeployEffects in formation_params.h) as small inline functions: what the
// deploy path does to a robot's commands (the safety gate, actuation latency and scale) and to
// what it observes (pose noise; the observation delay is a matter of which stored pose is read).
// The batched step and the scalar reference step both call these, so they compute the same bits;
// like robot_model.h they are branch-free and vectorize.
//
// Randomness is counter-based and has lanes of its own (rng::Stream::pose_noise and
// rng::Stream::actuation), so switching an effect on changes no other draw.
#pragma once

#include <cstdint>

#include "formation/core/fastmath.h"
#include "formation/core/rng.h"
#include "formation/envs/formation_params.h"
#include "formation/envs/robot_model.h"

namespace formation::envs {

// ---- which effects are on ------------------------------------------------------------------

inline bool pose_noise_on(const DeployEffects& d) {
  return d.pose_noise_xy > 0.0F || d.pose_noise_theta > 0.0F;
}
// The observation is computed from measured poses (delayed and/or noisy), not the true state.
inline bool measured_observations(const DeployEffects& d) {
  return d.observation_delay_steps > 0 || pose_noise_on(d);
}
inline bool actuation_scale_on(const DeployEffects& d) {
  return !(d.actuation_scale_min == 1.0F && d.actuation_scale_max == 1.0F);
}
inline bool actuation_latency_on(const DeployEffects& d) {
  return d.actuation_latency_max_steps > 0;
}

// ---- the gate (deploy/safety_gate.h, SafetyGate::filter without its faults) -----------------

// The gate's limits for one step of dt: the ramp allows accel * dt per step, as the robot's gate
// allows accel * period per control period.
struct GateStep {
  float v_max = 0.0F;
  float omega_max = 0.0F;
  float dv = 0.0F;      // accel_max * dt
  float domega = 0.0F;  // alpha_max * dt
};

inline GateStep gate_step(const DeployEffects& d, float dt) {
  return {d.gate_v_max, d.gate_omega_max, d.gate_accel_max * dt, d.gate_alpha_max * dt};
}

// std::clamp(x, lo, hi) for lo <= hi and finite x, as selects.
inline float clamp_between(float x, float lo, float hi) {
  const float upper = x < lo ? lo : x;
  return hi < upper ? hi : upper;
}

// The speed clamps, then the ramp from the gate's previous output.
inline Twist gate_twist(Twist request, Twist previous, const GateStep& g) {
  const float v = clamp_between(request.v, -g.v_max, g.v_max);
  const float w = clamp_between(request.omega, -g.omega_max, g.omega_max);
  return {clamp_between(v, previous.v - g.dv, previous.v + g.dv),
          clamp_between(w, previous.omega - g.domega, previous.omega + g.domega)};
}

// ---- actuation: latency and scale -----------------------------------------------------------

// The twist the wheels realize for the command applied: the robot's scale times it.
inline Twist scaled_twist(Twist u, float scale) { return {scale * u.v, scale * u.omega}; }

struct Actuation {
  float scale = 1.0F;
  std::int32_t latency = 0;  // steps
};

// The Philox index of formation k's effect lanes: k in the low 24 bits (FormationBatch holds at
// most 2^24 formations), the stream its starts come from in the high 8, so that evaluation
// (Stream::evaluation) draws other noise than training with the same seed.
inline std::uint32_t effect_lane_index(rng::Stream starts, std::uint32_t formation) {
  return formation | ((static_cast<std::uint32_t>(starts) & 0xFFU) << 24U);
}

// Robot i's scale (uniform in [min, max]) and latency (uniform integer in [min, max]) for one
// episode: one Philox block of (seed, Stream::actuation, lane index, episode * 64 + i).
inline Actuation draw_actuation(const DeployEffects& d, std::uint64_t seed,
                                std::uint32_t lane_index, std::uint64_t episode, int robot) {
  const std::array<std::uint32_t, 4> w =
      rng::philox_words(seed, rng::Stream::actuation, lane_index,
                        (episode << 6U) | static_cast<std::uint64_t>(robot));
  const auto choices =
      static_cast<std::uint64_t>(d.actuation_latency_max_steps - d.actuation_latency_min_steps + 1);
  return {rng::uniform(w[0], d.actuation_scale_min, d.actuation_scale_max),
          d.actuation_latency_min_steps +
              static_cast<std::int32_t>((static_cast<std::uint64_t>(w[1]) * choices) >> 32U)};
}

// ---- pose noise -------------------------------------------------------------------------------

// Robot i's measurement at step t of episode e (t = 0 at the start): one Philox block.
// t * N + i < 2^32 (horizon <= 10^6, N <= 64).
inline std::uint64_t pose_noise_counter(std::uint64_t episode, std::int32_t step, int num_robots,
                                        int robot) {
  return (episode << 32U) | static_cast<std::uint32_t>(step * num_robots + robot);
}

// The pose odometry reports: the true pose plus Gaussian noise (the project's normal transform).
// The heading stays in (-pi, pi]: |noise| < 5.8 sigma <= 5.8 rad (pose-noise-theta <= 1), so the
// sum lies within 3 pi and one wrap correction suffices.
inline Pose measured_pose(Pose truth, std::uint64_t seed, std::uint32_t lane_index,
                          std::uint64_t counter, float noise_xy, float noise_theta) {
  const std::array<std::uint32_t, 4> w =
      rng::philox_words(seed, rng::Stream::pose_noise, lane_index, counter);
  const std::array<float, 2> xy = rng::normal_pair(w[0], w[1]);
  const float theta = rng::normal_pair(w[2], w[3])[0];
  return {truth.x + noise_xy * xy[0], truth.y + noise_xy * xy[1],
          fastmath::wrap_angle_once(truth.theta + noise_theta * theta)};
}

}  // namespace formation::envs
