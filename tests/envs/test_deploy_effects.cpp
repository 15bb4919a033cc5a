// The deploy effects (DeployEffects) do what the robot does: the gate clamps and ramps the applied
// twist; the observation shows the poses of k steps ago; pose noise has its configured spread and
// leaves the true state alone; the actuation scale and latency are drawn per robot and episode
// and act on the applied twist. That the batch equals the scalar reference with every effect on
// (every ISA path, threads, backends, restore) is in test_formation_batch_conformance.cpp and
// test_kernel_isa.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "envs_test_util.h"
#include "formation/envs/deploy_effects.h"
#include "formation/envs/formation_batch.h"

namespace formation::envs {
namespace {

std::size_t at(int i, int k, int b) { return static_cast<std::size_t>(i * b + k); }

float observation(const FormationBatch& batch, int i, int f, int k) {
  const int b = batch.num_formations();
  return batch.observations()[static_cast<std::size_t>((i * batch.observation_dim() + f) * b + k)];
}

// Hand-point actions that ask every robot for speed `v` along its observed heading plus a turn
// `omega` (a = v (c, s) + omega d (-s, c) gives exactly (v, omega) before the limits).
std::vector<float> twist_actions(const FormationBatch& batch, float v, float omega) {
  const int b = batch.num_formations();
  const float d = batch.params().hand_offset;
  std::vector<float> act(static_cast<std::size_t>(batch.action_size()));
  for (int i = 0; i < batch.num_robots(); ++i) {
    for (int k = 0; k < b; ++k) {
      const float c = observation(batch, i, 2, k);
      const float s = observation(batch, i, 3, k);
      act[static_cast<std::size_t>((i * 2 + 0) * b + k)] = v * c - omega * d * s;
      act[static_cast<std::size_t>((i * 2 + 1) * b + k)] = v * s + omega * d * c;
    }
  }
  return act;
}

TEST(DeployEffects, TheGateClampsAndRampsTheAppliedTwistFromRest) {
  FormationParams params;
  params.horizon = 20;
  params.v_max = 1.0F;
  DeployEffects& fx = params.deploy;
  fx.gate = true;
  fx.gate_v_max = 0.5F;
  fx.gate_omega_max = 0.6F;
  fx.gate_accel_max = 1.0F;  // 0.1 m/s per step
  fx.gate_alpha_max = 2.0F;  // 0.2 rad/s per step
  const int b = 5;
  FormationBatch batch(params, b, 3);
  batch.set_record_twist(true);
  const par::Executor executor;
  float previous_v = 0.0F, previous_w = 0.0F;
  for (int step = 0; step < 30; ++step) {  // crosses an episode start at step 20
    // Full speed ahead for 8 steps of each episode, then a hard turn: v and omega both ramp.
    const bool turning = batch.state().episode_step[0] >= 8;
    const bool fresh = batch.state().episode_step[0] == 0;
    if (fresh) previous_v = previous_w = 0.0F;  // the robot starts at rest
    batch.step(executor, twist_actions(batch, turning ? 0.0F : 0.9F, turning ? -0.9F : 0.0F));
    if (batch.episode_end()[4] != 0) continue;  // the reset has cleared the recorded twist
    const float v = batch.state().last_v[at(2, 4, b)];
    const float w = batch.state().last_omega[at(2, 4, b)];
    SCOPED_TRACE("step " + std::to_string(step));
    EXPECT_LE(std::fabs(v), fx.gate_v_max);
    EXPECT_LE(std::fabs(w), fx.gate_omega_max);
    EXPECT_LE(std::fabs(v - previous_v), fx.gate_accel_max * params.dt * (1.0F + 1e-5F));
    EXPECT_LE(std::fabs(w - previous_w), fx.gate_alpha_max * params.dt * (1.0F + 1e-5F));
    const int t = step % 20;  // steps into the episode before this one
    if (t < 8) {              // ramps up by 0.1 m/s per step to the clamp
      EXPECT_NEAR(v, std::min(0.1F * static_cast<float>(t + 1), 0.5F), 1e-6F);
      EXPECT_NEAR(w, 0.0F, 1e-6F);
    } else {  // v ramps down from 0.5, omega to the clamp -0.6
      EXPECT_NEAR(v, std::max(0.5F - 0.1F * static_cast<float>(t - 7), 0.0F), 1e-6F);
      EXPECT_NEAR(w, std::max(-0.2F * static_cast<float>(t - 7), -0.6F), 1e-6F);
    }
    EXPECT_EQ(batch.state().gate_v[at(2, 4, b)], v) << "the gate remembers its output";
    previous_v = v;
    previous_w = w;
  }
}

TEST(DeployEffects, TheObservationShowsThePosesOfKStepsAgoFromTheStartOn) {
  constexpr int delay = 3;
  FormationParams params;
  params.horizon = 12;
  params.deploy.observation_delay_steps = delay;
  const int b = 4;
  const int n = params.num_robots;
  FormationBatch batch(params, b, 9);
  const par::Executor executor;
  // True poses of the episode so far, per step (index = steps taken).
  std::vector<FormationState> poses = {batch.saved_state()};
  for (int step = 0; step < 20; ++step) {  // an episode end at step 12
    batch.step(executor, twist_actions(batch, 0.6F, 0.4F));
    if (batch.episode_end()[0] != 0) poses.clear();
    poses.push_back(batch.saved_state());
    const int t = static_cast<int>(poses.size()) - 1;
    const FormationState& then = poses[static_cast<std::size_t>(std::max(t - delay, 0))];
    for (int k = 0; k < b; ++k) {
      for (int i = 0; i < n; ++i) {
        SCOPED_TRACE("step " + std::to_string(step) + " robot " + std::to_string(i));
        const fastmath::SinCos heading = fastmath::sincos(then.robot_theta[at(i, k, b)]);
        EXPECT_EQ(observation(batch, i, 2, k), heading.cos);
        EXPECT_EQ(observation(batch, i, 3, k), heading.sin);
        int m = 0;
        for (int j = 0; j < n; ++j) {
          if (j == i) continue;
          EXPECT_EQ(observation(batch, i, 6 + 2 * m, k),
                    then.robot_x[at(j, k, b)] - then.robot_x[at(i, k, b)]);
          EXPECT_EQ(observation(batch, i, 7 + 2 * m, k),
                    then.robot_y[at(j, k, b)] - then.robot_y[at(i, k, b)]);
          ++m;
        }
      }
    }
  }
  EXPECT_EQ(batch.state().episode_index[0], 1U);
}

TEST(DeployEffects, TheNeighboursEstimatesArriveKStepsLate) {
  // A delay of 2: the consensus step from t reads the neighbours' estimates of t - 2 (and the
  // robot's own of t): the step from t = 5 gives consensus_update(s_i(5), s_j(3)).
  FormationParams params;
  params.deploy.observation_delay_steps = 2;
  FormationBatch batch(params, 1, 4);
  const par::Executor executor;
  std::vector<FormationState> states = {batch.saved_state()};
  for (int step = 0; step < 6; ++step) {
    batch.step(executor, twist_actions(batch, 0.5F, 0.3F));
    states.push_back(batch.saved_state());
  }
  const FormationState& now = states[5];
  const FormationState& late = states[3];
  // Slot q of robot i at (q * N + i) * B: slot 1 (t - 2) of robot 1 at 5.
  EXPECT_EQ(now.estimate_history_x[5], late.estimate_x[1]);
  const FormationModel& model = batch.model();
  for (int i = 0; i < 4; ++i) {
    std::vector<Estimate> neighbours;
    for (int m = model.neighbour_begin[static_cast<std::size_t>(i)];
         m < model.neighbour_begin[static_cast<std::size_t>(i) + 1]; ++m) {
      const auto j = static_cast<std::size_t>(model.neighbours[static_cast<std::size_t>(m)]);
      neighbours.push_back({late.estimate_x[j], late.estimate_y[j], late.estimate_theta[j]});
    }
    const auto self = static_cast<std::size_t>(i);
    const Estimate next = consensus_update(
        {now.estimate_x[self], now.estimate_y[self], now.estimate_theta[self]}, neighbours.data(),
        static_cast<int>(neighbours.size()), model.informed_gain[self],
        model.reference_table[static_cast<std::size_t>(now.episode_step[0])], params.consensus_gain,
        params.dt);
    EXPECT_EQ(states[6].estimate_x[self], next.x) << "robot " << i;
    EXPECT_EQ(states[6].estimate_theta[self], next.theta) << "robot " << i;
  }
}

TEST(DeployEffects, PoseNoiseHasItsSpreadAndLeavesTheTrueStateAlone) {
  FormationParams noisy;
  noisy.deploy.pose_noise_xy = 0.05F;
  noisy.deploy.pose_noise_theta = 0.02F;
  const int b = 3000;
  const int n = noisy.num_robots;
  FormationBatch with_noise(noisy, b, 21);
  FormationBatch clean(FormationParams{}, b, 21);
  // Relative positions carry n_j - n_i (std sigma sqrt 2), headings n_i (std sigma).
  double sum_xy = 0.0, sum2_xy = 0.0, sum_t = 0.0, sum2_t = 0.0;
  int count_xy = 0, count_t = 0;
  for (int k = 0; k < b; ++k) {
    for (int i = 0; i < n; ++i) {
      const float theta = clean.state().robot_theta[at(i, k, b)];
      const double seen =
          std::atan2(observation(with_noise, i, 3, k), observation(with_noise, i, 2, k));
      const double dt = std::remainder(seen - static_cast<double>(theta), 2.0 * M_PI);
      sum_t += dt;
      sum2_t += dt * dt;
      ++count_t;
      for (int f = 6; f < with_noise.observation_dim(); ++f) {
        const double e = static_cast<double>(observation(with_noise, i, f, k)) -
                         static_cast<double>(observation(clean, i, f, k));
        sum_xy += e;
        sum2_xy += e * e;
        ++count_xy;
      }
    }
  }
  const double sd_xy = std::sqrt(sum2_xy / count_xy);
  const double sd_t = std::sqrt(sum2_t / count_t);
  EXPECT_NEAR(sum_xy / count_xy, 0.0, 0.002);
  EXPECT_NEAR(sd_xy, 0.05 * std::sqrt(2.0), 0.003);
  EXPECT_NEAR(sum_t / count_t, 0.0, 0.001);
  EXPECT_NEAR(sd_t, 0.02, 0.001);
  // The true state is the clean one: same starts; with zero actions nobody moves, so the
  // rewards (computed on the true state) are the clean batch's, bit for bit, and the
  // observations keep differing.
  const par::Executor executor;
  const std::vector<float> zero(static_cast<std::size_t>(clean.action_size()), 0.0F);
  with_noise.step(executor, zero);
  clean.step(executor, zero);
  EXPECT_TRUE(std::equal(with_noise.state().robot_x.begin(), with_noise.state().robot_x.end(),
                         clean.state().robot_x.begin()));
  EXPECT_TRUE(std::equal(with_noise.rewards().begin(), with_noise.rewards().end(),
                         clean.rewards().begin()));
  EXPECT_NE(observation(with_noise, 0, 6, 0), observation(clean, 0, 6, 0));
  // New noise every step, and evaluation (another start stream) draws other noise.
  FormationBatch again(noisy, b, 21);
  EXPECT_NE(observation(again, 1, 6, 5), observation(with_noise, 1, 6, 5));
  FormationBatch evaluation(noisy, 1, 21, rng::Stream::evaluation);
  FormationBatch evaluation_clean(FormationParams{}, 1, 21, rng::Stream::evaluation);
  const float noise_eval =
      observation(evaluation, 0, 6, 0) - observation(evaluation_clean, 0, 6, 0);
  const float noise_train = observation(again, 0, 6, 0) - observation(clean, 0, 6, 0);
  EXPECT_NE(noise_eval, noise_train);
}

TEST(DeployEffects, ActuationIsDrawnPerRobotAndEpisodeWhateverB) {
  FormationParams params;
  params.deploy.actuation_scale_min = 0.8F;
  params.deploy.actuation_scale_max = 1.2F;
  params.deploy.actuation_latency_min_steps = 1;
  params.deploy.actuation_latency_max_steps = 4;
  const int b = 200;
  FormationBatch big(params, b, 6);
  FormationBatch small(params, 7, 6);
  const FormationState& s = big.state();
  std::set<int> latencies(s.actuation_latency.begin(), s.actuation_latency.end());
  EXPECT_EQ(latencies, (std::set<int>{1, 2, 3, 4}));
  std::set<float> scales(s.actuation_scale.begin(), s.actuation_scale.end());
  EXPECT_GT(scales.size(), 790U);  // 800 robots, (almost) all different
  EXPECT_GE(*scales.begin(), 0.8F);
  EXPECT_LE(*scales.rbegin(), 1.2F);
  EXPECT_NEAR(*scales.begin(), 0.8F, 0.01F);
  EXPECT_NEAR(*scales.rbegin(), 1.2F, 0.01F);
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 7; ++k) {
      EXPECT_EQ(small.state().actuation_scale[at(i, k, 7)], s.actuation_scale[at(i, k, b)]);
      EXPECT_EQ(small.state().actuation_latency[at(i, k, 7)], s.actuation_latency[at(i, k, b)]);
    }
  }
  const std::vector<float> first(s.actuation_scale.begin(), s.actuation_scale.end());
  big.reset_all();  // the next episode draws anew
  int same = 0;
  for (std::size_t a = 0; a < first.size(); ++a) same += first[a] == s.actuation_scale[a] ? 1 : 0;
  EXPECT_LT(same, 5);
}

