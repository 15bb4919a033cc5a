#include "formation/envs/formation_batch.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "formation/envs/robot_model.h"

namespace formation::envs {

namespace {

constexpr int kMaxFormations = 1 << 24;

// Per-block float scratch rows (each block_size long): e_i (N rows), then these.
enum FloatRow : int {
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
  sum_axle_error,
  min_distance2,
  desired_x,
  desired_y,
  num_float_rows
};

std::vector<float> sized(std::int64_t n, float value = 0.0F) {
  return std::vector<float>(static_cast<std::size_t>(n), value);
}

}  // namespace

FormationBatch::FormationBatch(const FormationParams& params, int num_formations,
                               std::uint64_t seed, rng::Stream stream, int block_size)
    : model_(make_model(params)), seed_(seed), stream_(stream) {
  if (num_formations < 1 || num_formations > kMaxFormations) {
    throw std::invalid_argument("num_formations: " + std::to_string(num_formations) +
                                " is outside the valid range 1.." + std::to_string(kMaxFormations));
  }
  if (block_size < 1 || block_size > 65536) {
    throw std::invalid_argument("block_size: " + std::to_string(block_size) +
                                " is outside the valid range 1..65536");
  }
  num_formations_ = num_formations;
  block_size_ = block_size;
  const std::int64_t b = num_formations;
  const std::int64_t nb = model_.num_robots * b;
  FormationState& s = state_;
  s.num_robots = model_.num_robots;
  s.num_formations = num_formations;
  for (std::vector<float>* v :
       {&s.robot_x, &s.robot_y, &s.robot_theta, &s.estimate_x, &s.estimate_y, &s.estimate_theta,
        &s.robot_cos, &s.robot_sin, &s.last_action_x, &s.last_action_y, &s.last_v, &s.last_omega,
        &s.episode_return, &next_estimate_x_, &next_estimate_y_, &next_estimate_theta_, &rewards_,
        &completed_return_}) {
    *v = sized(nb);
  }
  s.episode_step.assign(static_cast<std::size_t>(b), 0);
  s.episode_index.assign(static_cast<std::size_t>(b), 0);
  s.episode_min_distance = sized(b);
  s.episode_collided.assign(static_cast<std::size_t>(b), 0);
  s.episode_time_to_formation = sized(b, -1.0F);
  for (auto& buffer : observation_buffers_) buffer = sized(observation_size());
  terminal_.assign(static_cast<std::size_t>(b), 0);
  episode_end_.assign(static_cast<std::size_t>(b), 0);
  formation_error_ = sized(b);
  collision_pairs_.assign(static_cast<std::size_t>(b), 0);
  for (std::vector<float>* v : {&completed_final_error_, &completed_final_axle_error_,
                                &completed_min_distance_, &completed_time_to_formation_}) {
    *v = sized(b);
  }
  completed_collided_.assign(static_cast<std::size_t>(b), 0);
  completed_episode_index_.assign(static_cast<std::size_t>(b), 0);
  const std::int64_t blocks = par::num_blocks_for(b, block_size_);
  block_nonfinite_.assign(static_cast<std::size_t>(blocks), 0);
  block_fallbacks_.assign(static_cast<std::size_t>(blocks), 0);
  block_any_end_.assign(static_cast<std::size_t>(blocks), 0);
  block_scratch_ = sized(blocks * (model_.num_robots + num_float_rows) * block_size_);
  block_counts_.assign(static_cast<std::size_t>(blocks * (model_.num_robots + 1) * block_size_), 0);

  for (int k = 0; k < num_formations_; ++k) {
    if (!start_episode(k)) ++s.initial_state_fallbacks;
  }
  current_obs_ = 0;
  next_obs_ = 1;
  for (int k = 0; k < num_formations_; ++k) {
    write_observations_of(k, observation_buffers_[current_obs_].data());
  }
}

std::int64_t FormationBatch::action_size() const {
  return static_cast<std::int64_t>(model_.num_robots) * 2 * num_formations_;
}

std::int64_t FormationBatch::observation_size() const {
  return static_cast<std::int64_t>(model_.num_robots) * model_.observation_dim * num_formations_;
}

std::span<const float> FormationBatch::observations() const {
  return observation_buffers_[current_obs_];
}

std::span<const float> FormationBatch::next_observations() const {
  return observation_buffers_[next_obs_];
}

bool FormationBatch::start_episode(int k) {
  const FormationParams& p = model_.params;
  const int n = model_.num_robots;
  const std::int64_t b = num_formations_;
  FormationState& s = state_;
  const auto kk = static_cast<std::size_t>(k);
  const std::uint64_t episode = s.episode_index[kk];
  rng::Lane lane(seed_, stream_, static_cast<std::uint32_t>(k), episode << kEpisodeCounterShift);
  const ReferencePoint& start = model_.reference_table[0];
  const float w = p.initial_half_width;
  const float min_distance2 = p.initial_min_distance * p.initial_min_distance;
  // Draw all N poses, accept when every pair of axle centres is at least initial_min_distance
  // apart.
  bool accepted = false;
  float min_d2 = 0.0F;
  for (int attempt = 0; attempt < p.max_initial_attempts && !accepted; ++attempt) {
    for (int i = 0; i < n; ++i) {
      const auto at = static_cast<std::size_t>(i * b + k);
      s.robot_x[at] = start.x + lane.next_uniform(-w, w);
      s.robot_y[at] = start.y + lane.next_uniform(-w, w);
      s.robot_theta[at] = fastmath::wrap_angle(
          lane.next_uniform(-3.14159265358979323846F, 3.14159265358979323846F));
    }
    min_d2 = INFINITY;
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        const float dx = s.robot_x[static_cast<std::size_t>(j * b + k)] -
                         s.robot_x[static_cast<std::size_t>(i * b + k)];
        const float dy = s.robot_y[static_cast<std::size_t>(j * b + k)] -
                         s.robot_y[static_cast<std::size_t>(i * b + k)];
        min_d2 = std::min(min_d2, dx * dx + dy * dy);
      }
    }
    accepted = min_d2 >= min_distance2;
  }
  for (int i = 0; i < n; ++i) {
    const auto at = static_cast<std::size_t>(i * b + k);
    const fastmath::SinCos heading = fastmath::sincos(s.robot_theta[at]);
    s.robot_cos[at] = heading.cos;
    s.robot_sin[at] = heading.sin;
    const Estimate e =
        initial_estimate(s.robot_x[at], s.robot_y[at], p.offsets[static_cast<std::size_t>(i)]);
    s.estimate_x[at] = e.x;
    s.estimate_y[at] = e.y;
    s.estimate_theta[at] = e.theta;
    s.last_action_x[at] = 0.0F;
    s.last_action_y[at] = 0.0F;
    s.last_v[at] = 0.0F;
    s.last_omega[at] = 0.0F;
    s.episode_return[at] = 0.0F;
  }
  s.episode_step[kk] = 0;
  s.episode_min_distance[kk] = std::sqrt(min_d2);
  s.episode_collided[kk] = min_d2 < p.r_col * p.r_col ? 1 : 0;
  s.episode_time_to_formation[kk] = -1.0F;
  return accepted;
}

