// The loops of one block step (see step_kernel.h). Included only by the step_kernel_<isa>.cpp
// files: the body has internal linkage, and each entry point is [[gnu::flatten]] so that every
// robot_model.h / fastmath function it calls is inlined into it and compiled with that file's
// instruction set. No out-of-line copy of an inline function is emitted from an AVX file (the
// linker would otherwise be free to pick that copy for the baseline code too: an illegal
// instruction on an older CPU); the test envs_kernel_symbols checks the object files for that.
//
// A block is stepped in chunks of at most kChunk formations whose scratch rows live on the
// stack (hot in L1/L2 whatever B is). Every loop is elementwise over the formations of a chunk,
// so chunking, like the vector width, changes no result.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "formation/envs/deploy_effects.h"
#include "formation/envs/robot_model.h"
#include "step_kernel.h"

namespace formation::envs::detail {
namespace {

// Scratch of one chunk: kScratchFloats floats and as many int32 (32 KiB each, 64 KiB of stack
// in all). The chunk length shrinks for large N so that kFixedRows + 3N float rows and N + 2
// count rows fit; it stays a multiple of 16 (a whole number of AVX-512 vectors).
constexpr int kChunk = 256;
constexpr int kScratchFloats = 8192;
enum ChunkRow : int {
  ref_x = 0,
  ref_y,
  ref_theta,
  ref_vx,
  ref_vy,
  ref_omega,
  sum_x,
  sum_y,
  sum_theta,
  sum_error,
  min_distance2,
  twist_v,  // applied (v, omega) of the robot in hand, when the state does not record them
  twist_omega,
  kFixedRows  // then the new estimates: 3 rows per robot (x, y, theta)
};

constexpr int kMaxRobots = 64;  // validate()'s bound on num_robots
static_assert(kScratchFloats / (kFixedRows + 3 * kMaxRobots) >= 16);

inline std::int64_t chunk_length(int num_robots) {
  const std::int64_t rows = std::max<std::int64_t>(kFixedRows + 3 * num_robots, num_robots + 2);
  const std::int64_t fit = (kScratchFloats / rows) & ~std::int64_t{15};
  return std::min<std::int64_t>(kChunk, std::max<std::int64_t>(16, fit));
}

// One robot's consensus update over a chunk when it has exactly `kDegree` neighbours: the
// neighbour sum stays in registers and consensus_finish follows in the same loop. The additions
// are those of the generic path (from (0, 0, 0), neighbours in increasing index order), so the
// bits are the same; only the scratch stores and reloads of the running sums are gone.
// The neighbours' estimates are read from neighbour_rows (x, y, theta: the state's estimates, or
// with delay the estimates of k steps ago).
template <int kDegree>
[[gnu::always_inline]] inline void consensus_fused(
    const float* const* neighbour_rows, std::int64_t b, std::int64_t k0, std::int64_t len,
    const int* neighbours, const float* self_x, const float* self_y, const float* self_t,
    const float* const* ref_rows, float gain, float kappa, float dt, float* __restrict nx,
    float* __restrict ny, float* __restrict nt) {
  const float* jx[kDegree];
  const float* jy[kDegree];
  const float* jt[kDegree];
  for (int m = 0; m < kDegree; ++m) {
    const std::int64_t jat = neighbours[m] * b + k0;
    jx[m] = neighbour_rows[0] + jat;
    jy[m] = neighbour_rows[1] + jat;
    jt[m] = neighbour_rows[2] + jat;
  }
  const float* __restrict rx = ref_rows[0];
  const float* __restrict ry = ref_rows[1];
  const float* __restrict rt = ref_rows[2];
  const float* __restrict rvx = ref_rows[3];
  const float* __restrict rvy = ref_rows[4];
  const float* __restrict rw = ref_rows[5];
#pragma GCC ivdep
  for (std::int64_t k = 0; k < len; ++k) {
    const Estimate self{self_x[k], self_y[k], self_t[k]};
    Estimate sum{0.0F, 0.0F, 0.0F};
    for (int m = 0; m < kDegree; ++m) {
      const Estimate diff = estimate_difference({jx[m][k], jy[m][k], jt[m][k]}, self);
      sum.x += diff.x;
      sum.y += diff.y;
      sum.theta += diff.theta;
    }
    const ReferencePoint ref{rx[k], ry[k], rt[k], rvx[k], rvy[k], rw[k]};
    const Estimate next = consensus_finish(self, sum, gain, ref, kappa, dt);
    nx[k] = next.x;
    ny[k] = next.y;
    nt[k] = next.theta;
  }
}

// Base pointers of three N x B pose rows (x, y, theta): robot i of formation k at i * B + k.
struct PoseRows {
  const float* x;
  const float* y;
  const float* theta;
};

// The near-error fields of one robot's observation rows `o` (field f of formation k at
// o[f * b + k]) from its fields 0 and 1, when the gain is on.
[[gnu::always_inline]] inline void write_near_error_rows(float* o, std::int64_t b, std::int64_t len,
                                                         std::int64_t near_field, float near_gain) {
  if (!(near_gain > 0.0F)) return;
  const float* __restrict ex = o;
  const float* __restrict ey = o + b;
  float* __restrict nx = o + near_field * b;
  float* __restrict ny = o + (near_field + 1) * b;
#pragma GCC ivdep
  for (std::int64_t k = 0; k < len; ++k) {
    nx[k] = near_error_feature(ex[k], near_gain);
    ny[k] = near_error_feature(ey[k], near_gain);
  }
}

// The peer-heading fields of formations [k0, k0 + len) (when on) from the heading fields 2 and 3
// of every robot's observation in `obs` and the poses `pose` the offsets were computed from: the
// sensing decision from the same distance as the offsets' (write_observation's).
[[gnu::always_inline]] inline void write_peer_heading_rows(const StepBlockData& io, std::int64_t k0,
                                                           std::int64_t len, PoseRows pose,
                                                           float* obs) {
  const FormationParams& p = io.model->params;
  if (!p.peer_headings) return;
  const int n_robots = io.model->num_robots;
  const std::int64_t b = io.num_formations;
  const std::int64_t obs_dim = io.model->observation_dim;
  const std::int64_t first = peer_heading_field(p);
  const float sensing = p.sensing_radius;
  for (int i = 0; i < n_robots; ++i) {
    for (int j = i + 1; j < n_robots; ++j) {
      const float* __restrict xi = pose.x + i * b + k0;
      const float* __restrict yi = pose.y + i * b + k0;
      const float* __restrict xj = pose.x + j * b + k0;
      const float* __restrict yj = pose.y + j * b + k0;
      const float* __restrict cos_i = obs + (i * obs_dim + 2) * b + k0;
      const float* __restrict sin_i = obs + (i * obs_dim + 3) * b + k0;
      const float* __restrict cos_j = obs + (j * obs_dim + 2) * b + k0;
      const float* __restrict sin_j = obs + (j * obs_dim + 3) * b + k0;
      // j's heading in i's observation and i's in j's (others in increasing index order).
      float* __restrict hij = obs + (i * obs_dim + first + 2 * (j - 1)) * b + k0;
      float* __restrict hji = obs + (j * obs_dim + first + 2 * i) * b + k0;
#pragma GCC ivdep
      for (std::int64_t k = 0; k < len; ++k) {
        const float dx = xj[k] - xi[k];
        const float dy = yj[k] - yi[k];
        const bool seen = within_sensing(dx * dx + dy * dy, sensing);
        const Vec2 heading_j = sensed({cos_j[k], sin_j[k]}, seen);
        const Vec2 heading_i = sensed({cos_i[k], sin_i[k]}, seen);
        hij[k] = heading_j.x;
        hij[b + k] = heading_j.y;
        hji[k] = heading_i.x;
        hji[b + k] = heading_i.y;
      }
    }
  }
}

// Writes the observation fields 0-3, 6.. and the optional fields of formations [k0, k0 + len)
// from the poses `pose` (the state's, or the measured ones) and the state's estimates, with the
// same robot_model.h functions as FormationBatch::write_observations_of, in loops over
// formations (the heading's sincos included, vectorized like step 1's). fresh_episode: fields 4
// and 5 (the last applied action) are zero; otherwise they are left as they are.
[[gnu::always_inline]] inline void observe_rows(const StepBlockData& io, std::int64_t k0,
                                                std::int64_t len, PoseRows pose, float* obs,
                                                bool fresh_episode) {
  const FormationModel& model = *io.model;
  const FormationParams& p = model.params;
  const int n_robots = model.num_robots;
  const std::int64_t b = io.num_formations;
  const std::int64_t obs_dim = model.observation_dim;
  const FormationState& s = *io.state;
  const float d = p.hand_offset;
  const float near_gain = p.near_error_gain;
  const std::int64_t near_field = near_error_field(n_robots);
  for (int i = 0; i < n_robots; ++i) {
    const std::int64_t at = i * b + k0;
    const float* __restrict x = pose.x + at;
    const float* __restrict y = pose.y + at;
    const float* __restrict th = pose.theta + at;
    const float* __restrict ex = s.estimate_x.data() + at;
    const float* __restrict ey = s.estimate_y.data() + at;
    const float* __restrict et = s.estimate_theta.data() + at;
    float* __restrict o = obs + (i * obs_dim) * b + k0;
    float* __restrict cs = o + 2 * b;
    float* __restrict sn = o + 3 * b;
    const Vec2 f = p.offsets[static_cast<std::size_t>(i)];
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const fastmath::SinCos heading = fastmath::sincos(th[k]);
      cs[k] = heading.cos;
      sn[k] = heading.sin;
    }
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const Vec2 desired = desired_position({ex[k], ey[k], et[k]}, f);
      const Vec2 hand = hand_point(x[k], y[k], cs[k], sn[k], d);
      o[0 * b + k] = desired.x - hand.x;
      o[1 * b + k] = desired.y - hand.y;
    }
    write_near_error_rows(o, b, len, near_field, near_gain);
    if (fresh_episode) {
#pragma GCC ivdep
      for (std::int64_t k = 0; k < len; ++k) {
        o[4 * b + k] = 0.0F;
        o[5 * b + k] = 0.0F;
      }
    }
  }
  const float sensing = p.sensing_radius;
  for (int i = 0; i < n_robots; ++i) {
    for (int j = i + 1; j < n_robots; ++j) {
      const float* __restrict xi = pose.x + i * b + k0;
      const float* __restrict yi = pose.y + i * b + k0;
      const float* __restrict xj = pose.x + j * b + k0;
      const float* __restrict yj = pose.y + j * b + k0;
      float* __restrict oij = obs + (i * obs_dim + 6 + 2 * (j - 1)) * b + k0;
      float* __restrict oji = obs + (j * obs_dim + 6 + 2 * i) * b + k0;
#pragma GCC ivdep
      for (std::int64_t k = 0; k < len; ++k) {
        const Vec2 seen_by_i = sensed_offset(xi[k], yi[k], xj[k], yj[k], sensing);
        const Vec2 seen_by_j = sensed_offset(xj[k], yj[k], xi[k], yi[k], sensing);
        oij[k] = seen_by_i.x;
        oij[b + k] = seen_by_i.y;
        oji[k] = seen_by_j.x;
        oji[b + k] = seen_by_j.y;
      }
    }
  }
  write_peer_heading_rows(io, k0, len, pose, obs);
}

