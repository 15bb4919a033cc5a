// FormationBatch runs the shared env test set (env_conformance.h): its reference is the scalar
// reference step (reference_step.h) over every formation, with the episode accumulators and
// summaries kept here the way design.md defines them; its checkpoint is the env's own section
// (batch_checkpoint.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "env_conformance.h"
#include "formation/core/checkpoint_file.h"
#include "formation/envs/batch_checkpoint.h"
#include "formation/envs/deploy_effects.h"
#include "formation/envs/formation_batch.h"
#include "formation/envs/reference_step.h"

namespace formation::envs {
namespace {

using conformance::Record;

// One step's results in the batch's layout; completed_* hold zeros (a default summary) where no
// episode ended, since the batch's are valid only where episode_end[k].
struct StepOutputs {
  std::vector<float> next_observations, rewards, formation_error, completed_return;
  std::vector<std::uint8_t> terminal, episode_end;
  std::vector<std::int32_t> collision_pairs;
  std::vector<EpisodeSummary> completed;
};

Record record_of(std::span<const float> observations, const StepOutputs& out,
                 const FormationState& state) {
  using namespace conformance;
  Record r;
  add_state<float>(r, "observations", observations);
  add_output<float>(r, "next_observations", out.next_observations);
  add_output<float>(r, "rewards", out.rewards);
  add_output<std::uint8_t>(r, "terminal", out.terminal);
  add_output<std::uint8_t>(r, "episode_end", out.episode_end);
  add_output<float>(r, "formation_error", out.formation_error);
  add_output<std::int32_t>(r, "collision_pairs", out.collision_pairs);
  std::vector<std::uint64_t> episode;
  std::vector<float> mean_return, final_error, final_axle_error, min_distance, time_to_formation;
  std::vector<std::uint8_t> collided;
  for (const EpisodeSummary& e : out.completed) {
    episode.push_back(e.episode);
    mean_return.push_back(e.mean_return);
    final_error.push_back(e.final_error);
    final_axle_error.push_back(e.final_axle_error);
    collided.push_back(e.collided ? 1 : 0);
    min_distance.push_back(e.min_distance);
    time_to_formation.push_back(e.time_to_formation);
  }
  add_output<std::uint64_t>(r, "completed.episode", episode);
  add_output<float>(r, "completed.mean_return", mean_return);
  add_output<float>(r, "completed.final_error", final_error);
  add_output<float>(r, "completed.final_axle_error", final_axle_error);
  add_output<std::uint8_t>(r, "completed.collided", collided);
  add_output<float>(r, "completed.min_distance", min_distance);
  add_output<float>(r, "completed.time_to_formation", time_to_formation);
  add_output<float>(r, "completed_return", out.completed_return);
  for_each_state_array(state, [&](const StateArrayInfo& info, const auto& v) {
    using T = typename std::decay_t<decltype(v)>::value_type;
    add_state<T>(r, info.name, std::span<const T>(v));
  });
  add_counter(r, "nonfinite_actions", state.nonfinite_actions);
  add_counter(r, "initial_state_fallbacks", state.initial_state_fallbacks);
  return r;
}

// Actions of formation k at `step`: a pure function of (k, step), so formation k gets the same
// actions whatever B. About 1% are NaN or +-inf, some are longer than v_max.
void fill_actions(std::span<float> act, int num_robots, int num_formations, int step) {
  for (int k = 0; k < num_formations; ++k) {
    for (int q = 0; q < num_robots * 2; ++q) {
      const auto words = rng::philox_words(99, rng::Stream::test, static_cast<std::uint32_t>(k),
                                           static_cast<std::uint64_t>(step) * 64 + q / 4);
      const std::uint32_t w = words[static_cast<std::size_t>(q % 4)];
      float a = rng::uniform(w, -1.5F, 1.5F);
      if (w % 211 == 0) a = std::numeric_limits<float>::quiet_NaN();
      if (w % 223 == 0) a = (w & 1U) ? INFINITY : -INFINITY;
      act[static_cast<std::size_t>(q * num_formations + k)] = a;
    }
  }
}

struct FormationBatchTraits {
  struct Case {
    std::string name;
    int num_envs = 0;
    int block_size = 0;
    int steps = 0;
    FormationParams params;
    std::uint64_t seed = 0;
    bool record_twist = false;
    std::uint64_t episodes_of_formation_0 = 0;  // checked after the reference run (0: not)
  };

