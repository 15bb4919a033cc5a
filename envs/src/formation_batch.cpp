#include "formation/envs/formation_batch.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "formation/envs/deploy_effects.h"
#include "formation/envs/formation_params_schema.h"
#include "formation/envs/robot_model.h"
#include "step_kernel.h"

namespace formation::envs {

namespace {

constexpr int kMaxFormations = 1 << 24;

SpreadVector<float> sized(std::int64_t n, float value = 0.0F) {
  return SpreadVector<float>(static_cast<std::size_t>(n), value);
}

}  // namespace

std::int64_t state_rows(const FormationParams& params, StateRows rows) {
  const std::int64_t n = params.num_robots;
  const DeployEffects& fx = params.deploy;
  switch (rows) {
    case StateRows::formation:
      return 1;
    case StateRows::robot:
      return n;
    case StateRows::gate:
      return fx.gate ? n : 0;
    case StateRows::delay_slots:
      return fx.observation_delay_steps * n;
    case StateRows::latency_slots:
      return fx.actuation_latency_max_steps * n;
    case StateRows::latency:
      return actuation_latency_on(fx) ? n : 0;
    case StateRows::scale:
      return actuation_scale_on(fx) ? n : 0;
  }
  return 0;
}

FormationBatch::FormationBatch(const FormationParams& params, int num_formations,
                               std::uint64_t seed, rng::Stream stream, int block_size,
                               KernelIsa isa)
    : model_(make_model(params)), seed_(seed), stream_(stream) {
  kernel_isa_ = resolve_kernel_isa(isa);
  switch (kernel_isa_) {
#if FORMATION_ENVS_X86_KERNELS
    case KernelIsa::avx2:
      step_kernel_ = detail::step_block_avx2;
      observe_kernel_ = detail::observe_block_avx2;
      break;
    case KernelIsa::avx512:
      step_kernel_ = detail::step_block_avx512;
      observe_kernel_ = detail::observe_block_avx512;
      break;
#endif
    default:
      step_kernel_ = detail::step_block_baseline;
      observe_kernel_ = detail::observe_block_baseline;
      break;
  }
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
  for (SpreadVector<float>* v :
       {&s.robot_x, &s.robot_y, &s.robot_theta, &s.estimate_x, &s.estimate_y, &s.estimate_theta,
        &s.last_v, &s.last_omega, &s.episode_return, &rewards_, &completed_return_}) {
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
  for (SpreadVector<float>* v : {&completed_final_error_, &completed_final_axle_error_,
                                 &completed_min_distance_, &completed_time_to_formation_}) {
    *v = sized(b);
  }
  completed_collided_.assign(static_cast<std::size_t>(b), 0);
  completed_episode_index_.assign(static_cast<std::size_t>(b), 0);
  // The deploy effects' arrays, each empty while its effect is off.
  for_each_state_array(s, [&](const StateArrayInfo& info, auto& v) {
    if (info.deploy_effect())
      v.assign(static_cast<std::size_t>(state_rows(params, info.rows) * b), {});
  });
  const DeployEffects& fx = model_.params.deploy;
  if (pose_noise_on(fx) && fx.observation_delay_steps == 0) {
    for (SpreadVector<float>* v : {&measured_x_, &measured_y_, &measured_theta_}) *v = sized(nb);
  }
  const std::int64_t blocks = par::num_blocks_for(b, block_size_);
  block_nonfinite_.assign(static_cast<std::size_t>(blocks), 0);
  block_fallbacks_.assign(static_cast<std::size_t>(blocks), 0);
  block_any_end_.assign(static_cast<std::size_t>(blocks), 0);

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
    const Estimate e =
        initial_estimate(s.robot_x[at], s.robot_y[at], p.offsets[static_cast<std::size_t>(i)]);
    s.estimate_x[at] = e.x;
    s.estimate_y[at] = e.y;
    s.estimate_theta[at] = e.theta;
    s.last_v[at] = 0.0F;
    s.last_omega[at] = 0.0F;
    s.episode_return[at] = 0.0F;
  }
  start_deploy_effects(k);
  s.episode_step[kk] = 0;
  s.episode_min_distance[kk] = std::sqrt(min_d2);
  s.episode_collided[kk] = min_d2 < p.r_col * p.r_col ? 1 : 0;
  s.episode_time_to_formation[kk] = -1.0F;
  return accepted;
}

void FormationBatch::start_deploy_effects(int k) {
  const DeployEffects& fx = model_.params.deploy;
  const int n = model_.num_robots;
  const std::int64_t b = num_formations_;
  const std::int64_t nb = n * b;
  FormationState& s = state_;
  const std::uint64_t episode = s.episode_index[static_cast<std::size_t>(k)];
  const std::uint32_t lane = effect_lane_index(stream_, static_cast<std::uint32_t>(k));
  const auto slot = [&](int q, std::int64_t at) { return static_cast<std::size_t>(q * nb + at); };
  for (int i = 0; i < n; ++i) {
    const std::int64_t at = i * b + k;
    const auto a = static_cast<std::size_t>(at);
    // The robot starts at rest (the gate's last output and every queued command are zero); the
    // delayed observation reads the start's measurement and the initial estimates until the
    // episode has run for the delay.
    if (fx.gate) {
      s.gate_v[a] = 0.0F;
      s.gate_omega[a] = 0.0F;
    }
    const Pose start{s.robot_x[a], s.robot_y[a], s.robot_theta[a]};
    const Pose seen = pose_noise_on(fx)
                          ? measured_pose(start, seed_, lane, pose_noise_counter(episode, 0, n, i),
                                          fx.pose_noise_xy, fx.pose_noise_theta)
                          : start;
    for (int q = 0; q < fx.observation_delay_steps; ++q) {
      s.pose_history_x[slot(q, at)] = seen.x;
      s.pose_history_y[slot(q, at)] = seen.y;
      s.pose_history_theta[slot(q, at)] = seen.theta;
      s.estimate_history_x[slot(q, at)] = s.estimate_x[a];
      s.estimate_history_y[slot(q, at)] = s.estimate_y[a];
      s.estimate_history_theta[slot(q, at)] = s.estimate_theta[a];
    }
    for (int q = 0; q < fx.actuation_latency_max_steps; ++q) {
      s.command_v[slot(q, at)] = 0.0F;
      s.command_omega[slot(q, at)] = 0.0F;
    }
    if (actuation_latency_on(fx) || actuation_scale_on(fx)) {
      const Actuation drawn = draw_actuation(fx, seed_, lane, episode, i);
      if (actuation_latency_on(fx)) s.actuation_latency[a] = drawn.latency;
      if (actuation_scale_on(fx)) s.actuation_scale[a] = drawn.scale;
    }
  }
}

Pose FormationBatch::observed_pose(int i, int k) const {
  const DeployEffects& fx = model_.params.deploy;
  const FormationState& s = state_;
  const std::int64_t b = num_formations_;
  const auto at = static_cast<std::size_t>(i * b + k);
  if (fx.observation_delay_steps > 0) {
    const auto oldest =
        static_cast<std::size_t>((fx.observation_delay_steps - 1) * model_.num_robots * b) + at;
    return {s.pose_history_x[oldest], s.pose_history_y[oldest], s.pose_history_theta[oldest]};
  }
  const Pose truth{s.robot_x[at], s.robot_y[at], s.robot_theta[at]};
  if (!pose_noise_on(fx)) return truth;
  const auto kk = static_cast<std::size_t>(k);
  return measured_pose(
      truth, seed_, effect_lane_index(stream_, static_cast<std::uint32_t>(k)),
      pose_noise_counter(s.episode_index[kk], s.episode_step[kk], model_.num_robots, i),
      fx.pose_noise_xy, fx.pose_noise_theta);
}

void FormationBatch::write_observations_of(int k, float* obs, const float* last_action_x,
                                           const float* last_action_y) const {
  const FormationParams& p = model_.params;
  const int n = model_.num_robots;
  const std::int64_t b = num_formations_;
  const FormationState& s = state_;
  float xs[max_robots];
  float ys[max_robots];
  float thetas[max_robots];
  for (int i = 0; i < n; ++i) {
    const Pose seen = observed_pose(i, k);
    xs[i] = seen.x;
    ys[i] = seen.y;
    thetas[i] = seen.theta;
  }
  for (int i = 0; i < n; ++i) {
    const auto at = static_cast<std::size_t>(i * b + k);
    const fastmath::SinCos sc = fastmath::sincos(thetas[i]);
    const Vec2 hand = hand_point(xs[i], ys[i], sc.cos, sc.sin, p.hand_offset);
    const Vec2 desired =
        desired_position({s.estimate_x[at], s.estimate_y[at], s.estimate_theta[at]},
                         p.offsets[static_cast<std::size_t>(i)]);
    const Vec2 last_action =
        last_action_x == nullptr ? Vec2{0.0F, 0.0F} : Vec2{last_action_x[at], last_action_y[at]};
    write_observation(i, n, desired, hand, sc.cos, sc.sin, last_action, xs, ys, thetas, 1,
                      observation_options(p),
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
  detail::StepBlockData data = step_data();
  data.observations = observation_buffers_[current_obs_].data();
  executor.for_each_block(
      blocks, [&](std::int64_t block) { step_kernel_(data, block, actions.data(), next_obs); });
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
  executor.for_each_block(blocks,
                          [&](std::int64_t block) { finish_block(data, block, next_obs, obs); });
  for (std::int64_t block = 0; block < blocks; ++block) {
    state_.initial_state_fallbacks += block_fallbacks_[static_cast<std::size_t>(block)];
  }
  current_obs_ = reset;
}

detail::StepBlockData FormationBatch::step_data() {
  detail::StepBlockData d;
  d.model = &model_;
  d.num_formations = num_formations_;
  d.block_size = block_size_;
  d.state = &state_;
  d.rewards = rewards_.data();
  d.record_twist = record_twist_;
  d.episode_end = episode_end_.data();
  d.formation_error = formation_error_.data();
  d.collision_pairs = collision_pairs_.data();
  d.completed_return = completed_return_.data();
  d.completed_final_error = completed_final_error_.data();
  d.completed_final_axle_error = completed_final_axle_error_.data();
  d.completed_min_distance = completed_min_distance_.data();
  d.completed_time_to_formation = completed_time_to_formation_.data();
  d.completed_collided = completed_collided_.data();
  d.completed_episode_index = completed_episode_index_.data();
  d.block_nonfinite = block_nonfinite_.data();
  d.block_any_end = block_any_end_.data();
  d.seed = seed_;
  d.starts = stream_;
  d.measured_x = measured_x_.data();
  d.measured_y = measured_y_.data();
  d.measured_theta = measured_theta_.data();
  return d;
}

void FormationBatch::finish_block(const detail::StepBlockData& data, std::int64_t block,
                                  const float* next_obs, float* obs) {
  const std::int64_t b = num_formations_;
  const std::int64_t k0 = block * block_size_;
  const std::int64_t len = std::min<std::int64_t>(block_size_, b - k0);
  std::uint8_t all_ended = 1;
  for (std::int64_t k = k0; k < k0 + len; ++k) {
    all_ended = static_cast<std::uint8_t>(all_ended & episode_end_[static_cast<std::size_t>(k)]);
  }
  std::uint64_t fallbacks = 0;
  if (all_ended != 0) {
    // The usual case (formations that started together end together): new starts, then every
    // observation of the block from the state in vectorized loops; nothing to copy.
    for (std::int64_t k = k0; k < k0 + len; ++k) {
      ++state_.episode_index[static_cast<std::size_t>(k)];
      if (!start_episode(static_cast<int>(k))) ++fallbacks;
    }
    observe_kernel_(data, block, obs);
  } else {
    const std::int64_t rows = static_cast<std::int64_t>(model_.num_robots) * model_.observation_dim;
    for (std::int64_t r = 0; r < rows; ++r) {
      std::memcpy(obs + r * b + k0, next_obs + r * b + k0,
                  static_cast<std::size_t>(len) * sizeof(float));
    }
    for (std::int64_t k = k0; k < k0 + len; ++k) {
      if (episode_end_[static_cast<std::size_t>(k)] == 0) continue;
      ++state_.episode_index[static_cast<std::size_t>(k)];
      if (!start_episode(static_cast<int>(k))) ++fallbacks;
      write_observations_of(static_cast<int>(k), obs);
    }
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
  const fastmath::SinCos heading = fastmath::sincos(r.pose.theta);  // the observed cos/sin
  r.hand = hand_point(r.pose.x, r.pose.y, heading.cos, heading.sin, model_.params.hand_offset);
  r.estimate = {s.estimate_x[at], s.estimate_y[at], s.estimate_theta[at]};
  r.desired = desired_position(r.estimate, model_.params.offsets[static_cast<std::size_t>(i)]);
  const std::span<const float> obs = observations();
  const std::size_t field = (static_cast<std::size_t>(i) * model_.observation_dim + 4) *
                                static_cast<std::size_t>(num_formations_) +
                            static_cast<std::size_t>(k);
  r.last_action = {obs[field], obs[field + static_cast<std::size_t>(num_formations_)]};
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
  if (saved.num_robots != model_.num_robots || saved.num_formations != num_formations_) {
    throw std::invalid_argument(
        "env state: " + std::to_string(saved.num_robots) + " robots x " +
        std::to_string(saved.num_formations) + " formations does not match the batch's " +
        std::to_string(model_.num_robots) + " x " + std::to_string(num_formations_));
  }
  const float pi = 3.14159265358979323846F;
  const DeployEffects& fx = model_.params.deploy;
  for_each_state_array(saved, [&](const StateArrayInfo& info, const auto& v) {
    const auto expected = static_cast<std::size_t>(state_rows(model_.params, info.rows)) * b;
    if (v.size() != expected) {
      // The likely slips: passing state() (where the last actions are empty), or a state saved
      // with other deploy effects.
      const bool live_state = v.empty() && std::string(info.name).starts_with("last_action");
      throw std::invalid_argument(
          "env state: " + std::string(info.name) + " has " + std::to_string(v.size()) +
          " values, expected " + std::to_string(expected) +
          (live_state ? " (state() holds no last actions; restore takes saved_state())" : "") +
          (info.deploy_effect() ? " (the state of a deploy effect: saved with other effects?)"
                                : ""));
    }
    if constexpr (std::is_same_v<typename std::decay_t<decltype(v)>::value_type, float>) {
      const float limit = info.angle ? pi : std::numeric_limits<float>::max();
      for (std::size_t at = 0; at < v.size(); ++at) {
        if (!(std::fabs(v[at]) <= limit)) {  // false for NaN too
          throw std::invalid_argument(
              "env state: " + std::string(info.name) + "[" + std::to_string(at) +
              "] = " + format_value(static_cast<double>(v[at])) +
              (info.angle ? " is outside the valid range [-pi, pi]" : " is not finite"));
        }
      }
    }
  });
  for (std::int32_t step : saved.episode_step) {
    if (step < 0 || step >= model_.params.horizon) {
      throw std::invalid_argument("env state: episode_step " + std::to_string(step) +
                                  " is outside the valid range 0.." +
                                  std::to_string(model_.params.horizon - 1));
    }
  }
  for (std::int32_t latency : saved.actuation_latency) {
    if (latency < fx.actuation_latency_min_steps || latency > fx.actuation_latency_max_steps) {
      throw std::invalid_argument("env state: actuation_latency " + std::to_string(latency) +
                                  " is outside the valid range " +
                                  std::to_string(fx.actuation_latency_min_steps) + ".." +
                                  std::to_string(fx.actuation_latency_max_steps));
    }
  }
  state_ = saved;
  current_obs_ = 0;
  next_obs_ = 1;
  std::fill(observation_buffers_[1].begin(), observation_buffers_[1].end(), 0.0F);
  for (int k = 0; k < num_formations_; ++k) {
    write_observations_of(k, observation_buffers_[current_obs_].data(), saved.last_action_x.data(),
                          saved.last_action_y.data());
  }
  // Their home from now on is the observations (see FormationState).
  state_.last_action_x = SpreadVector<float>();
  state_.last_action_y = SpreadVector<float>();
}

FormationState FormationBatch::saved_state() const {
  FormationState saved = state_;
  const std::size_t b = static_cast<std::size_t>(num_formations_);
  const std::size_t od = static_cast<std::size_t>(model_.observation_dim);
  const std::span<const float> obs = observations();
  saved.last_action_x.resize(static_cast<std::size_t>(model_.num_robots) * b);
  saved.last_action_y.resize(saved.last_action_x.size());
  for (std::size_t i = 0; i < static_cast<std::size_t>(model_.num_robots); ++i) {
    std::copy_n(obs.begin() + static_cast<std::ptrdiff_t>((i * od + 4) * b), b,
                saved.last_action_x.begin() + static_cast<std::ptrdiff_t>(i * b));
    std::copy_n(obs.begin() + static_cast<std::ptrdiff_t>((i * od + 5) * b), b,
                saved.last_action_y.begin() + static_cast<std::ptrdiff_t>(i * b));
  }
  return saved;
}

}  // namespace formation::envs