// Moves robot i's slots one step older over a chunk (slot q <- slot q - 1, q = slots-1 .. 1);
// the caller then writes slot 0. `row` points at slot 0 of robot i, formation k0; slot q is
// q * N * B further.
[[gnu::always_inline]] inline void age_slots(float* row, int slots, std::int64_t nb,
                                             std::int64_t len) {
  for (int q = slots - 1; q >= 1; --q) {
    float* __restrict to = row + q * nb;
    const float* __restrict from = row + (q - 1) * nb;
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) to[k] = from[k];
  }
}

// Robot i's pose of formations [k0, k0 + len) as measured at its episode step + step_offset
// (pose noise on), into out (three rows at i * B + k0).
[[gnu::always_inline]] inline void measure_robot(const StepBlockData& io, int i, std::int64_t k0,
                                                 std::int64_t len, std::int32_t step_offset,
                                                 float* __restrict out_x, float* __restrict out_y,
                                                 float* __restrict out_theta) {
  const FormationState& s = *io.state;
  const DeployEffects& fx = io.model->params.deploy;
  const int n_robots = io.model->num_robots;
  const std::int64_t at = i * io.num_formations + k0;
  const float* __restrict x = s.robot_x.data() + at;
  const float* __restrict y = s.robot_y.data() + at;
  const float* __restrict th = s.robot_theta.data() + at;
  const std::int32_t* __restrict step_of = s.episode_step.data() + k0;
  const std::uint64_t* __restrict episode_of = s.episode_index.data() + k0;
  const std::uint64_t seed = io.seed;
  const rng::Stream starts = io.starts;
  const float noise_xy = fx.pose_noise_xy;
  const float noise_theta = fx.pose_noise_theta;
#pragma GCC ivdep
  for (std::int64_t k = 0; k < len; ++k) {
    const Pose m = measured_pose(
        {x[k], y[k], th[k]}, seed, effect_lane_index(starts, static_cast<std::uint32_t>(k0 + k)),
        pose_noise_counter(episode_of[k], step_of[k] + step_offset, n_robots, i), noise_xy,
        noise_theta);
    out_x[k] = m.x;
    out_y[k] = m.y;
    out_theta[k] = m.theta;
  }
}

