// FormationBatch: auto-reset, observation layout, reward terms, non-finite actions, restore's
// checks, initial states. Equality with the scalar reference, determinism across threads,
// backends and batch sizes, allocations and restore-continues are the shared env test set
// (env_conformance.h, test_formation_batch_conformance.cpp).
#include "formation/envs/formation_batch.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <span>
#include <vector>

#include "envs_test_util.h"
#include "formation/envs/reference_step.h"

namespace formation::envs {
namespace {

std::uint32_t bits(float x) {
  std::uint32_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

// Agent-major observations of formation k from the batch layout.
std::vector<float> formation_observations(std::span<const float> obs, int num_robots, int obs_dim,
                                          int b, int k) {
  std::vector<float> out;
  for (int i = 0; i < num_robots; ++i) {
    for (int f = 0; f < obs_dim; ++f)
      out.push_back(obs[static_cast<std::size_t>((i * obs_dim + f) * b + k)]);
  }
  return out;
}

void expect_same_bits(std::span<const float> a, std::span<const float> b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t n = 0; n < a.size(); ++n)
    ASSERT_EQ(bits(a[n]), bits(b[n])) << what << " [" << n << "]";
}

TEST(FormationBatch, AutoResetAtTheHorizon) {
  FormationParams params;
  params.horizon = 5;
  const int b = 3;
  FormationBatch batch(params, b, 7);
  const FormationModel& model = batch.model();
  const int n = model.num_robots;
  const int od = model.observation_dim;
  const par::Executor executor;
  std::vector<float> act(static_cast<std::size_t>(batch.action_size()), 0.2F);
  // Stagger the episodes: formation k has already taken 2k steps.
  FormationState state = batch.saved_state();
  state.episode_step = {0, 2, 4};
  batch.restore(state);
  const int expected_end[3] = {5, 3, 1};
  for (int step = 1; step <= 10; ++step) {
    const std::vector<float> before(batch.observations().begin(), batch.observations().end());
    const std::span<const float> before_span = batch.observations();
    std::vector<ReferenceFormation> pre(b);
    batch.step(executor, act);
    // The step never writes the buffer observations() returned before it.
    expect_same_bits(std::vector<float>(before_span.begin(), before_span.end()), before,
                     "previous observations");
    for (int k = 0; k < b; ++k) {
      const bool ends = (step - expected_end[k]) % 5 == 0 && step >= expected_end[k];
      ASSERT_EQ(batch.episode_end()[k] != 0, ends) << step << " " << k;
      const std::vector<float> next =
          formation_observations(batch.next_observations(), n, od, b, k);
      const std::vector<float> now = formation_observations(batch.observations(), n, od, b, k);
      if (!ends) {
        expect_same_bits(now, next, "observations of a running formation");
        continue;
      }
      // Next episode: the initial state of counter episode_index, observation from it.
      const std::uint64_t e = batch.state().episode_index[k];
      EXPECT_EQ(e, static_cast<std::uint64_t>(1 + (step - expected_end[k]) / 5));
      EXPECT_EQ(batch.state().episode_step[k], 0);
      ReferenceFormation fresh;
      reference_initial_state(model, 7, rng::Stream::initial_state, k, e, fresh);
      for (int i = 0; i < n; ++i) {
        EXPECT_EQ(bits(batch.state().robot_x[i * b + k]), bits(fresh.robots[i].pose.x));
        EXPECT_EQ(bits(batch.state().robot_theta[i * b + k]), bits(fresh.robots[i].pose.theta));
        EXPECT_EQ(bits(batch.state().estimate_y[i * b + k]), bits(fresh.robots[i].estimate.y));
        EXPECT_EQ(batch.robot(i, k).last_action.x, 0.0F);
      }
      expect_same_bits(now, reference_observations(model, fresh), "reset observations");
      // next_observations is pre-reset: the last applied action (0.2, 0.2) is in it.
      EXPECT_EQ(next[4], 0.2F);
      EXPECT_EQ(now[4], 0.0F);
    }
  }
}

TEST(FormationBatch, ResetAllStartsTheNextEpisode) {
  FormationBatch batch(FormationParams{}, 4, 3);
  const par::Executor executor;
  std::vector<float> act(static_cast<std::size_t>(batch.action_size()), 0.1F);
  batch.step(executor, act);
  batch.reset_all();
  ReferenceFormation fresh;
  reference_initial_state(batch.model(), 3, rng::Stream::initial_state, 2, 1, fresh);
  EXPECT_EQ(batch.state().episode_index[2], 1U);
  EXPECT_EQ(batch.state().robot_y[3 * 4 + 2], fresh.robots[3].pose.y);
  EXPECT_EQ(batch.state().episode_step[2], 0);
}

// Observation layout, field by field, against values computed here from the state.
TEST(FormationBatch, ObservationLayout) {
  for (float sensing : {0.0F, 2.0F}) {
    FormationParams params;
    params.sensing_radius = sensing;
    const int b = 2;
    FormationBatch batch(params, b, 1);
    FormationState s = batch.saved_state();
    // Formation 1: a hand-made state.
    const float x[4] = {0.0F, 1.0F, -2.5F, 0.5F}, y[4] = {0.0F, 0.5F, 1.0F, -1.0F};
    const float th[4] = {0.3F, -1.2F, 3.0F, 2.0F};
    const float ex[4] = {0.1F, -0.2F, 0.0F, 0.3F}, ey[4] = {0.0F, 0.4F, -0.1F, 0.2F};
    const float et[4] = {0.0F, 0.2F, -0.3F, 1.0F};
    const float lax[4] = {0.5F, -0.1F, 0.0F, 0.7F}, lay[4] = {-0.5F, 0.2F, 0.9F, 0.0F};
    for (int i = 0; i < 4; ++i) {
      const int at = i * b + 1;
      s.robot_x[at] = x[i];
      s.robot_y[at] = y[i];
      s.robot_theta[at] = th[i];
      s.estimate_x[at] = ex[i];
      s.estimate_y[at] = ey[i];
      s.estimate_theta[at] = et[i];
      s.last_action_x[at] = lax[i];
      s.last_action_y[at] = lay[i];
    }
    batch.restore(s);
    const std::span<const float> obs = batch.observations();
    const int od = batch.observation_dim();
    ASSERT_EQ(od, 12);
    ASSERT_EQ(static_cast<std::int64_t>(obs.size()), batch.observation_size());
    for (int i = 0; i < 4; ++i) {
      const auto field = [&](int f) { return obs[static_cast<std::size_t>((i * od + f) * b + 1)]; };
      const double c = std::cos(double(et[i])), sn = std::sin(double(et[i]));
      const Vec2 f = params.offsets[i];
      const double pdx = ex[i] + c * f.x - sn * f.y, pdy = ey[i] + sn * f.x + c * f.y;
      const double hx = x[i] + 0.6 * std::cos(double(th[i])),
                   hy = y[i] + 0.6 * std::sin(double(th[i]));
      EXPECT_NEAR(field(0), pdx - hx, 1e-5) << i;
      EXPECT_NEAR(field(1), pdy - hy, 1e-5) << i;
      EXPECT_NEAR(field(2), std::cos(double(th[i])), 1e-6);
      EXPECT_NEAR(field(3), std::sin(double(th[i])), 1e-6);
      EXPECT_EQ(field(4), lax[i]);
      EXPECT_EQ(field(5), lay[i]);
      int slot = 6;
      for (int j = 0; j < 4; ++j) {
        if (j == i) continue;
        const float rx = x[j] - x[i], ry = y[j] - y[i];
        const bool seen = sensing == 0.0F || std::hypot(rx, ry) <= sensing;
        EXPECT_EQ(field(slot), seen ? rx : 0.0F) << i << " " << j;
        EXPECT_EQ(field(slot + 1), seen ? ry : 0.0F) << i << " " << j;
        slot += 2;
      }
    }
    if (sensing > 0.0F) {
      // Robots 0 and 2 are 2.69 m apart: out of range for each other.
      EXPECT_EQ(obs[static_cast<std::size_t>((0 * od + 6 + 2) * b + 1)], 0.0F);
      EXPECT_EQ(obs[static_cast<std::size_t>((2 * od + 6 + 0) * b + 1)], 0.0F);
    }
  }
}

// A batch of one formation whose estimates sit exactly on the static reference (consensus then
// leaves them unchanged) and whose robots stand where the test puts them.
FormationBatch still_formation(const FormationParams& params, const float* x, const float* y,
                               const float* th) {
  FormationBatch batch(params, 1, 1);
  FormationState s = batch.saved_state();
  for (int i = 0; i < params.num_robots; ++i) {
    s.robot_x[i] = x[i];
    s.robot_y[i] = y[i];
    s.robot_theta[i] = th[i];
    s.estimate_x[i] = 0.0F;
    s.estimate_y[i] = 0.0F;
    s.estimate_theta[i] = 0.0F;
  }
  batch.restore(s);
  return batch;
}

// Robot i's hand point 0.25 m * (i + 1) to the left of its slot, heading +x, after one step
// with zero actions.
FormationBatch hands_left_of_slots_after_one_step(const FormationParams& p) {
  float x[4], y[4], th[4];
  for (int i = 0; i < 4; ++i) {
    x[i] = p.offsets[i].x - 0.6F - 0.25F * static_cast<float>(i + 1);
    y[i] = p.offsets[i].y;
    th[i] = 0.0F;
  }
  FormationBatch batch = still_formation(p, x, y, th);
  const par::Executor executor;
  const std::vector<float> zero(static_cast<std::size_t>(batch.action_size()), 0.0F);
  batch.step(executor, zero);
  return batch;
}

TEST(FormationBatch, ErrorRewardTermAlone) {
  FormationParams p;
  p.collision_weight = 0.0F;
  p.control_weight = 0.0F;
  p.error_weight = 2.0F;
  FormationBatch batch = hands_left_of_slots_after_one_step(p);
  double mean = 0;
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(batch.rewards()[i], -2.0 * 0.25 * (i + 1), 1e-6) << i;
    mean += 0.25 * (i + 1) / 4;
  }
  EXPECT_NEAR(batch.formation_error()[0], mean, 1e-6);
}

TEST(FormationBatch, PrecisionRewardTermAlone) {
  FormationParams p;
  p.collision_weight = 0.0F;
  p.control_weight = 0.0F;
  p.error_weight = 0.0F;
  p.precision_weight = 3.0F;
  p.precision_radius = 0.6F;
  // Robots 0 and 1 inside the radius, 2 and 3 beyond it, where the term stays at w_p * rho.
  FormationBatch batch = hands_left_of_slots_after_one_step(p);
  EXPECT_NEAR(batch.rewards()[0], -3.0 * 0.25, 1e-6);
  EXPECT_NEAR(batch.rewards()[1], -3.0 * 0.5, 1e-6);
  EXPECT_NEAR(batch.rewards()[2], -3.0 * 0.6, 1e-6);
  EXPECT_NEAR(batch.rewards()[3], -3.0 * 0.6, 1e-6);
}

TEST(FormationBatch, CollisionRewardTermAlone) {
  FormationParams p;
  p.error_weight = 0.0F;
  p.control_weight = 0.0F;
  p.collision_weight = 1.5F;
  // Robots 0, 1, 2 on a line 0.5 m apart (0-1 and 1-2 inside r_safe = 0.6; 0-2 at 1.0 not),
  // robot 3 far away; robots 0 and 1 also inside r_col? no: 0.5 > 0.4. Robot 1-2 at 0.35 is.
  const float x[4] = {0.0F, 0.5F, 0.85F, 5.0F}, y[4] = {0.0F, 0.0F, 0.0F, 5.0F};
  const float th[4] = {0.0F, 0.0F, 0.0F, 0.0F};
  FormationBatch batch = still_formation(p, x, y, th);
  const par::Executor executor;
  const std::vector<float> zero(static_cast<std::size_t>(batch.action_size()), 0.0F);
  batch.step(executor, zero);
  EXPECT_EQ(batch.rewards()[0], -1.5F);
  EXPECT_EQ(batch.rewards()[1], -3.0F);
  EXPECT_EQ(batch.rewards()[2], -1.5F);
  EXPECT_EQ(batch.rewards()[3], 0.0F);
  EXPECT_EQ(batch.collision_pairs()[0], 1);
}

TEST(FormationBatch, ControlRewardTermAlone) {
  FormationParams p;
  p.error_weight = 0.0F;
  p.collision_weight = 0.0F;
  p.control_weight = 0.5F;
  const float x[4] = {0, 3, 0, 3}, y[4] = {0, 0, 3, 3}, th[4] = {0, 0, 0, 0};
  FormationBatch batch = still_formation(p, x, y, th);
  const par::Executor executor;
  std::vector<float> act(static_cast<std::size_t>(batch.action_size()), 0.0F);
  act[0 * 2 + 0] = 0.3F;  // agent 0: (0.3, 0.4), |a|^2 = 0.25
  act[0 * 2 + 1] = 0.4F;
  act[1 * 2 + 0] = 3.0F;  // agent 1: (3, 4) clipped to norm 1
  act[1 * 2 + 1] = 4.0F;
  act[2 * 2 + 0] = NAN;  // agent 2: non-finite -> zero, no penalty
  act[2 * 2 + 1] = 1.0F;
  batch.step(executor, act);
  EXPECT_NEAR(batch.rewards()[0], -0.5 * 0.25, 1e-7);
  EXPECT_NEAR(batch.rewards()[1], -0.5, 1e-6);
  EXPECT_EQ(batch.rewards()[2], 0.0F);
  EXPECT_EQ(batch.rewards()[3], 0.0F);
  EXPECT_EQ(batch.nonfinite_actions(), 1U);
}

TEST(FormationBatch, NoNaNEverEntersTheState) {
  FormationBatch batch(FormationParams{}, 64, 5, rng::Stream::initial_state, 16);
  batch.set_record_twist(true);
  const par::Executor executor;
  std::vector<float> act(static_cast<std::size_t>(batch.action_size()));
  const float specials[] = {NAN, INFINITY, -INFINITY, 3e38F, -3e38F, 1e-40F, 0.0F, 1e20F};
  std::uint64_t expected_nonfinite = 0;
  for (int step = 0; step < 150; ++step) {
    rng::Lane lane(8, rng::Stream::test, 0, static_cast<std::uint64_t>(step) * 1000);
    for (std::size_t q = 0; q < act.size(); ++q) act[q] = specials[lane.next_below(8)];
    for (int k = 0; k < 64; ++k) {
      for (int i = 0; i < 4; ++i) {
        const float ax = act[static_cast<std::size_t>((i * 2) * 64 + k)];
        const float ay = act[static_cast<std::size_t>((i * 2 + 1) * 64 + k)];
        expected_nonfinite += std::isfinite(ax) && std::isfinite(ay) ? 0 : 1;
      }
    }
    batch.step(executor, act);
    const FormationState s = batch.saved_state();
    for (const SpreadVector<float>* v :
         {&s.robot_x, &s.robot_y, &s.robot_theta, &s.estimate_x, &s.estimate_y, &s.estimate_theta,
          &s.last_action_x, &s.last_action_y, &s.last_v, &s.last_omega, &s.episode_return}) {
      for (float value : *v) ASSERT_TRUE(std::isfinite(value)) << step;
    }
    for (std::size_t q = 0; q < s.last_v.size(); ++q) {
      ASSERT_LE(std::fabs(s.last_omega[q]), 1.0F);
      ASSERT_LE(std::hypot(s.last_action_x[q], s.last_action_y[q]), 1.0F + 1e-6F);
    }
    for (float value : batch.observations()) ASSERT_TRUE(std::isfinite(value));
    for (float value : batch.rewards()) ASSERT_TRUE(std::isfinite(value));
  }
  EXPECT_EQ(batch.nonfinite_actions(), expected_nonfinite);
}

using testing::message_of_call;

TEST(FormationBatch, RestoreChecksTheState) {
  FormationBatch batch(FormationParams{}, 3, 1);
  FormationState s = batch.saved_state();
  s.robot_theta[4] = 4.0F;
  EXPECT_EQ(message_of_call([&] { batch.restore(s); }),
            "env state: robot_theta[4] = 4 is outside the valid range [-pi, pi]");
  s = batch.saved_state();
  s.estimate_y[2] = NAN;
  EXPECT_EQ(message_of_call([&] { batch.restore(s); }),
            "env state: estimate_y[2] = nan is not finite");
  s = batch.saved_state();
  s.episode_step[1] = 100;
  EXPECT_EQ(message_of_call([&] { batch.restore(s); }),
            "env state: episode_step 100 is outside the valid range 0..99");
  s = batch.saved_state();
  s.robot_x.pop_back();
  EXPECT_EQ(message_of_call([&] { batch.restore(s); }),
            "env state: robot_x has 11 values, expected 12");
  EXPECT_EQ(message_of_call([&] { batch.restore(batch.state()); }),
            "env state: last_action_x has 0 values, expected 12 (state() holds no last actions; "
            "restore takes saved_state())");
  FormationBatch other(FormationParams{}, 5, 1);
  EXPECT_EQ(message_of_call([&] { batch.restore(other.saved_state()); }),
            "env state: 4 robots x 5 formations does not match the batch's 4 x 3");
  EXPECT_EQ(message_of_call([&] { batch.robot(4, 0); }),
            "robot: (4, 0) is outside the valid range (0..3, 0..2)");
  EXPECT_EQ(message_of_call([&] { batch.completed_episode(3); }),
            "formation: 3 is outside the valid range 0..2");
}

TEST(FormationBatch, RobotSnapshot) {
  FormationBatch batch(FormationParams{}, 2, 4);
  const RobotSnapshot r = batch.robot(2, 1);
  const FormationState& s = batch.state();
  EXPECT_EQ(r.pose.x, s.robot_x[2 * 2 + 1]);
  EXPECT_NEAR(r.hand.x, s.robot_x[5] + 0.6 * std::cos(double(s.robot_theta[5])), 1e-6);
  // Initial estimate (p - f, 0): the desired point is the axle centre itself.
  EXPECT_NEAR(r.desired.x, r.pose.x, 1e-6);
  EXPECT_NEAR(r.desired.y, r.pose.y, 1e-6);
  EXPECT_EQ(r.last_twist.v, 0.0F);
}

TEST(FormationBatch, DifferentSeedsDiffer) {
  FormationBatch a(FormationParams{}, 4, 1);
  FormationBatch b(FormationParams{}, 4, 2);
  EXPECT_NE(a.state().robot_x, b.state().robot_x);
  FormationBatch c(FormationParams{}, 4, 1, rng::Stream::evaluation);
  EXPECT_NE(a.state().robot_x, c.state().robot_x);
}

TEST(FormationBatch, InitialStatesRespectTheBoxAndRSafe) {
  FormationBatch batch(FormationParams{}, 2000, 9);
  const FormationState& s = batch.state();
  for (int k = 0; k < 2000; ++k) {
    for (int i = 0; i < 4; ++i) {
      ASSERT_LE(std::fabs(s.robot_x[i * 2000 + k]), 3.0F);
      ASSERT_LE(std::fabs(s.robot_y[i * 2000 + k]), 3.0F);
      for (int j = i + 1; j < 4; ++j) {
        ASSERT_GE(std::hypot(s.robot_x[j * 2000 + k] - s.robot_x[i * 2000 + k],
                             s.robot_y[j * 2000 + k] - s.robot_y[i * 2000 + k]),
                  0.6F * (1 - 1e-6F));
      }
    }
  }
  EXPECT_EQ(s.initial_state_fallbacks, 0U);
}

TEST(FormationBatch, InitialMinDistanceIsIndependentOfTheRewardZone) {
  // A trainer may widen the reward's zone; the starts must stay those of initial_min_distance.
  FormationParams params;
  params.r_safe = 1.5F;
  params.initial_min_distance = 0.6F;
  FormationBatch batch(params, 500, 9);
  const FormationState& s = batch.state();
  int closer_than_zone = 0;
  for (int k = 0; k < 500; ++k) {
    for (int i = 0; i < 4; ++i) {
      for (int j = i + 1; j < 4; ++j) {
        const float d = std::hypot(s.robot_x[j * 500 + k] - s.robot_x[i * 500 + k],
                                   s.robot_y[j * 500 + k] - s.robot_y[i * 500 + k]);
        ASSERT_GE(d, 0.6F * (1 - 1e-6F));
        closer_than_zone += d < 1.5F ? 1 : 0;
      }
    }
  }
  EXPECT_GT(closer_than_zone, 50);
  // The same seed gives the same starts as the default batch: only the rejection threshold moved.
  FormationBatch same_starts(FormationParams{}, 500, 9);
  EXPECT_EQ(same_starts.state().robot_x, s.robot_x);
}

}  // namespace
}  // namespace formation::envs