  static std::vector<Case> reference_cases() {
    Case four{"4 robots, B = 7 in blocks of 3", 7, 3, 250, FormationParams{}, 42, true, 2};
    // Many robots: the step splits a block into several chunks (the chunk shrinks with N so that
    // its scratch fits), and the last chunk is partial.
    Case many{
        "40 robots, B = 150 in one chunked block", 150, 150, 40, FormationParams{}, 3, true, 1};
    many.params.num_robots = 40;
    many.params.offsets = circle_offsets(40, 6.0F);
    many.params.initial_half_width = 20.0F;
    many.params.horizon = 30;
    // A threshold that random actions reach: the time to formation is set at various steps.
    Case reached{
        "4 robots, B = 16, formation threshold 2 m", 16, 5, 100, FormationParams{}, 8, true, 0};
    reached.params.formation_threshold = 2.0F;
    reached.params.horizon = 40;
    // The near-error fields: a gain at which the random walks' errors give saturated and
    // unsaturated values; 5 robots, so the fields follow the peers' at 2N + 4 = 14.
    Case near{"5 robots, B = 9 in blocks of 4, near-error fields, peer headings, sensing",
              9,
              4,
              120,
              FormationParams{},
              17,
              true,
              1};
    near.params.num_robots = 5;
    near.params.offsets = circle_offsets(5, 2.0F);
    near.params.near_error_gain = 1.5F;
    near.params.peer_headings = true;
    near.params.sensing_radius = 3.0F;  // some peers unsensed: their heading fields read (0, 0)
    return {four, many, reached, near};
  }
  static Case determinism_case() {  // crosses the reset at T = 100
    return {"4 robots, B = 300 in blocks of 64", 300, 64, 130, FormationParams{}, 2024, false, 0};
  }
  static Case allocation_case() {
    Case c{
        "4 robots, B = 1000 in blocks of 64, T = 10", 1000, 64, 0, FormationParams{}, 1, false, 0};
    c.params.horizon = 10;  // several resets inside the counted window
    return c;
  }