void FormationBatch::write_observations_of(int k, float* obs) const {
  const FormationParams& p = model_.params;
  const int n = model_.num_robots;
  const std::int64_t b = num_formations_;
  const FormationState& s = state_;
  for (int i = 0; i < n; ++i) {
    const auto at = static_cast<std::size_t>(i * b + k);
    const fastmath::SinCos sc = fastmath::sincos(s.robot_theta[at]);
    const Vec2 hand = hand_point(s.robot_x[at], s.robot_y[at], sc.cos, sc.sin, p.hand_offset);
    const Vec2 desired =
        desired_position({s.estimate_x[at], s.estimate_y[at], s.estimate_theta[at]},
                         p.offsets[static_cast<std::size_t>(i)]);
    write_observation(i, n, desired, hand, sc.cos, sc.sin,
                      {s.last_action_x[at], s.last_action_y[at]}, s.robot_x.data() + k,
                      s.robot_y.data() + k, b, p.sensing_radius,
                      obs + static_cast<std::int64_t>(i) * model_.observation_dim * b + k, b);
  }
}

void FormationBatch::step(const par::Executor& executor, std::span<const float> actions) {
  if (static_cast<std::int64_t>(actions.size()) != action_size()) {
    throw std::invalid_argument(
        "actions: " + std::to_string(actions.size()) +
        " floats, expected num_robots * 2 * num_formations = " + std::to_string(action_size()));
  }
  // The buffer for s' is one that observations() did not return (see the header).
  const int next = (current_obs_ + 1) % 3;
  float* next_obs = observation_buffers_[next].data();
  const std::int64_t blocks = par::num_blocks_for(num_formations_, block_size_);
  executor.for_each_block(blocks,
                          [&](std::int64_t block) { step_block(block, actions.data(), next_obs); });
  // Consensus double buffer: the new estimates become the state.
  std::swap(state_.estimate_x, next_estimate_x_);
  std::swap(state_.estimate_y, next_estimate_y_);
  std::swap(state_.estimate_theta, next_estimate_theta_);
  bool any_end = false;
  for (std::int64_t block = 0; block < blocks; ++block) {
    state_.nonfinite_actions += block_nonfinite_[static_cast<std::size_t>(block)];
    any_end = any_end || block_any_end_[static_cast<std::size_t>(block)] != 0;
  }
  next_obs_ = next;
  if (!any_end) {
    current_obs_ = next;
    return;
  }
  // Some formation ended: post-reset observations go to the third buffer.
  const int reset = 3 - current_obs_ - next;
  float* obs = observation_buffers_[reset].data();
  executor.for_each_block(blocks, [&](std::int64_t block) { finish_block(block, next_obs, obs); });
  for (std::int64_t block = 0; block < blocks; ++block) {
    state_.initial_state_fallbacks += block_fallbacks_[static_cast<std::size_t>(block)];
  }
  current_obs_ = reset;
}

