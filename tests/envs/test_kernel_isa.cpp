// Runtime ISA dispatch: every compiled copy of the batched step (baseline = the build's -march,
// AVX2, AVX-512) produces the same bits as the baseline copy, for every output and every state
// field, over random, extreme and non-finite actions and across auto-resets, with the deploy
// effects off and on. A copy this CPU
// cannot run is skipped with the reason printed. Recording the twist changes no other bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "envs_test_util.h"
#include "formation/core/rng.h"
#include "formation/envs/formation_batch.h"

namespace formation::envs {
namespace {

std::uint32_t bits(float x) {
  std::uint32_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

template <class T>
void expect_same(std::span<const T> want, std::span<const T> got, const std::string& what) {
  ASSERT_EQ(want.size(), got.size()) << what;
  for (std::size_t n = 0; n < want.size(); ++n) {
    if constexpr (std::is_same_v<T, float>) {
      ASSERT_EQ(bits(want[n]), bits(got[n]))
          << what << "[" << n << "]: " << want[n] << " vs " << got[n];
    } else {
      ASSERT_EQ(want[n], got[n]) << what << "[" << n << "]";
    }
  }
}
template <class T, class A>
void expect_same(const std::vector<T, A>& want, const std::vector<T, A>& got,
                 const std::string& what) {
  expect_same(std::span<const T>(want), std::span<const T>(got), what);
}

void expect_same_state(const FormationState& a, const FormationState& b, const std::string& at) {
  expect_same(a.robot_x, b.robot_x, at + " robot_x");
  expect_same(a.robot_y, b.robot_y, at + " robot_y");
  expect_same(a.robot_theta, b.robot_theta, at + " robot_theta");
  expect_same(a.estimate_x, b.estimate_x, at + " estimate_x");
  expect_same(a.estimate_y, b.estimate_y, at + " estimate_y");
  expect_same(a.estimate_theta, b.estimate_theta, at + " estimate_theta");
  expect_same(a.last_action_x, b.last_action_x, at + " last_action_x");
  expect_same(a.last_action_y, b.last_action_y, at + " last_action_y");
  expect_same(a.last_v, b.last_v, at + " last_v");
  expect_same(a.last_omega, b.last_omega, at + " last_omega");
  expect_same(a.episode_step, b.episode_step, at + " episode_step");
  expect_same(a.episode_index, b.episode_index, at + " episode_index");
  expect_same(a.episode_return, b.episode_return, at + " episode_return");
  expect_same(a.episode_min_distance, b.episode_min_distance, at + " episode_min_distance");
  expect_same(a.episode_collided, b.episode_collided, at + " episode_collided");
  expect_same(a.episode_time_to_formation, b.episode_time_to_formation,
              at + " episode_time_to_formation");
  expect_same(a.gate_v, b.gate_v, at + " gate_v");
  expect_same(a.gate_omega, b.gate_omega, at + " gate_omega");
  expect_same(a.pose_history_x, b.pose_history_x, at + " pose_history_x");
  expect_same(a.pose_history_y, b.pose_history_y, at + " pose_history_y");
  expect_same(a.pose_history_theta, b.pose_history_theta, at + " pose_history_theta");
  expect_same(a.estimate_history_x, b.estimate_history_x, at + " estimate_history_x");
  expect_same(a.estimate_history_y, b.estimate_history_y, at + " estimate_history_y");
  expect_same(a.estimate_history_theta, b.estimate_history_theta, at + " estimate_history_theta");
  expect_same(a.command_v, b.command_v, at + " command_v");
  expect_same(a.command_omega, b.command_omega, at + " command_omega");
  expect_same(a.actuation_latency, b.actuation_latency, at + " actuation_latency");
  expect_same(a.actuation_scale, b.actuation_scale, at + " actuation_scale");
  ASSERT_EQ(a.nonfinite_actions, b.nonfinite_actions) << at;
  ASSERT_EQ(a.initial_state_fallbacks, b.initial_state_fallbacks) << at;
}

// Every output buffer of the last step.
void expect_same_outputs(const FormationBatch& want, const FormationBatch& got,
                         const std::string& at) {
  expect_same(want.next_observations(), got.next_observations(), at + " next_observations");
  expect_same(want.observations(), got.observations(), at + " observations");
  expect_same(want.rewards(), got.rewards(), at + " rewards");
  expect_same(want.terminal(), got.terminal(), at + " terminal");
  expect_same(want.episode_end(), got.episode_end(), at + " episode_end");
  expect_same(want.formation_error(), got.formation_error(), at + " formation_error");
  expect_same(want.collision_pairs(), got.collision_pairs(), at + " collision_pairs");
  expect_same(want.completed_return(), got.completed_return(), at + " completed_return");
}

// Actions of one step: mostly uniform in [-2, 2] (some beyond v_max), about 3% each NaN, +-inf,
// huge, tiny (subnormal) or exactly zero.
void fill_actions(std::vector<float>& act, int step) {
  rng::Lane lane(31, rng::Stream::test, 7, static_cast<std::uint64_t>(step) << 24);
  const float specials[] = {std::numeric_limits<float>::quiet_NaN(),
                            INFINITY,
                            -INFINITY,
                            3e38F,
                            -3e38F,
                            1e-40F,
                            0.0F,
                            -0.0F,
                            1e20F};
  for (float& a : act) {
    const std::uint32_t pick = lane.next_below(100);
    a = pick < 9 ? specials[pick] : lane.next_uniform(-2.0F, 2.0F);
  }
}

FormationParams varied_params() {
  FormationParams p;
  p.graph = GraphKind::complete;
  p.consensus_gain = 1.0F;
  p.reference.kind = ReferenceKind::circle;
  p.sensing_radius = 2.5F;  // some relative positions read as (0, 0)
  p.near_error_gain = 2.0F;  // the near-error fields, saturated and not
  p.peer_headings = true;
  p.horizon = 60;
  return p;
}

// Every deploy effect on (DeployEffects), with limits the actions exceed.
FormationParams with_every_deploy_effect(FormationParams p, int delay) {
  DeployEffects& fx = p.deploy;
  fx.gate = true;
  fx.gate_v_max = 0.5F;
  fx.gate_omega_max = 0.8F;
  fx.observation_delay_steps = delay;
  fx.pose_noise_xy = 0.05F;
  fx.pose_noise_theta = 0.05F;
  fx.actuation_scale_min = 0.8F;
  fx.actuation_scale_max = 1.2F;
  fx.actuation_latency_max_steps = 3;
  return p;
}

FormationParams noise_alone() {
  FormationParams p;
  p.deploy.pose_noise_xy = 0.02F;
  p.deploy.pose_noise_theta = 0.03F;
  return p;
}

struct Case {
  const char* name;
  FormationParams params;
  int num_formations;
  int block_size;
};

// `isa` and the baseline run the same batch in lockstep; every output is compared after every
// step, the whole state at the end of each episode boundary and at the end.
void expect_isa_matches_baseline(KernelIsa isa) {
  if (!kernel_isa_available(isa)) {
    GTEST_SKIP() << to_string(isa) << " is not available on this CPU or build (best here: "
                 << to_string(best_kernel_isa()) << ")";
  }
  // Sizes not a multiple of any vector width, blocks with a remainder, B = 1.
  const Case cases[] = {
      {"defaults B=300 block=64", FormationParams{}, 300, 64},
      {"complete/circle/sensing/near-error/peer-headings B=37 block=37", varied_params(), 37, 37},
      {"defaults B=1", FormationParams{}, 1, 256},
      {"every deploy effect, delay 2, B=300 block=64",
       with_every_deploy_effect(FormationParams{}, 2), 300, 64},
      {"complete/circle/sensing/near-error/peer-headings, every deploy effect, delay 1, B=37 "
       "block=37",
       with_every_deploy_effect(varied_params(), 1), 37, 37},
      {"pose noise alone B=45 block=16", noise_alone(), 45, 16}};
  const par::Executor executor({2, par::Backend::tbb});
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    FormationBatch want(c.params, c.num_formations, 11, rng::Stream::initial_state, c.block_size,
                        KernelIsa::baseline);
    FormationBatch got(c.params, c.num_formations, 11, rng::Stream::initial_state, c.block_size,
                       isa);
    ASSERT_EQ(got.kernel_isa(), isa);
    want.set_record_twist(true);
    got.set_record_twist(true);
    std::vector<float> act(static_cast<std::size_t>(want.action_size()));
    int ends = 0;
    for (int step = 0; step < 250; ++step) {
      fill_actions(act, step);
      want.step(executor, act);
      got.step(executor, act);
      const std::string at = "step " + std::to_string(step);
      expect_same_outputs(want, got, at);
      for (int k = 0; k < c.num_formations; ++k) {
        if (want.episode_end()[static_cast<std::size_t>(k)] == 0) continue;
        ++ends;
        const EpisodeSummary a = want.completed_episode(k);
        const EpisodeSummary b = got.completed_episode(k);
        ASSERT_EQ(a.episode, b.episode) << at;
        ASSERT_EQ(bits(a.mean_return), bits(b.mean_return)) << at;
        ASSERT_EQ(bits(a.final_error), bits(b.final_error)) << at;
        ASSERT_EQ(bits(a.final_axle_error), bits(b.final_axle_error)) << at;
        ASSERT_EQ(a.collided, b.collided) << at;
        ASSERT_EQ(bits(a.min_distance), bits(b.min_distance)) << at;
        ASSERT_EQ(bits(a.time_to_formation), bits(b.time_to_formation)) << at;
      }
      expect_same_state(want.saved_state(), got.saved_state(), at);
    }
    EXPECT_GT(ends, 0);  // resets were crossed
    EXPECT_GT(want.nonfinite_actions(), 0U);
  }
}

TEST(KernelIsa, BaselineRuns) {
  FormationBatch batch(FormationParams{}, 5, 1, rng::Stream::initial_state, 256,
                       KernelIsa::baseline);
  EXPECT_EQ(batch.kernel_isa(), KernelIsa::baseline);
  EXPECT_TRUE(kernel_isa_available(KernelIsa::baseline));
}

TEST(KernelIsa, AutomaticPicksTheBestAvailable) {
  const KernelIsa best = best_kernel_isa();
  EXPECT_NE(best, KernelIsa::automatic);
  EXPECT_TRUE(kernel_isa_available(best));
  FormationBatch batch(FormationParams{}, 5, 1);
  EXPECT_EQ(batch.kernel_isa(), best);
  // Nothing wider than `best` is available (the order is baseline < avx2 < avx512).
  if (best == KernelIsa::avx2) {
    EXPECT_FALSE(kernel_isa_available(KernelIsa::avx512));
  }
  if (best == KernelIsa::baseline) {
    EXPECT_FALSE(kernel_isa_available(KernelIsa::avx2));
  }
  std::printf("automatic kernel ISA on this CPU: %s\n", to_string(best));
}

TEST(KernelIsa, AnUnavailablePathIsAClearError) {
  for (KernelIsa isa : {KernelIsa::avx2, KernelIsa::avx512}) {
    if (kernel_isa_available(isa)) continue;
    const std::string msg = testing::message_of_call(
        [&] { FormationBatch(FormationParams{}, 5, 1, rng::Stream::initial_state, 256, isa); });
    EXPECT_NE(msg.find(std::string("kernel-isa: ") + to_string(isa) + " is not available"),
              std::string::npos)
        << msg;
    return;
  }
  GTEST_SKIP() << "every compiled path is available on this CPU: nothing to refuse";
}

// Recording the applied twist (FormationBatch::set_record_twist) is a store more, on every path:
// it changes no output and no other state bit, and without it last_v / last_omega stay zero.
TEST(KernelIsa, RecordingTheTwistChangesNoOtherBit) {
  const par::Executor executor({2, par::Backend::tbb});
  for (KernelIsa isa : {KernelIsa::baseline, KernelIsa::avx2, KernelIsa::avx512}) {
    if (!kernel_isa_available(isa)) continue;
    SCOPED_TRACE(to_string(isa));
    FormationBatch recording(varied_params(), 37, 5, rng::Stream::initial_state, 16, isa);
    FormationBatch plain(varied_params(), 37, 5, rng::Stream::initial_state, 16, isa);
    recording.set_record_twist(true);
    ASSERT_TRUE(recording.record_twist());
    ASSERT_FALSE(plain.record_twist());
    std::vector<float> act(static_cast<std::size_t>(plain.action_size()));
    bool some_twist = false;
    for (int step = 0; step < 130; ++step) {  // two episodes and some
      fill_actions(act, step);
      recording.step(executor, act);
      plain.step(executor, act);
      const std::string at = "step " + std::to_string(step);
      expect_same_outputs(recording, plain, at);
      FormationState want = recording.saved_state();
      const FormationState got = plain.saved_state();
      for (float v : got.last_v) ASSERT_EQ(bits(v), 0U) << at;
      for (float w : got.last_omega) ASSERT_EQ(bits(w), 0U) << at;
      for (float v : want.last_v) some_twist = some_twist || v != 0.0F;
      want.last_v = got.last_v;
      want.last_omega = got.last_omega;
      expect_same_state(want, got, at);
    }
    EXPECT_TRUE(some_twist) << "the recording batch stored no twist";
  }
}

TEST(KernelIsa, Avx2MatchesBaselineBitForBit) { expect_isa_matches_baseline(KernelIsa::avx2); }

TEST(KernelIsa, Avx512MatchesBaselineBitForBit) { expect_isa_matches_baseline(KernelIsa::avx512); }

}  // namespace
}  // namespace formation::envs