  static FormationBatch make(const Case& c, int num_envs, int block_size) {
    FormationBatch batch(c.params, num_envs, c.seed, rng::Stream::initial_state, block_size);
    batch.set_record_twist(c.record_twist);
    return batch;
  }
  static std::int64_t action_size(const FormationBatch& b) { return b.action_size(); }
  static void actions(const FormationBatch& b, int step, std::span<float> out) {
    fill_actions(out, b.num_robots(), b.num_formations(), step);
  }
  static void step(FormationBatch& b, const par::Executor& executor,
                   std::span<const float> actions) {
    b.step(executor, actions);
  }
  static Record record(const FormationBatch& b) {
    const int B = b.num_formations();
    const int n = b.num_robots();
    StepOutputs out{{b.next_observations().begin(), b.next_observations().end()},
                    {b.rewards().begin(), b.rewards().end()},
                    {b.formation_error().begin(), b.formation_error().end()},
                    std::vector<float>(static_cast<std::size_t>(n * B), 0.0F),
                    {b.terminal().begin(), b.terminal().end()},
                    {b.episode_end().begin(), b.episode_end().end()},
                    {b.collision_pairs().begin(), b.collision_pairs().end()},
                    std::vector<EpisodeSummary>(static_cast<std::size_t>(B))};
    for (int k = 0; k < B; ++k) {
      if (b.episode_end()[static_cast<std::size_t>(k)] == 0) continue;
      out.completed[static_cast<std::size_t>(k)] = b.completed_episode(k);
      for (int i = 0; i < n; ++i) {
        const auto at = static_cast<std::size_t>(i * B + k);
        out.completed_return[at] = b.completed_return()[at];
      }
    }
    return record_of(b.observations(), out, b.saved_state());
  }
  static std::uint64_t episodes_ended(const FormationBatch& b) {
    std::uint64_t sum = 0;
    for (std::uint64_t e : b.state().episode_index) sum += e;
    return sum;
  }
  static void expect_case_covered(const Case& c, const FormationBatch& b) {
    EXPECT_GT(b.nonfinite_actions(), 0U) << "no non-finite action was applied";
    if (c.episodes_of_formation_0 > 0) {
      EXPECT_EQ(b.state().episode_index[0], c.episodes_of_formation_0);
    }
    if (c.params.formation_threshold > 1.0F) {
      int reached = 0;
      for (float t : b.state().episode_time_to_formation) reached += t >= 0.0F ? 1 : 0;
      EXPECT_GT(reached, 0) << "no formation came within the threshold";
      EXPECT_LT(reached, b.num_formations()) << "every formation came within the threshold";
    }
    if (near_error_on(c.params)) {  // the fields are the clamped, magnified fields 0 and 1
      const int B = b.num_formations();
      const int dim = b.observation_dim();
      const int near = near_error_field(b.num_robots());
      ASSERT_EQ(peer_heading_field(c.params), near + 2);
      int saturated = 0;
      int inside = 0;
      for (int i = 0; i < b.num_robots(); ++i) {
        for (int k = 0; k < B; ++k) {
          for (int c0 = 0; c0 < 2; ++c0) {
            const auto at = [&](int f) {
              return b.observations()[static_cast<std::size_t>((i * dim + f) * B + k)];
            };
            const float field = at(near + c0);
            EXPECT_EQ(field, near_error_feature(at(c0), c.params.near_error_gain));
            (std::fabs(field) == 1.0F ? saturated : inside) += 1;
          }
        }
      }
      EXPECT_GT(saturated, 0) << "no near-error field saturated";
      EXPECT_GT(inside, 0) << "every near-error field saturated";
    }
    if (c.params.peer_headings) {  // each field is the peer's heading fields, or (0, 0) unsensed
      const int B = b.num_formations();
      const int n = b.num_robots();
      const int dim = b.observation_dim();
      const int first = peer_heading_field(c.params);
      ASSERT_EQ(dim, first + 2 * (n - 1));
      int sensed = 0;
      int unsensed = 0;
      for (int i = 0; i < n; ++i) {
        for (int k = 0; k < B; ++k) {
          const auto at = [&](int robot, int f) {
            return b.observations()[static_cast<std::size_t>((robot * dim + f) * B + k)];
          };
          int m = 0;
          for (int j = 0; j < n; ++j) {
            if (j == i) continue;
            const bool seen = at(i, 6 + 2 * m) != 0.0F || at(i, 7 + 2 * m) != 0.0F;
            EXPECT_EQ(at(i, first + 2 * m), seen ? at(j, 2) : 0.0F) << i << " " << j << " " << k;
            EXPECT_EQ(at(i, first + 2 * m + 1), seen ? at(j, 3) : 0.0F) << i << " " << j;
            (seen ? sensed : unsensed) += 1;
            ++m;
          }
        }
      }
      EXPECT_GT(sensed, 0) << "no peer sensed";
      if (c.params.sensing_radius > 0.0F) {
        EXPECT_GT(unsensed, 0) << "every peer sensed";
      }
    }
  }