// A batch with one effect and one without, from the same start (same seed).
struct Pair {
  FormationBatch with_effect;
  FormationBatch plain;
};

// Both batches of b formations recording their applied twists.
Pair recording_pair(const FormationParams& with_effect, int b) {
  Pair run{FormationBatch(with_effect, b, 8), FormationBatch(FormationParams{}, b, 8)};
  run.with_effect.set_record_twist(true);
  run.plain.set_record_twist(true);
  return run;
}

TEST(DeployEffects, TheLatencyAppliesTheCommandOfLStepsBeforeAndZeroBeforeThat) {
  FormationParams params;
  params.deploy.actuation_latency_min_steps = 2;
  params.deploy.actuation_latency_max_steps = 2;
  Pair run = recording_pair(params, 3);
  const par::Executor executor;
  // The same actions for both; at step 0 both are in the same state, so the command the latency
  // batch applies at step 2 is the twist the plain batch applied at step 0.
  const std::vector<float> act = twist_actions(run.plain, 0.4F, 0.5F);
  run.plain.step(executor, act);
  const std::vector<float> first_v(run.plain.state().last_v.begin(),
                                   run.plain.state().last_v.end());
  const std::vector<float> first_w(run.plain.state().last_omega.begin(),
                                   run.plain.state().last_omega.end());
  for (int step = 0; step < 3; ++step) {
    run.with_effect.step(executor, act);
    const FormationState& s = run.with_effect.state();
    for (std::size_t a = 0; a < first_v.size(); ++a) {
      if (step < 2) {
        EXPECT_EQ(s.last_v[a], 0.0F) << "step " << step;  // nothing commanded yet
        EXPECT_EQ(s.last_omega[a], 0.0F) << "step " << step;
      } else {
        EXPECT_EQ(s.last_v[a], first_v[a]);
        EXPECT_EQ(s.last_omega[a], first_w[a]);
      }
    }
  }
  EXPECT_NE(first_v[0], 0.0F);
}