void FormationBatch::step_block(std::int64_t block, const float* actions, float* next_obs) {
  const FormationParams& p = model_.params;
  const int n_robots = model_.num_robots;
  const std::int64_t b = num_formations_;
  const std::int64_t k0 = block * block_size_;
  const std::int64_t len = std::min<std::int64_t>(block_size_, b - k0);
  const std::int64_t obs_dim = model_.observation_dim;
  FormationState& s = state_;

  float* scratch = block_scratch_.data() + block * (n_robots + num_float_rows) * block_size_;
  std::int32_t* counts = block_counts_.data() + block * (n_robots + 1) * block_size_;
  const auto row = [&](int r) { return scratch + static_cast<std::int64_t>(r) * block_size_; };
  float* __restrict rx = row(ref_x);
  float* __restrict ry = row(ref_y);
  float* __restrict rt = row(ref_theta);
  float* __restrict rvx = row(ref_vx);
  float* __restrict rvy = row(ref_vy);
  float* __restrict rw = row(ref_omega);
  float* __restrict sum_e = row(sum_error);
  float* __restrict sum_axle = row(sum_axle_error);
  float* __restrict min_d2 = row(min_distance2);
  std::int32_t* __restrict pairs_col = counts + static_cast<std::int64_t>(n_robots) * block_size_;

  const float dt = p.dt;
  const float d = p.hand_offset;
  const float v_max = p.v_max;
  const float omega_max = p.omega_max;

  // The reference at each formation's current episode step (a gather, once per formation).
#pragma GCC ivdep
  for (std::int64_t k = 0; k < len; ++k) {
    const ReferencePoint& ref = model_.reference_table[static_cast<std::size_t>(
        s.episode_step[static_cast<std::size_t>(k0 + k)])];
    rx[k] = ref.x;
    ry[k] = ref.y;
    rt[k] = ref.theta;
    rvx[k] = ref.vx;
    rvy[k] = ref.vy;
    rw[k] = ref.omega;
  }

  // 1. Limits, conversion to (v, omega), exact unicycle integration.
  std::uint64_t nonfinite = 0;
  for (int i = 0; i < n_robots; ++i) {
    const std::int64_t at = i * b + k0;
    const float* __restrict ax = actions + (i * 2 + 0) * b + k0;
    const float* __restrict ay = actions + (i * 2 + 1) * b + k0;
    float* __restrict x = s.robot_x.data() + at;
    float* __restrict y = s.robot_y.data() + at;
    float* __restrict th = s.robot_theta.data() + at;
    float* __restrict cs = s.robot_cos.data() + at;
    float* __restrict sn = s.robot_sin.data() + at;
    float* __restrict lax = s.last_action_x.data() + at;
    float* __restrict lay = s.last_action_y.data() + at;
    float* __restrict lv = s.last_v.data() + at;
    float* __restrict lw = s.last_omega.data() + at;
    // Four short loops rather than one: one loop over everything runs out of SSE registers
    // and spills (measured 1.5x slower). Non-finite flags go to a scratch row (an in-loop
    // counter would keep the loop scalar).
    std::int32_t* __restrict flags = counts + static_cast<std::int64_t>(i) * block_size_;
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
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const Pose moved = integrate_unicycle({x[k], y[k], th[k]}, cs[k], sn[k], {lv[k], lw[k]}, dt);
      x[k] = moved.x;
      y[k] = moved.y;
      th[k] = moved.theta;
    }
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const fastmath::SinCos heading = fastmath::sincos(th[k]);
      cs[k] = heading.cos;
      sn[k] = heading.sin;
    }
    std::int32_t bad = 0;
    for (std::int64_t k = 0; k < len; ++k) bad += flags[k];
    nonfinite += static_cast<std::uint64_t>(bad);
  }
  block_nonfinite_[static_cast<std::size_t>(block)] = nonfinite;

  // 2. Consensus: every robot reads its neighbours' old estimates, writes its new one.
  for (int i = 0; i < n_robots; ++i) {
    const std::int64_t at = i * b + k0;
    const float* __restrict ex = s.estimate_x.data() + at;
    const float* __restrict ey = s.estimate_y.data() + at;
    const float* __restrict et = s.estimate_theta.data() + at;
    float* __restrict sx = row(sum_x);
    float* __restrict sy = row(sum_y);
    float* __restrict st = row(sum_theta);
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) sx[k] = sy[k] = st[k] = 0.0F;
    const int first = model_.neighbour_begin[static_cast<std::size_t>(i)];
    const int last = model_.neighbour_begin[static_cast<std::size_t>(i) + 1];
    for (int m = first; m < last; ++m) {
      const std::int64_t jat = model_.neighbours[static_cast<std::size_t>(m)] * b + k0;
      const float* __restrict jx = s.estimate_x.data() + jat;
      const float* __restrict jy = s.estimate_y.data() + jat;
      const float* __restrict jt = s.estimate_theta.data() + jat;
#pragma GCC ivdep
      for (std::int64_t k = 0; k < len; ++k) {
        const Estimate diff = estimate_difference({jx[k], jy[k], jt[k]}, {ex[k], ey[k], et[k]});
        sx[k] += diff.x;
        sy[k] += diff.y;
      }
#pragma GCC ivdep
      for (std::int64_t k = 0; k < len; ++k) {
        st[k] += estimate_difference({jx[k], jy[k], jt[k]}, {ex[k], ey[k], et[k]}).theta;
      }
    }
    const float gain_i = model_.informed_gain[static_cast<std::size_t>(i)];
    const float kappa = p.consensus_gain;
    float* __restrict nx = next_estimate_x_.data() + at;
    float* __restrict ny = next_estimate_y_.data() + at;
    float* __restrict nt = next_estimate_theta_.data() + at;
    // One loop per component (the compiler drops the other two components' arithmetic):
    // fewer live pointers, no spills.
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const ReferencePoint ref{rx[k], ry[k], rt[k], rvx[k], rvy[k], rw[k]};
      nx[k] =
          consensus_finish({ex[k], ey[k], et[k]}, {sx[k], sy[k], st[k]}, gain_i, ref, kappa, dt).x;
    }
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const ReferencePoint ref{rx[k], ry[k], rt[k], rvx[k], rvy[k], rw[k]};
      ny[k] =
          consensus_finish({ex[k], ey[k], et[k]}, {sx[k], sy[k], st[k]}, gain_i, ref, kappa, dt).y;
    }
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const ReferencePoint ref{rx[k], ry[k], rt[k], rvx[k], rvy[k], rw[k]};
      nt[k] = consensus_finish({ex[k], ey[k], et[k]}, {sx[k], sy[k], st[k]}, gain_i, ref, kappa, dt)
                  .theta;
    }
  }

  // 3. Errors and the first six observation fields of every agent.
