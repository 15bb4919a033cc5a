// MATD3's three changes to MADDPG, each on its own: the smoothing noise (clipped, keyed by
// sample and agent), the delayed actor steps and target Polyak, and the twin critics (with the
// other two switched off and the twin a copy of the first critic, matd3 has maddpg's bits). The
// target's min of the two critics and the smoothed next actions are checked against a naive
// re-implementation in learner_test_maddpg_reference.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "formation/lib/maddpg/maddpg.h"
#include "maddpg_test_util.h"

namespace formation::maddpg {
namespace {

MaddpgConfig matd3_config(PolicyKnowledge mode) {
  MaddpgConfig c = testing::three_agent_config(Algo::matd3, mode, 64);
  c.action_scale = 0.7F;
  return c;
}

std::vector<float> noise_of(const MaddpgConfig& c, std::int64_t update, int agent,
                            std::int64_t row) {
  std::vector<float> noise(static_cast<std::size_t>(c.act_dim));
  target_smoothing_noise(c, update, agent, row, noise);
  return noise;
}

TEST(Matd3Smoothing, NoiseIsClippedToTheClipTimesTheActionScale) {
  MaddpgConfig c = matd3_config(PolicyKnowledge::known);
  c.target_noise_std = 1.0F;  // std 0.7, clip 0.35: about 60 % of the draws are clipped
  c.target_noise_clip = 0.5F;
  const float clip = 0.5F * 0.7F;
  int at_clip = 0;
  int inside = 0;
  for (std::int64_t row = 0; row < 1000; ++row) {
    for (float v : noise_of(c, 5, 1, row)) {
      ASSERT_LE(std::abs(v), clip);
      if (std::abs(v) == clip) {
        ++at_clip;
      } else {
        ++inside;
      }
    }
  }
  EXPECT_GT(at_clip, 1000);
  EXPECT_GT(inside, 500);
}

TEST(Matd3Smoothing, NoiseHasTheStdTimesTheActionScale) {
  MaddpgConfig c = matd3_config(PolicyKnowledge::known);
  c.target_noise_std = 0.2F;
  c.target_noise_clip = 10.0F;  // no clipping
  double sum = 0.0;
  double sum_sq = 0.0;
  const int rows = 20000;
  for (std::int64_t row = 0; row < rows; ++row) {
    for (float v : noise_of(c, 3, 2, row)) {
      const auto d = static_cast<double>(v);
      sum += d;
      sum_sq += d * d;
    }
  }
  const double n = 2.0 * rows;
  EXPECT_NEAR(sum / n, 0.0, 0.005);
  EXPECT_NEAR(std::sqrt(sum_sq / n), 0.2 * 0.7, 0.005);
}

TEST(Matd3Smoothing, NoiseIsKeyedBySampleAgentAndUpdate) {
  const MaddpgConfig c = matd3_config(PolicyKnowledge::known);
  const std::vector<float> a = noise_of(c, 7, 1, 42);
  EXPECT_EQ(noise_of(c, 7, 1, 42), a);  // a pure function of its key
  EXPECT_NE(noise_of(c, 7, 1, 43), a);
  EXPECT_NE(noise_of(c, 7, 2, 42), a);
  EXPECT_NE(noise_of(c, 8, 1, 42), a);
  MaddpgConfig other_seed = c;
  other_seed.seed += 1;
  EXPECT_NE(noise_of(other_seed, 7, 1, 42), a);
  MaddpgConfig no_noise = c;
  no_noise.target_noise_std = 0.0F;
  EXPECT_EQ(noise_of(no_noise, 7, 1, 42), std::vector<float>(2, 0.0F));
}

class Matd3 : public ::testing::TestWithParam<testing::Mode> {};

TEST_P(Matd3, ActorsAndTargetsMoveOnlyOnDelayUpdates) {
  MaddpgConfig c = matd3_config(GetParam().second);
  c.policy_delay = 3;
  MaddpgLearner learner = make_learner(c);
  const par::Executor ex({2, par::Backend::tbb});
  const testing::OwnedMinibatch mb = testing::random_minibatch(c, 2);
  for (int u = 0; u < 7; ++u) {
    const std::vector<AgentNets> before = learner.agents;
    update(learner, ex, mb.view());
    const bool delay_update = (u + 1) % 3 == 0;  // updates 2 and 5
    EXPECT_EQ(steps_actors(c, u), delay_update) << "update " << u;
    for (std::size_t i = 0; i < learner.agents.size(); ++i) {
      const AgentNets& was = before[i];
      const AgentNets& now = learner.agents[i];
      SCOPED_TRACE("update " + std::to_string(u) + ", agent " + std::to_string(i));
      EXPECT_EQ(now.actor.params != was.actor.params, delay_update);
      EXPECT_EQ(now.actor.target != was.actor.target, delay_update);
      EXPECT_EQ(now.critic.target != was.critic.target, delay_update);
      EXPECT_EQ(now.twin_critic.target != was.twin_critic.target, delay_update);
      // The critics and the approximations step on every update.
      EXPECT_NE(now.critic.params, was.critic.params);
      EXPECT_NE(now.twin_critic.params, was.twin_critic.params);
      for (std::size_t j = 0; j < now.approx.size(); ++j) {
        if (now.approx[j].params.empty()) continue;
        EXPECT_NE(now.approx[j].params, was.approx[j].params) << "approximation " << j;
        EXPECT_NE(now.approx[j].target, was.approx[j].target) << "approximation " << j;
      }
      EXPECT_EQ(now.actor.adam.step, (u + 1) / 3);
      EXPECT_EQ(now.critic.adam.step, u + 1);
    }
  }
}

// Every network of the learner but the twin critics.
std::vector<float> weights_but_twins(const MaddpgLearner& learner) {
  MaddpgLearner copy;
  copy.agents = learner.agents;
  for (AgentNets& nets : copy.agents) nets.twin_critic = TrainedNet{};
  return testing::all_weights(copy);
}

TEST_P(Matd3, WithoutSmoothingAndDelayAndWithTwinCopiesItHasTheBitsOfMaddpg) {
  MaddpgConfig c = matd3_config(GetParam().second);
  c.policy_delay = 1;
  c.target_noise_std = 0.0F;
  MaddpgConfig maddpg_config = c;
  maddpg_config.algo = Algo::maddpg;
  MaddpgLearner maddpg = make_learner(maddpg_config);
  MaddpgLearner matd3 = make_learner(c);
  MaddpgLearner matd3_own_twins = make_learner(c);
  // The same first critics (ids of maddpg), so with Q^2 = Q^1 the min is Q^1'.
  for (AgentNets& nets : matd3.agents) nets.twin_critic = nets.critic;
  const par::Executor ex({2, par::Backend::openmp});
  for (std::uint32_t u = 0; u < 12; ++u) {
    const testing::OwnedMinibatch mb = testing::random_minibatch(c, u % 3);
    update(maddpg, ex, mb.view());
    update(matd3, ex, mb.view());
    update(matd3_own_twins, ex, mb.view());
  }
  EXPECT_TRUE(testing::same_bits(weights_but_twins(maddpg), weights_but_twins(matd3)));
  for (const AgentNets& nets : matd3.agents) {
    EXPECT_TRUE(testing::same_bits(nets.twin_critic.params, nets.critic.params));
  }
  // With twins of their own the min of the two takes effect.
  EXPECT_FALSE(testing::same_bits(weights_but_twins(maddpg), weights_but_twins(matd3_own_twins)));
}

TEST_P(Matd3, SmoothingChangesTheResult) {
  MaddpgConfig c = matd3_config(GetParam().second);
  c.policy_delay = 1;
  MaddpgConfig plain = c;
  plain.target_noise_std = 0.0F;
  MaddpgLearner smoothed = make_learner(c);
  MaddpgLearner unsmoothed = make_learner(plain);
  const par::Executor ex({1, par::Backend::openmp});
  const testing::OwnedMinibatch mb = testing::random_minibatch(c, 1);
  update(smoothed, ex, mb.view());
  update(unsmoothed, ex, mb.view());
  const auto gradient = [](const MaddpgLearner& l, int i) {
    const std::span<const float> g = last_gradient(l, i, NetRole::critic);
    return std::vector<float>(g.begin(), g.end());
  };
  for (int i = 0; i < c.num_agents; ++i) EXPECT_NE(gradient(smoothed, i), gradient(unsmoothed, i));
}

TEST(Matd3Config, KeysAreValidatedAndTwinGradientsExistOnlyForMatd3) {
  MaddpgConfig c = matd3_config(PolicyKnowledge::known);
  c.policy_delay = 0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c.policy_delay = 1001;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c.policy_delay = 2;
  c.target_noise_std = -0.1F;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c.target_noise_std = 0.2F;
  c.target_noise_clip = -1.0F;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c.target_noise_clip = 0.5F;
  EXPECT_NO_THROW(c.validate());
  EXPECT_EQ(to_string(Algo::matd3), "matd3");
  MaddpgConfig m = c;
  m.algo = Algo::maddpg;
  const MaddpgLearner maddpg = make_learner(m);
  EXPECT_TRUE(maddpg.agents[0].twin_critic.params.empty());
  EXPECT_THROW(last_gradient(maddpg, 0, NetRole::twin_critic), std::invalid_argument);
  // The knobs do nothing to maddpg: always an actor step.
  for (std::int64_t u = 0; u < 5; ++u) EXPECT_TRUE(steps_actors(m, u));
  const MaddpgLearner matd3 = make_learner(c);
  EXPECT_EQ(matd3.agents[0].twin_critic.params.size(), matd3.agents[0].critic.params.size());
  EXPECT_NE(matd3.agents[0].twin_critic.params, matd3.agents[0].critic.params);
}

INSTANTIATE_TEST_SUITE_P(Modes, Matd3, testing::matd3_modes(), testing::mode_name);

}  // namespace
}  // namespace formation::maddpg