  // ---- the scalar reference of the whole batch -------------------------------------------
  struct Reference {
    Case c;
    FormationModel model;
    std::vector<ReferenceFormation> formations;
    std::vector<std::uint64_t> episode;
    std::vector<std::vector<float>> episode_return;
    std::vector<float> min_distance, time_to_formation;
    std::vector<std::uint8_t> collided;
    StepOutputs last;
    std::uint64_t nonfinite = 0;
    std::uint64_t fallbacks = 0;
  };

  static void start(Reference& r, int k) {
    const auto kk = static_cast<std::size_t>(k);
    ReferenceFormation& f = r.formations[kk];
    if (!reference_initial_state(r.model, r.c.seed, rng::Stream::initial_state,
                                 static_cast<std::uint32_t>(k), r.episode[kk], f)) {
      ++r.fallbacks;
    }
    const int n = r.model.num_robots;
    float m2 = INFINITY;
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        const float dx = f.robots[static_cast<std::size_t>(j)].pose.x -
                         f.robots[static_cast<std::size_t>(i)].pose.x;
        const float dy = f.robots[static_cast<std::size_t>(j)].pose.y -
                         f.robots[static_cast<std::size_t>(i)].pose.y;
        m2 = std::fmin(m2, dx * dx + dy * dy);
      }
    }
    r.min_distance[kk] = std::sqrt(m2);
    r.time_to_formation[kk] = -1.0F;
    r.collided[kk] = 0;
    r.episode_return[kk].assign(static_cast<std::size_t>(n), 0.0F);
  }

  static Reference reference(const Case& c) {
    Reference r;
    r.c = c;
    r.model = make_model(c.params);
    const auto B = static_cast<std::size_t>(c.num_envs);
    const auto n = static_cast<std::size_t>(r.model.num_robots);
    const auto od = static_cast<std::size_t>(r.model.observation_dim);
    r.formations.resize(B);
    r.episode.assign(B, 0);
    r.episode_return.resize(B);
    r.min_distance.resize(B);
    r.time_to_formation.resize(B);
    r.collided.resize(B);
    r.last = {std::vector<float>(n * od * B, 0.0F), std::vector<float>(n * B, 0.0F),
              std::vector<float>(B, 0.0F),          std::vector<float>(n * B, 0.0F),
              std::vector<std::uint8_t>(B, 0),      std::vector<std::uint8_t>(B, 0),
              std::vector<std::int32_t>(B, 0),      std::vector<EpisodeSummary>(B)};
    for (int k = 0; k < c.num_envs; ++k) start(r, k);
    return r;
  }

  static void reference_step(Reference& r, std::span<const float> act) {
    const FormationParams& p = r.model.params;
    const int B = r.c.num_envs;
    const int n = r.model.num_robots;
    const int od = r.model.observation_dim;
    StepOutputs& out = r.last;
    std::fill(out.completed_return.begin(), out.completed_return.end(), 0.0F);
    for (int k = 0; k < B; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      std::vector<float> a(static_cast<std::size_t>(n * 2));
      for (int q = 0; q < n * 2; ++q) a[static_cast<std::size_t>(q)] = act[q * B + k];
      const ReferenceStepResult s = envs::reference_step(r.model, r.formations[kk], a.data());
      r.nonfinite += static_cast<std::uint64_t>(s.nonfinite_actions);
      for (int i = 0; i < n; ++i) {
        for (int f = 0; f < od; ++f) {
          out.next_observations[static_cast<std::size_t>((i * od + f) * B + k)] =
              s.observations[static_cast<std::size_t>(i * od + f)];
        }
        out.rewards[static_cast<std::size_t>(i * B + k)] = s.rewards[static_cast<std::size_t>(i)];
        r.episode_return[kk][static_cast<std::size_t>(i)] += s.rewards[static_cast<std::size_t>(i)];
      }
      out.formation_error[kk] = s.formation_error;
      out.collision_pairs[kk] = s.collision_pairs;
      out.episode_end[kk] = s.episode_end ? 1 : 0;
      r.min_distance[kk] = std::fmin(r.min_distance[kk], s.min_distance);
      r.collided[kk] = r.collided[kk] != 0 || s.collision_pairs > 0 ? 1 : 0;
      if (r.time_to_formation[kk] < 0.0F && s.formation_error < p.formation_threshold) {
        r.time_to_formation[kk] = static_cast<float>(r.formations[kk].episode_step) * p.dt;
      }
      out.completed[kk] = EpisodeSummary{};
      if (!s.episode_end) continue;
      EpisodeSummary& e = out.completed[kk];
      e.episode = r.episode[kk];
      float sum = 0.0F;
      for (int i = 0; i < n; ++i) {
        const float ret = r.episode_return[kk][static_cast<std::size_t>(i)];
        out.completed_return[static_cast<std::size_t>(i * B + k)] = ret;
        sum += ret;
      }
      e.mean_return = sum / static_cast<float>(n);
      e.final_error = s.formation_error;
      e.final_axle_error = s.axle_error;
      e.collided = r.collided[kk] != 0;
      e.min_distance = r.min_distance[kk];
      e.time_to_formation = r.time_to_formation[kk];
      ++r.episode[kk];
      start(r, k);
    }
  }