#pragma GCC ivdep
  for (std::int64_t k = 0; k < len; ++k) {
    sum_e[k] = 0.0F;
    sum_axle[k] = 0.0F;
    min_d2[k] = INFINITY;
    pairs_col[k] = 0;
  }
  for (int i = 0; i < n_robots; ++i) {
    const std::int64_t at = i * b + k0;
    const float* __restrict x = s.robot_x.data() + at;
    const float* __restrict y = s.robot_y.data() + at;
    const float* __restrict cs = s.robot_cos.data() + at;
    const float* __restrict sn = s.robot_sin.data() + at;
    const float* __restrict lax = s.last_action_x.data() + at;
    const float* __restrict lay = s.last_action_y.data() + at;
    const float* __restrict nx = next_estimate_x_.data() + at;
    const float* __restrict ny = next_estimate_y_.data() + at;
    const float* __restrict nt = next_estimate_theta_.data() + at;
    float* __restrict err = row(num_float_rows + i);
    std::int32_t* __restrict close = counts + static_cast<std::int64_t>(i) * block_size_;
    float* __restrict o = next_obs + (i * obs_dim) * b + k0;
    const Vec2 f = p.offsets[static_cast<std::size_t>(i)];
    float* __restrict pdx = row(desired_x);
    float* __restrict pdy = row(desired_y);
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const Vec2 desired = desired_position({nx[k], ny[k], nt[k]}, f);
      pdx[k] = desired.x;
      pdy[k] = desired.y;
    }
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const Vec2 hand = hand_point(x[k], y[k], cs[k], sn[k], d);
      const Vec2 desired{pdx[k], pdy[k]};
      const float ex = desired.x - hand.x;
      const float ey = desired.y - hand.y;
      const float e = std::sqrt(ex * ex + ey * ey);
      err[k] = e;
      sum_e[k] += e;
      o[0 * b + k] = ex;
      o[1 * b + k] = ey;
    }
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const float px = pdx[k] - x[k];
      const float py = pdy[k] - y[k];
      sum_axle[k] += std::sqrt(px * px + py * py);
    }
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      close[k] = 0;
      o[2 * b + k] = cs[k];
      o[3 * b + k] = sn[k];
      o[4 * b + k] = lax[k];
      o[5 * b + k] = lay[k];
    }
  }

  // 4. Pairs: safety-zone counts, collisions, minimum distance, relative-position fields.
  const float r_safe2 = p.r_safe * p.r_safe;
  const float r_col2 = p.r_col * p.r_col;
  const float sensing = p.sensing_radius;
  for (int i = 0; i < n_robots; ++i) {
    for (int j = i + 1; j < n_robots; ++j) {
      const float* __restrict xi = s.robot_x.data() + i * b + k0;
      const float* __restrict yi = s.robot_y.data() + i * b + k0;
      const float* __restrict xj = s.robot_x.data() + j * b + k0;
      const float* __restrict yj = s.robot_y.data() + j * b + k0;
      std::int32_t* __restrict close_i = counts + static_cast<std::int64_t>(i) * block_size_;
      std::int32_t* __restrict close_j = counts + static_cast<std::int64_t>(j) * block_size_;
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
      }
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

  // 5. Rewards and episode returns.
  const RewardWeights weights = reward_weights(p);
  for (int i = 0; i < n_robots; ++i) {
    const std::int64_t at = i * b + k0;
    const float* __restrict err = row(num_float_rows + i);
    const std::int32_t* __restrict close = counts + static_cast<std::int64_t>(i) * block_size_;
    const float* __restrict lax = s.last_action_x.data() + at;
    const float* __restrict lay = s.last_action_y.data() + at;
    float* __restrict rew = rewards_.data() + at;
    float* __restrict ret = s.episode_return.data() + at;
#pragma GCC ivdep
    for (std::int64_t k = 0; k < len; ++k) {
      const float r = agent_reward(err[k], close[k], {lax[k], lay[k]}, weights);
      rew[k] = r;
      ret[k] += r;
    }
  }

  // 6. Per-formation outputs and episode bookkeeping.
  const float inv_n = 1.0F / static_cast<float>(n_robots);
  const float threshold = p.formation_threshold;
  const std::int32_t horizon = p.horizon;
  float* __restrict error_out = formation_error_.data() + k0;
  std::int32_t* __restrict pairs_out = collision_pairs_.data() + k0;
  std::int32_t* __restrict steps_of = s.episode_step.data() + k0;
  float* __restrict min_dist = s.episode_min_distance.data() + k0;
  std::uint8_t* __restrict collided = s.episode_collided.data() + k0;
  float* __restrict ttf = s.episode_time_to_formation.data() + k0;
  std::uint8_t* __restrict terminal = terminal_.data() + k0;
  std::uint8_t* __restrict ends = episode_end_.data() + k0;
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
    terminal[k] = 0;
    ends[k] = steps >= horizon ? 1 : 0;
  }
  std::uint8_t any_end = 0;
  for (std::int64_t k = 0; k < len; ++k) any_end = static_cast<std::uint8_t>(any_end | ends[k]);
  if (any_end != 0) {
    for (std::int64_t k = 0; k < len; ++k) {
      if (ends[k] == 0) continue;
      const auto kk = static_cast<std::size_t>(k0 + k);
      completed_final_error_[kk] = error_out[k];
      completed_final_axle_error_[kk] = sum_axle[k] * inv_n;
      completed_min_distance_[kk] = min_dist[k];
      completed_collided_[kk] = collided[k];
      completed_time_to_formation_[kk] = ttf[k];
      completed_episode_index_[kk] = s.episode_index[kk];
      for (int i = 0; i < n_robots; ++i) {
        const auto at = static_cast<std::size_t>(i * b) + kk;
        completed_return_[at] = s.episode_return[at];
      }
    }
  }
  block_any_end_[static_cast<std::size_t>(block)] = any_end;
}