// The poses the observation of formations [k0, k0 + len) is computed from (measured
// observations): with a delay of k steps the state's oldest pose-history slot; with noise alone
// the poses measured now (episode step + step_offset), written to io.measured_*.
[[gnu::always_inline]] inline PoseRows measured_rows(const StepBlockData& io, std::int64_t k0,
                                                     std::int64_t len, std::int32_t step_offset) {
  const FormationState& s = *io.state;
  const int delay = io.model->params.deploy.observation_delay_steps;
  const std::int64_t nb = io.model->num_robots * io.num_formations;
  if (delay > 0) {
    const std::int64_t oldest = (delay - 1) * nb;
    return {s.pose_history_x.data() + oldest, s.pose_history_y.data() + oldest,
            s.pose_history_theta.data() + oldest};
  }
  for (int i = 0; i < io.model->num_robots; ++i) {
    const std::int64_t at = i * io.num_formations + k0;
    measure_robot(io, i, k0, len, step_offset, io.measured_x + at, io.measured_y + at,
                  io.measured_theta + at);
  }
  return {io.measured_x, io.measured_y, io.measured_theta};
}

// Steps formations [k0, k0 + len) (len <= chunk_length), all inside one block. Returns the
// number of non-finite agent-actions; sets *any_end when some formation's episode ended.
[[gnu::always_inline]] inline std::uint64_t step_chunk(const StepBlockData& io, std::int64_t k0,
                                                       std::int64_t len, std::int64_t stride,
                                                       const float* actions, float* next_obs,
                                                       float* scratch, std::int32_t* counts,
                                                       std::uint8_t* any_end_out) {
  const FormationModel& model = *io.model;
  const FormationParams& p = model.params;
  const int n_robots = model.num_robots;
  const std::int64_t b = io.num_formations;
  const std::int64_t obs_dim = model.observation_dim;
  FormationState& s = *io.state;
  const auto row = [&](int r) { return scratch + static_cast<std::int64_t>(r) * stride; };
  float* __restrict rx = row(ref_x);
  float* __restrict ry = row(ref_y);
  float* __restrict rt = row(ref_theta);
  float* __restrict rvx = row(ref_vx);
  float* __restrict rvy = row(ref_vy);
  float* __restrict rw = row(ref_omega);
  float* __restrict sum_e = row(sum_error);
  float* __restrict min_d2 = row(min_distance2);
  // counts: close_i (N rows), non-finite flags, collision pairs.
  std::int32_t* __restrict flags = counts + static_cast<std::int64_t>(n_robots) * stride;
  std::int32_t* __restrict pairs_col = flags + stride;

  const float dt = p.dt;
  const float d = p.hand_offset;
  const float v_max = p.v_max;
  const float omega_max = p.omega_max;
  // The deploy effects (deploy_effects.h); each adds its loops only when it is on.
  const DeployEffects& fx = p.deploy;
  const bool measured = measured_observations(fx);
  const bool noise = pose_noise_on(fx);
  const int delay = fx.observation_delay_steps;
  const int latency_slots = fx.actuation_latency_max_steps;
  const std::int64_t nb = n_robots * b;

  // The reference at each formation's current episode step. Formations that started together
  // stay in step (same horizon), so usually the whole chunk shares one step: a broadcast then
  // replaces the gather (slow on every x86 we have).
  const std::int32_t* __restrict steps_now = s.episode_step.data() + k0;
  std::int32_t differ = 0;
  for (std::int64_t k = 0; k < len; ++k) differ |= steps_now[k] ^ steps_now[0];
  if (differ == 0) {
    const ReferencePoint ref = model.reference_table[static_cast<std::size_t>(steps_now[0])];
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      rx[k] = ref.x;
      ry[k] = ref.y;
      rt[k] = ref.theta;
      rvx[k] = ref.vx;
      rvy[k] = ref.vy;
      rw[k] = ref.omega;
    }
  } else {
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const ReferencePoint& ref = model.reference_table[static_cast<std::size_t>(steps_now[k])];
      rx[k] = ref.x;
      ry[k] = ref.y;
      rt[k] = ref.theta;
      rvx[k] = ref.vx;
      rvy[k] = ref.vy;
      rw[k] = ref.omega;
    }
  }

  // 1. Limits, conversion to (v, omega), exact unicycle integration, the new heading's sincos.
  // The heading's cos/sin and the applied action live in the observations only (fields 2, 3 and
  // 4, 5): the old cos/sin are read from s (io.observations); the applied action and the new
  // cos/sin are written to s' and read back from there (in L1) later in the step. With measured
  // observations, fields 2 and 3 of s hold the measured heading: the conversion uses it, as the
  // robot does, and the integration the true heading's own sincos.
  std::uint64_t nonfinite = 0;
  for (int i = 0; i < n_robots; ++i) {
    const std::int64_t at = i * b + k0;
    const float* __restrict ax = actions + (i * 2 + 0) * b + k0;
    const float* __restrict ay = actions + (i * 2 + 1) * b + k0;
    float* __restrict x = s.robot_x.data() + at;
    float* __restrict y = s.robot_y.data() + at;
    float* __restrict th = s.robot_theta.data() + at;
    const float* __restrict cs = io.observations + (i * obs_dim + 2) * b + k0;
    const float* __restrict sn = io.observations + (i * obs_dim + 3) * b + k0;
    float* __restrict new_cs = next_obs + (i * obs_dim + 2) * b + k0;
    float* __restrict new_sn = next_obs + (i * obs_dim + 3) * b + k0;
    float* __restrict lax = next_obs + (i * obs_dim + 4) * b + k0;
    float* __restrict lay = next_obs + (i * obs_dim + 5) * b + k0;
    float* __restrict lv = io.record_twist ? s.last_v.data() + at : row(twist_v);
    float* __restrict lw = io.record_twist ? s.last_omega.data() + at : row(twist_omega);
    // Non-finite flags go to a scratch row (an in-loop counter would keep the loop scalar).
    // Four short loops rather than one: one loop over everything keeps more values live than
    // the 16 SSE/AVX2 vector registers hold, and spills; AVX-512's 32 would hold them, but the
    // fused loop gains nothing there, so every path shares the split.
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      flags[k] = action_is_finite(ax[k], ay[k]) ? 0 : 1;
      const Vec2 a = applied_action(ax[k], ay[k], v_max);
      lax[k] = a.x;
      lay[k] = a.y;
    }
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const Twist u = limited_twist({lax[k], lay[k]}, cs[k], sn[k], d, omega_max);
      lv[k] = u.v;
      lw[k] = u.omega;
    }
    if (fx.gate) {
      float* __restrict gv = s.gate_v.data() + at;
      float* __restrict gw = s.gate_omega.data() + at;
      const GateStep gate = gate_step(fx, dt);
#pragma GCC ivdep
      for (std::int64_t k = 0; k < len; ++k) {
        const Twist u = gate_twist({lv[k], lw[k]}, {gv[k], gw[k]}, gate);
        gv[k] = u.v;
        gw[k] = u.omega;
        lv[k] = u.v;
        lw[k] = u.omega;
      }
    }
    if (latency_slots > 0) {
      // The twist applied is the command of `latency` steps ago (slot latency - 1, read before
      // the queue moves), this step's for latency 0; then this step's command enters slot 0.
      float* __restrict qv = s.command_v.data() + at;
      float* __restrict qw = s.command_omega.data() + at;
      const std::int32_t* __restrict lat = s.actuation_latency.data() + at;
      for (std::int64_t k = 0; k < len; ++k) {
        float v = lv[k];
        float w = lw[k];
        for (int q = 0; q < latency_slots; ++q) {
          const bool pick = lat[k] == q + 1;
          v = pick ? qv[q * nb + k] : v;
          w = pick ? qw[q * nb + k] : w;
        }
        for (int q = latency_slots - 1; q >= 1; --q) {
          qv[q * nb + k] = qv[(q - 1) * nb + k];
          qw[q * nb + k] = qw[(q - 1) * nb + k];
        }
        qv[k] = lv[k];
        qw[k] = lw[k];
        lv[k] = v;
        lw[k] = w;
      }
    }
    if (actuation_scale_on(fx)) {
      const float* __restrict scale = s.actuation_scale.data() + at;
#pragma GCC ivdep
      for (std::int64_t k = 0; k < len; ++k) {
        const Twist u = scaled_twist({lv[k], lw[k]}, scale[k]);
        lv[k] = u.v;
        lw[k] = u.omega;
      }
    }
    if (delay > 0) {
      // This step's measurement of the pose (before it moves) enters slot 0 of the history.
      float* hx = s.pose_history_x.data() + at;
      float* hy = s.pose_history_y.data() + at;
      float* ht = s.pose_history_theta.data() + at;
      age_slots(hx, delay, nb, len);
      age_slots(hy, delay, nb, len);
      age_slots(ht, delay, nb, len);
      if (noise) {
        measure_robot(io, i, k0, len, 0, hx, hy, ht);
      } else {
#pragma GCC ivdep
        for (std::int64_t k = 0; k < len; ++k) {
          hx[k] = x[k];
          hy[k] = y[k];
          ht[k] = th[k];
        }
      }
    }
    if (measured) {
#pragma GCC ivdep
      for (std::int64_t k = 0; k < len; ++k) {
        const fastmath::SinCos heading = fastmath::sincos(th[k]);
        const Pose moved =
            integrate_unicycle({x[k], y[k], th[k]}, heading.cos, heading.sin, {lv[k], lw[k]}, dt);
        x[k] = moved.x;
        y[k] = moved.y;
        th[k] = moved.theta;
      }
    } else {
#pragma GCC ivdep
      for (std::int64_t k = 0; k < len; ++k) {
        const Pose moved =
            integrate_unicycle({x[k], y[k], th[k]}, cs[k], sn[k], {lv[k], lw[k]}, dt);
        x[k] = moved.x;
        y[k] = moved.y;
        th[k] = moved.theta;
      }
    }
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const fastmath::SinCos heading = fastmath::sincos(th[k]);
      new_cs[k] = heading.cos;
      new_sn[k] = heading.sin;
    }
    std::int32_t bad = 0;
    for (std::int64_t k = 0; k < len; ++k) bad += flags[k];
    nonfinite += static_cast<std::uint64_t>(bad);
  }

  // 2. Pairs (they need only the new positions): safety-zone counts, collisions, minimum
  // distance, relative-position fields of the observations.