  static Record reference_record(const Reference& r) {
    const int B = r.c.num_envs;
    const int n = r.model.num_robots;
    const int od = r.model.observation_dim;
    const auto nb = static_cast<std::size_t>(n * B);
    FormationState s;
    s.num_robots = n;
    s.num_formations = B;
    for (SpreadVector<float>* v :
         {&s.robot_x, &s.robot_y, &s.robot_theta, &s.estimate_x, &s.estimate_y, &s.estimate_theta,
          &s.last_action_x, &s.last_action_y, &s.last_v, &s.last_omega, &s.episode_return}) {
      v->assign(nb, 0.0F);
    }
    std::vector<float> observations(nb * static_cast<std::size_t>(od));
    for (int k = 0; k < B; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      const ReferenceFormation& f = r.formations[kk];
      const std::vector<float> obs = reference_observations(r.model, f);
      for (int i = 0; i < n; ++i) {
        const auto at = static_cast<std::size_t>(i * B + k);
        const ReferenceRobot& robot = f.robots[static_cast<std::size_t>(i)];
        s.robot_x[at] = robot.pose.x;
        s.robot_y[at] = robot.pose.y;
        s.robot_theta[at] = robot.pose.theta;
        s.estimate_x[at] = robot.estimate.x;
        s.estimate_y[at] = robot.estimate.y;
        s.estimate_theta[at] = robot.estimate.theta;
        s.last_action_x[at] = robot.last_action.x;
        s.last_action_y[at] = robot.last_action.y;
        s.last_v[at] = r.c.record_twist ? robot.last_twist.v : 0.0F;
        s.last_omega[at] = r.c.record_twist ? robot.last_twist.omega : 0.0F;
        s.episode_return[at] = r.episode_return[kk][static_cast<std::size_t>(i)];
        for (int q = 0; q < od; ++q) {
          observations[static_cast<std::size_t>((i * od + q) * B + k)] =
              obs[static_cast<std::size_t>(i * od + q)];
        }
      }
      s.episode_step.push_back(f.episode_step);
      s.episode_index.push_back(r.episode[kk]);
      s.episode_min_distance.push_back(r.min_distance[kk]);
      s.episode_collided.push_back(r.collided[kk]);
      s.episode_time_to_formation.push_back(r.time_to_formation[kk]);
    }
    s.nonfinite_actions = r.nonfinite;
    s.initial_state_fallbacks = r.fallbacks;
    fill_deploy_effect_state(r, s);
    return record_of(observations, r.last, s);
  }