void FormationBatch::finish_block(std::int64_t block, const float* next_obs, float* obs) {
  const std::int64_t b = num_formations_;
  const std::int64_t k0 = block * block_size_;
  const std::int64_t len = std::min<std::int64_t>(block_size_, b - k0);
  const std::int64_t rows = static_cast<std::int64_t>(model_.num_robots) * model_.observation_dim;
  for (std::int64_t r = 0; r < rows; ++r) {
    std::memcpy(obs + r * b + k0, next_obs + r * b + k0,
                static_cast<std::size_t>(len) * sizeof(float));
  }
  std::uint64_t fallbacks = 0;
  for (std::int64_t k = k0; k < k0 + len; ++k) {
    if (episode_end_[static_cast<std::size_t>(k)] == 0) continue;
    ++state_.episode_index[static_cast<std::size_t>(k)];
    if (!start_episode(static_cast<int>(k))) ++fallbacks;
    write_observations_of(static_cast<int>(k), obs);
  }
  block_fallbacks_[static_cast<std::size_t>(block)] = fallbacks;
}

void FormationBatch::reset_all() {
  for (int k = 0; k < num_formations_; ++k) {
    ++state_.episode_index[static_cast<std::size_t>(k)];
    if (!start_episode(k)) ++state_.initial_state_fallbacks;
  }
  std::fill(terminal_.begin(), terminal_.end(), 0);
  std::fill(episode_end_.begin(), episode_end_.end(), 0);
  std::fill(rewards_.begin(), rewards_.end(), 0.0F);
  std::fill(formation_error_.begin(), formation_error_.end(), 0.0F);
  std::fill(collision_pairs_.begin(), collision_pairs_.end(), 0);
  for (auto& buffer : observation_buffers_) std::fill(buffer.begin(), buffer.end(), 0.0F);
  current_obs_ = 0;
  next_obs_ = 1;
  for (int k = 0; k < num_formations_; ++k) {
    write_observations_of(k, observation_buffers_[current_obs_].data());
  }
}