#pragma GCC ivdep
  for (std::int64_t k = 0; k < len; ++k) {
    min_d2[k] = INFINITY;
    pairs_col[k] = 0;
  }
  for (int i = 0; i < n_robots; ++i) {
    std::int32_t* __restrict close = counts + static_cast<std::int64_t>(i) * stride;
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) close[k] = 0;
  }
  const float r_safe2 = p.r_safe * p.r_safe;
  const float r_col2 = p.r_col * p.r_col;
  const float sensing = p.sensing_radius;
  for (int i = 0; i < n_robots; ++i) {
    for (int j = i + 1; j < n_robots; ++j) {
      const float* __restrict xi = s.robot_x.data() + i * b + k0;
      const float* __restrict yi = s.robot_y.data() + i * b + k0;
      const float* __restrict xj = s.robot_x.data() + j * b + k0;
      const float* __restrict yj = s.robot_y.data() + j * b + k0;
      std::int32_t* __restrict close_i = counts + static_cast<std::int64_t>(i) * stride;
      std::int32_t* __restrict close_j = counts + static_cast<std::int64_t>(j) * stride;
      // Field of j in i's observation and of i in j's (others in increasing index order).
      float* __restrict oij = next_obs + (i * obs_dim + 6 + 2 * (j - 1)) * b + k0;
      float* __restrict oji = next_obs + (j * obs_dim + 6 + 2 * i) * b + k0;
#pragma GCC ivdep
      for (std::int64_t k = 0; k < len; ++k) {
        const float dx = xj[k] - xi[k];
        const float dy = yj[k] - yi[k];
        const float d2 = dx * dx + dy * dy;
        const std::int32_t in_zone = d2 < r_safe2 ? 1 : 0;
        close_i[k] += in_zone;
        close_j[k] += in_zone;
        pairs_col[k] += d2 < r_col2 ? 1 : 0;
        min_d2[k] = d2 < min_d2[k] ? d2 : min_d2[k];
        // sensed_offset() both ways from one distance (the same float either way): the bits of
        // sensed_offset(i, j) and sensed_offset(j, i) at half the multiplies and compares.
        const bool seen = within_sensing(d2, sensing);
        const Vec2 seen_by_i = sensed({dx, dy}, seen);
        const Vec2 seen_by_j = sensed({xi[k] - xj[k], yi[k] - yj[k]}, seen);
        oij[k] = seen_by_i.x;
        oij[b + k] = seen_by_i.y;
        oji[k] = seen_by_j.x;
        oji[b + k] = seen_by_j.y;
      }
    }
  }

  // The peer headings from the new true poses (step 1 wrote the heading fields); measured
  // observations write them in 4b.
  if (!measured) {
    write_peer_heading_rows(io, k0, len, {s.robot_x.data(), s.robot_y.data(), s.robot_theta.data()},
                            next_obs);
  }

  // 3. Consensus (Jacobi): every robot reads its neighbours' old estimates from the state; the
  // new ones go to scratch and replace the old in step 4 (after every robot has read them).
  const float kappa = p.consensus_gain;
  // With an observation delay of k the neighbours' estimates are k steps old (they arrive with
  // their poses): the oldest slot of the estimate history.
  const std::int64_t oldest = (delay - 1) * nb;
  const float* const neighbour_rows[3] = {
      delay > 0 ? s.estimate_history_x.data() + oldest : s.estimate_x.data(),
      delay > 0 ? s.estimate_history_y.data() + oldest : s.estimate_y.data(),
      delay > 0 ? s.estimate_history_theta.data() + oldest : s.estimate_theta.data()};
  for (int i = 0; i < n_robots; ++i) {
    const std::int64_t at = i * b + k0;
    const float* __restrict ex = s.estimate_x.data() + at;
    const float* __restrict ey = s.estimate_y.data() + at;
    const float* __restrict et = s.estimate_theta.data() + at;
    const int first = model.neighbour_begin[static_cast<std::size_t>(i)];
    const int last = model.neighbour_begin[static_cast<std::size_t>(i) + 1];
    const float gain_i = model.informed_gain[static_cast<std::size_t>(i)];
    float* __restrict nx = row(kFixedRows + 3 * i + 0);
    float* __restrict ny = row(kFixedRows + 3 * i + 1);
    float* __restrict nt = row(kFixedRows + 3 * i + 2);
    // The degrees of the built-in graphs for small N (ring 2, complete N - 1, star, line) take
    // the fused loop; any other degree the generic one.
    const float* const ref_rows[6] = {rx, ry, rt, rvx, rvy, rw};
    const int* neighbours_of_i = model.neighbours.data() + first;
    switch (last - first) {
      case 1:
        consensus_fused<1>(neighbour_rows, b, k0, len, neighbours_of_i, ex, ey, et, ref_rows,
                           gain_i, kappa, dt, nx, ny, nt);
        continue;
      case 2:
        consensus_fused<2>(neighbour_rows, b, k0, len, neighbours_of_i, ex, ey, et, ref_rows,
                           gain_i, kappa, dt, nx, ny, nt);
        continue;
      case 3:
        consensus_fused<3>(neighbour_rows, b, k0, len, neighbours_of_i, ex, ey, et, ref_rows,
                           gain_i, kappa, dt, nx, ny, nt);
        continue;
      default:
        break;
    }
    float* __restrict sx = row(sum_x);
    float* __restrict sy = row(sum_y);
    float* __restrict st = row(sum_theta);
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) sx[k] = sy[k] = st[k] = 0.0F;
    for (int m = first; m < last; ++m) {
      const std::int64_t jat = model.neighbours[static_cast<std::size_t>(m)] * b + k0;
      const float* __restrict jx = neighbour_rows[0] + jat;
      const float* __restrict jy = neighbour_rows[1] + jat;
      const float* __restrict jt = neighbour_rows[2] + jat;
#pragma GCC ivdep
      for (std::int64_t k = 0; k < len; ++k) {
        const Estimate diff = estimate_difference({jx[k], jy[k], jt[k]}, {ex[k], ey[k], et[k]});
        sx[k] += diff.x;
        sy[k] += diff.y;
        st[k] += diff.theta;
      }
    }
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const ReferencePoint ref{rx[k], ry[k], rt[k], rvx[k], rvy[k], rw[k]};
      const Estimate next =
          consensus_finish({ex[k], ey[k], et[k]}, {sx[k], sy[k], st[k]}, gain_i, ref, kappa, dt);
      nx[k] = next.x;
      ny[k] = next.y;
      nt[k] = next.theta;
    }
  }

  // 4. Per robot: the new estimate into the state, desired point, errors, observation fields
  // 0 and 1 (2..5 were written in step 1), reward and return.