TEST(DeployEffects, TheScaleMultipliesTheAppliedTwist) {
  FormationParams params;
  params.deploy.actuation_scale_min = 0.7F;
  params.deploy.actuation_scale_max = 0.7F;
  Pair run = recording_pair(params, 3);
  const par::Executor executor;
  const std::vector<float> act = twist_actions(run.plain, 0.4F, 0.5F);
  run.plain.step(executor, act);
  run.with_effect.step(executor, act);
  for (std::size_t a = 0; a < run.plain.state().last_v.size(); ++a) {
    EXPECT_EQ(run.with_effect.state().last_v[a], 0.7F * run.plain.state().last_v[a]);
    EXPECT_EQ(run.with_effect.state().last_omega[a], 0.7F * run.plain.state().last_omega[a]);
  }
}

TEST(DeployEffects, RestoreRefusesAStateOfOtherEffects) {
  FormationParams gated;
  gated.deploy.gate = true;
  FormationBatch batch(gated, 3, 1);
  const FormationState without = FormationBatch(FormationParams{}, 3, 1).saved_state();
  EXPECT_EQ(testing::message_of_call([&] { batch.restore(without); }),
            "env state: gate_v has 0 values, expected 12 (the state of a deploy effect: saved with "
            "other effects?)");
  FormationParams late;
  late.deploy.actuation_latency_min_steps = 1;
  late.deploy.actuation_latency_max_steps = 2;
  FormationBatch latent(late, 3, 1);
  FormationState bad = latent.saved_state();
  bad.actuation_latency[5] = 3;
  EXPECT_EQ(testing::message_of_call([&] { latent.restore(bad); }),
            "env state: actuation_latency 3 is outside the valid range 1..2");
  FormationParams delayed;
  delayed.deploy.observation_delay_steps = 2;
  FormationBatch history(delayed, 3, 1);
  bad = history.saved_state();
  bad.pose_history_theta[13] = 4.0F;
  EXPECT_EQ(testing::message_of_call([&] { history.restore(bad); }),
            "env state: pose_history_theta[13] = 4 is outside the valid range [-pi, pi]");
}

}  // namespace
}  // namespace formation::envs