  // The deploy effects' arrays of the batch's state from the reference robots (slot q of robot i
  // of formation k at (q * N + i) * B + k; empty while the effect is off).
  static void fill_deploy_effect_state(const Reference& r, FormationState& s) {
    const FormationParams& p = r.model.params;
    const DeployEffects& fx = p.deploy;
    const int B = r.c.num_envs;
    const int n = r.model.num_robots;
    for_each_state_array(s, [&](const StateArrayInfo& info, auto& v) {
      if (info.deploy_effect())
        v.assign(static_cast<std::size_t>(state_rows(p, info.rows) * B), {});
    });
    for (int k = 0; k < B; ++k) {
      for (int i = 0; i < n; ++i) {
        const ReferenceRobot& robot =
            r.formations[static_cast<std::size_t>(k)].robots[static_cast<std::size_t>(i)];
        const auto at = static_cast<std::size_t>(i * B + k);
        const auto slot = [&](int q) { return static_cast<std::size_t>(q * n * B) + at; };
        if (fx.gate) {
          s.gate_v[at] = robot.gate_output.v;
          s.gate_omega[at] = robot.gate_output.omega;
        }
        for (int q = 0; q < fx.observation_delay_steps; ++q) {
          const Pose& pose = robot.pose_history[static_cast<std::size_t>(q)];
          const Estimate& e = robot.estimate_history[static_cast<std::size_t>(q)];
          s.pose_history_x[slot(q)] = pose.x;
          s.pose_history_y[slot(q)] = pose.y;
          s.pose_history_theta[slot(q)] = pose.theta;
          s.estimate_history_x[slot(q)] = e.x;
          s.estimate_history_y[slot(q)] = e.y;
          s.estimate_history_theta[slot(q)] = e.theta;
        }
        for (int q = 0; q < fx.actuation_latency_max_steps; ++q) {
          s.command_v[slot(q)] = robot.commands[static_cast<std::size_t>(q)].v;
          s.command_omega[slot(q)] = robot.commands[static_cast<std::size_t>(q)].omega;
        }
        if (actuation_latency_on(fx)) s.actuation_latency[at] = robot.actuation.latency;
        if (actuation_scale_on(fx)) s.actuation_scale[at] = robot.actuation.scale;
      }
    }
  }

  // ---- checkpoint: the env's own section --------------------------------------------------
  using Saved = std::vector<std::byte>;
  static Saved save(const FormationBatch& b) {
    CheckpointWriter writer(CheckpointKind::learner_state);
    save_batch(writer, b, "env.state");
    return writer.bytes();
  }
  static void restore(FormationBatch& b, const Saved& bytes) {
    const CheckpointReader reader(bytes, "saved env", CheckpointKind::learner_state);
    load_batch(reader, b, "env.state");
  }
};

// Every deploy effect on (DeployEffects): the gate with limits the random actions exceed, a delay,
// pose noise, actuation scale and latency ranges. The same shared test set: reference equality,
// threads and backends, batch and block sizes, allocations, restore-continues.
FormationParams with_every_deploy_effect(FormationParams p, int delay) {
  DeployEffects& fx = p.deploy;
  fx.gate = true;
  fx.gate_v_max = 0.5F;      // below v_max = 1: the clamp acts
  fx.gate_omega_max = 0.8F;  // below omega_max = 1
  fx.gate_accel_max = 1.0F;  // 0.1 m/s per step: the ramp acts
  fx.gate_alpha_max = 2.0F;
  fx.observation_delay_steps = delay;
  fx.pose_noise_xy = 0.05F;
  fx.pose_noise_theta = 0.05F;
  fx.actuation_scale_min = 0.8F;
  fx.actuation_scale_max = 1.2F;
  fx.actuation_latency_min_steps = 0;
  fx.actuation_latency_max_steps = 3;
  return p;
}