#pragma GCC ivdep
  for (std::int64_t k = 0; k < len; ++k) sum_e[k] = 0.0F;
  // Locals, not p.*: a store through a float pointer may alias params, which would make GCC
  // reload every weight in every iteration.
  const RewardWeights weights = reward_weights(p);
  const float near_gain = p.near_error_gain;
  const std::int64_t near_field = near_error_field(n_robots);
  for (int i = 0; i < n_robots; ++i) {
    const std::int64_t at = i * b + k0;
    const float* __restrict x = s.robot_x.data() + at;
    const float* __restrict y = s.robot_y.data() + at;
    const float* __restrict nx = row(kFixedRows + 3 * i + 0);
    const float* __restrict ny = row(kFixedRows + 3 * i + 1);
    const float* __restrict nt = row(kFixedRows + 3 * i + 2);
    float* __restrict ex = s.estimate_x.data() + at;
    float* __restrict ey = s.estimate_y.data() + at;
    float* __restrict et = s.estimate_theta.data() + at;
    const std::int32_t* __restrict close = counts + static_cast<std::int64_t>(i) * stride;
    float* __restrict o = next_obs + (i * obs_dim) * b + k0;
    const float* __restrict cs = o + 2 * b;
    const float* __restrict sn = o + 3 * b;
    const float* __restrict lax = o + 4 * b;
    const float* __restrict lay = o + 5 * b;
    float* __restrict rew = io.rewards + at;
    float* __restrict ret = s.episode_return.data() + at;
    const Vec2 f = p.offsets[static_cast<std::size_t>(i)];
    if (delay > 0) {
      // Every robot has read its neighbours' delayed estimates (step 3): this step's estimate
      // enters slot 0 of the history before the new one replaces it.
      float* hx = s.estimate_history_x.data() + at;
      float* hy = s.estimate_history_y.data() + at;
      float* ht = s.estimate_history_theta.data() + at;
      age_slots(hx, delay, nb, len);
      age_slots(hy, delay, nb, len);
      age_slots(ht, delay, nb, len);
#pragma GCC ivdep
      for (std::int64_t k = 0; k < len; ++k) {
        hx[k] = ex[k];
        hy[k] = ey[k];
        ht[k] = et[k];
      }
    }
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      ex[k] = nx[k];
      ey[k] = ny[k];
      et[k] = nt[k];
      const Vec2 desired = desired_position({nx[k], ny[k], nt[k]}, f);
      const Vec2 hand = hand_point(x[k], y[k], cs[k], sn[k], d);
      const float err_x = desired.x - hand.x;
      const float err_y = desired.y - hand.y;
      const float e = std::sqrt(err_x * err_x + err_y * err_y);
      sum_e[k] += e;
      o[0 * b + k] = err_x;
      o[1 * b + k] = err_y;
      const float r = agent_reward(e, close[k], {lax[k], lay[k]}, weights);
      rew[k] = r;
      ret[k] += r;
    }
    write_near_error_rows(o, b, len, near_field, near_gain);
  }

  // 4b. Measured observations: fields 0-3, 6.. and the optional fields again, from the poses the
  // robots observe (the reward, the errors and the pairs above stay on the true state); fields 4
  // and 5 stay.
  if (measured) {
    observe_rows(io, k0, len, measured_rows(io, k0, len, 1), next_obs, false);
  }

  // 5. Per-formation outputs and episode bookkeeping.
  const float inv_n = 1.0F / static_cast<float>(n_robots);
  const float threshold = p.formation_threshold;
  const std::int32_t horizon = p.horizon;
  float* __restrict error_out = io.formation_error + k0;
  std::int32_t* __restrict pairs_out = io.collision_pairs + k0;
  std::int32_t* __restrict steps_of = s.episode_step.data() + k0;
  float* __restrict min_dist = s.episode_min_distance.data() + k0;
  std::uint8_t* __restrict collided = s.episode_collided.data() + k0;
  float* __restrict ttf = s.episode_time_to_formation.data() + k0;
  std::uint8_t* __restrict ends = io.episode_end + k0;