RobotSnapshot FormationBatch::robot(int i, int k) const {
  if (i < 0 || i >= model_.num_robots || k < 0 || k >= num_formations_) {
    throw std::invalid_argument("robot: (" + std::to_string(i) + ", " + std::to_string(k) +
                                ") is outside the valid range (0.." +
                                std::to_string(model_.num_robots - 1) + ", 0.." +
                                std::to_string(num_formations_ - 1) + ")");
  }
  const auto at = static_cast<std::size_t>(i) * static_cast<std::size_t>(num_formations_) +
                  static_cast<std::size_t>(k);
  const FormationState& s = state_;
  RobotSnapshot r;
  r.pose = {s.robot_x[at], s.robot_y[at], s.robot_theta[at]};
  r.hand =
      hand_point(r.pose.x, r.pose.y, s.robot_cos[at], s.robot_sin[at], model_.params.hand_offset);
  r.estimate = {s.estimate_x[at], s.estimate_y[at], s.estimate_theta[at]};
  r.desired = desired_position(r.estimate, model_.params.offsets[static_cast<std::size_t>(i)]);
  r.last_action = {s.last_action_x[at], s.last_action_y[at]};
  r.last_twist = {s.last_v[at], s.last_omega[at]};
  return r;
}

EpisodeSummary FormationBatch::completed_episode(int k) const {
  if (k < 0 || k >= num_formations_) {
    throw std::invalid_argument("formation: " + std::to_string(k) +
                                " is outside the valid range 0.." +
                                std::to_string(num_formations_ - 1));
  }
  const auto kk = static_cast<std::size_t>(k);
  EpisodeSummary e;
  e.episode = completed_episode_index_[kk];
  float sum = 0.0F;
  for (int i = 0; i < model_.num_robots; ++i) {
    sum +=
        completed_return_[static_cast<std::size_t>(i) * static_cast<std::size_t>(num_formations_) +
                          kk];
  }
  e.mean_return = sum / static_cast<float>(model_.num_robots);
  e.final_error = completed_final_error_[kk];
  e.final_axle_error = completed_final_axle_error_[kk];
  e.collided = completed_collided_[kk] != 0;
  e.min_distance = completed_min_distance_[kk];
  e.time_to_formation = completed_time_to_formation_[kk];
  return e;
}