struct DeployEffectsTraits : FormationBatchTraits {
  static std::vector<Case> reference_cases() {
    std::vector<Case> cases;
    for (Case c : FormationBatchTraits::reference_cases()) {
      c.name += ", every deploy effect, delay 2";
      c.params = with_every_deploy_effect(c.params, 2);
      cases.push_back(c);
    }
    // Noise without a delay: the observation measures the pose it is written from.
    Case noise_only{"4 robots, B = 7 in blocks of 3, pose noise alone",
                    7,
                    3,
                    250,
                    FormationParams{},
                    42,
                    true,
                    2};
    noise_only.params.deploy.pose_noise_xy = 0.02F;
    noise_only.params.deploy.pose_noise_theta = 0.03F;
    cases.push_back(noise_only);
    Case complete{"4 robots, complete graph, circle, sensing, every effect, delay 1",
                  9,
                  4,
                  130,
                  FormationParams{},
                  5,
                  true,
                  0};
    complete.params.graph = GraphKind::complete;
    complete.params.consensus_gain = 1.0F;
    complete.params.reference.kind = ReferenceKind::circle;
    complete.params.sensing_radius = 2.5F;
    complete.params.near_error_gain = 1.0F;
    complete.params.peer_headings = true;
    complete.params = with_every_deploy_effect(complete.params, 1);
    cases.push_back(complete);
    return cases;
  }
  static Case determinism_case() {
    Case c = FormationBatchTraits::determinism_case();
    c.name += ", every deploy effect";
    c.params = with_every_deploy_effect(c.params, 3);
    return c;
  }
  static Case allocation_case() {
    Case c = FormationBatchTraits::allocation_case();
    c.name += ", every deploy effect";
    c.params = with_every_deploy_effect(c.params, 2);
    return c;
  }
  static void expect_case_covered(const Case& c, const FormationBatch& b) {
    FormationBatchTraits::expect_case_covered(c, b);
    const DeployEffects& fx = c.params.deploy;
    const FormationState& s = b.state();
    if (actuation_latency_on(fx)) {  // every latency of the range was drawn
      for (int latency = fx.actuation_latency_min_steps; latency <= fx.actuation_latency_max_steps;
           ++latency) {
        EXPECT_NE(std::find(s.actuation_latency.begin(), s.actuation_latency.end(), latency),
                  s.actuation_latency.end())
            << "latency " << latency;
      }
    }
    if (actuation_scale_on(fx)) {
      const auto [lo, hi] = std::minmax_element(s.actuation_scale.begin(), s.actuation_scale.end());
      EXPECT_GE(*lo, fx.actuation_scale_min);
      EXPECT_LE(*hi, fx.actuation_scale_max);
      EXPECT_LT(*lo, *hi) << "every robot drew the same scale";
    }
    if (fx.gate) {  // the gate's last outputs are within its clamps
      for (float v : s.gate_v) EXPECT_LE(std::fabs(v), fx.gate_v_max);
      for (float w : s.gate_omega) EXPECT_LE(std::fabs(w), fx.gate_omega_max);
    }
    if (measured_observations(fx)) {  // the observed heading is not the true one
      const int B = b.num_formations();
      int differ = 0;
      for (int i = 0; i < b.num_robots(); ++i) {
        for (int k = 0; k < B; ++k) {
          const float theta = s.robot_theta[static_cast<std::size_t>(i * B + k)];
          const float observed_cos =
              b.observations()[static_cast<std::size_t>((i * b.observation_dim() + 2) * B + k)];
          differ += observed_cos != fastmath::sincos(theta).cos ? 1 : 0;
        }
      }
      EXPECT_GT(differ, 0) << "every observed heading is the true one";
    }
  }
};

}  // namespace

namespace conformance {
INSTANTIATE_TYPED_TEST_SUITE_P(FormationBatch, EnvConformance,
                               ::testing::Types<FormationBatchTraits>);
INSTANTIATE_TYPED_TEST_SUITE_P(FormationBatchDeployEffects, EnvConformance,
                               ::testing::Types<DeployEffectsTraits>);
}  // namespace conformance

}  // namespace formation::envs