#pragma GCC ivdep
  for (std::int64_t k = 0; k < len; ++k) {
    const float mean_error = sum_e[k] * inv_n;
    error_out[k] = mean_error;
    pairs_out[k] = pairs_col[k];
    const std::int32_t steps = steps_of[k] + 1;
    steps_of[k] = steps;
    const float distance = std::sqrt(min_d2[k]);
    min_dist[k] = distance < min_dist[k] ? distance : min_dist[k];
    collided[k] = static_cast<std::uint8_t>(collided[k] | (pairs_col[k] > 0 ? 1 : 0));
    const bool first_in_formation = ttf[k] < 0.0F && mean_error < threshold;
    ttf[k] = first_in_formation ? static_cast<float>(steps) * dt : ttf[k];
    ends[k] = steps >= horizon ? 1 : 0;
  }
  std::uint8_t any_end = 0;
  for (std::int64_t k = 0; k < len; ++k) any_end = static_cast<std::uint8_t>(any_end | ends[k]);
  if (any_end != 0) {
    for (std::int64_t k = 0; k < len; ++k) {
      if (ends[k] == 0) continue;
      const auto kk = static_cast<std::size_t>(k0 + k);
      io.completed_final_error[kk] = error_out[k];
      // The axle-centre error is reported only at an episode's end, so it is computed only
      // then: the desired points again from the new estimates (still in scratch), summed over
      // the robots in index order as the per-robot error is.
      float sum_axle = 0.0F;
      for (int i = 0; i < n_robots; ++i) {
        const std::int64_t at = i * b + k0 + k;
        const Vec2 desired =
            desired_position({row(kFixedRows + 3 * i + 0)[k], row(kFixedRows + 3 * i + 1)[k],
                              row(kFixedRows + 3 * i + 2)[k]},
                             p.offsets[static_cast<std::size_t>(i)]);
        const float px = desired.x - s.robot_x[static_cast<std::size_t>(at)];
        const float py = desired.y - s.robot_y[static_cast<std::size_t>(at)];
        sum_axle += std::sqrt(px * px + py * py);
      }
      io.completed_final_axle_error[kk] = sum_axle * inv_n;
      io.completed_min_distance[kk] = min_dist[k];
      io.completed_collided[kk] = collided[k];
      io.completed_time_to_formation[kk] = ttf[k];
      io.completed_episode_index[kk] = s.episode_index[kk];
      for (int i = 0; i < n_robots; ++i) {
        const auto at = static_cast<std::size_t>(i * b) + kk;
        io.completed_return[at] = s.episode_return[at];
      }
    }
  }
  *any_end_out = static_cast<std::uint8_t>(*any_end_out | any_end);
  return nonfinite;
}