void FormationBatch::restore(const FormationState& saved) {
  const std::size_t b = static_cast<std::size_t>(num_formations_);
  const std::size_t nb = static_cast<std::size_t>(model_.num_robots) * b;
  bool ok = saved.num_robots == model_.num_robots && saved.num_formations == num_formations_;
  for (const std::vector<float>* v :
       {&saved.robot_x, &saved.robot_y, &saved.robot_theta, &saved.estimate_x, &saved.estimate_y,
        &saved.estimate_theta, &saved.last_action_x, &saved.last_action_y, &saved.last_v,
        &saved.last_omega, &saved.episode_return}) {
    ok = ok && v->size() == nb;
  }
  ok = ok && saved.episode_step.size() == b && saved.episode_index.size() == b &&
       saved.episode_min_distance.size() == b && saved.episode_collided.size() == b &&
       saved.episode_time_to_formation.size() == b;
  if (!ok) {
    throw std::invalid_argument(
        "env state: " + std::to_string(saved.num_robots) + " robots x " +
        std::to_string(saved.num_formations) + " formations does not match the batch's " +
        std::to_string(model_.num_robots) + " x " + std::to_string(num_formations_));
  }
  const auto finite_field = [](const char* name, const std::vector<float>& v, float limit) {
    for (std::size_t at = 0; at < v.size(); ++at) {
      if (!(std::fabs(v[at]) <= limit)) {  // false for NaN too
        throw std::invalid_argument(
            "env state: " + std::string(name) + "[" + std::to_string(at) +
            "] = " + format_value(static_cast<double>(v[at])) +
            (limit < 4.0F ? " is outside the valid range [-pi, pi]" : " is not finite"));
      }
    }
  };
  const float pi = 3.14159265358979323846F;
  const float any = std::numeric_limits<float>::max();
  finite_field("robot_x", saved.robot_x, any);
  finite_field("robot_y", saved.robot_y, any);
  finite_field("robot_theta", saved.robot_theta, pi);
  finite_field("estimate_x", saved.estimate_x, any);
  finite_field("estimate_y", saved.estimate_y, any);
  finite_field("estimate_theta", saved.estimate_theta, pi);
  finite_field("last_action_x", saved.last_action_x, any);
  finite_field("last_action_y", saved.last_action_y, any);
  finite_field("last_v", saved.last_v, any);
  finite_field("last_omega", saved.last_omega, any);
  finite_field("episode_return", saved.episode_return, any);
  for (std::int32_t step : saved.episode_step) {
    if (step < 0 || step >= model_.params.horizon) {
      throw std::invalid_argument("env state: episode_step " + std::to_string(step) +
                                  " is outside the valid range 0.." +
                                  std::to_string(model_.params.horizon - 1));
    }
  }
  state_ = saved;
  state_.robot_cos.resize(nb);
  state_.robot_sin.resize(nb);
  for (std::size_t at = 0; at < nb; ++at) {
    const fastmath::SinCos heading = fastmath::sincos(state_.robot_theta[at]);
    state_.robot_cos[at] = heading.cos;
    state_.robot_sin[at] = heading.sin;
  }
  current_obs_ = 0;
  next_obs_ = 1;
  std::fill(observation_buffers_[1].begin(), observation_buffers_[1].end(), 0.0F);
  for (int k = 0; k < num_formations_; ++k) {
    write_observations_of(k, observation_buffers_[current_obs_].data());
  }
}

}  // namespace formation::envs