[[gnu::always_inline]] inline void step_block_body(const StepBlockData& io, std::int64_t block,
                                                   const float* actions, float* next_obs) {
  alignas(64) float scratch[kScratchFloats];
  alignas(64) std::int32_t counts[kScratchFloats];
  const std::int64_t stride = chunk_length(io.model->num_robots);
  const std::int64_t begin = block * io.block_size;
  const std::int64_t end = std::min<std::int64_t>(begin + io.block_size, io.num_formations);
  std::uint64_t nonfinite = 0;
  std::uint8_t any_end = 0;
  for (std::int64_t k0 = begin; k0 < end; k0 += stride) {
    const std::int64_t len = std::min(stride, end - k0);
    nonfinite += step_chunk(io, k0, len, stride, actions, next_obs, scratch, counts, &any_end);
  }
  io.block_nonfinite[static_cast<std::size_t>(block)] = nonfinite;
  io.block_any_end[static_cast<std::size_t>(block)] = any_end;
}

// Every observation field of formations [k0, k0 + len) after a reset of all of them: from the
// state, or from the start's measurement when the observation is measured. A fresh episode has
// applied no action yet: fields 4 and 5 are zero.
[[gnu::always_inline]] inline void observe_body(const StepBlockData& io, std::int64_t block,
                                                float* obs) {
  const std::int64_t k0 = block * io.block_size;
  const std::int64_t len = std::min<std::int64_t>(io.block_size, io.num_formations - k0);
  const FormationState& s = *io.state;
  if (!measured_observations(io.model->params.deploy)) {
    observe_rows(io, k0, len, {s.robot_x.data(), s.robot_y.data(), s.robot_theta.data()}, obs,
                 true);
    return;
  }
  observe_rows(io, k0, len, measured_rows(io, k0, len, 0), obs, true);
}

}  // namespace
}  // namespace formation::envs::detail
