// act(): the deterministic actions are the robots' inference bits times the action scale;
// exploration noise has the scheduled std, is keyed by (seed, formation, env step) and is
// clipped to the action box. MaddpgConfig::validate names key, value and range.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "formation/core/mlp_inference.h"
#include "formation/lib/maddpg/maddpg.h"
#include "maddpg_test_util.h"

namespace formation::maddpg {
namespace {

MaddpgConfig act_config() {
  MaddpgConfig c;
  c.num_agents = 3;
  c.obs_dim = 6;
  c.action_scale = 0.8F;
  c.batch_size = 64;
  c.block_size = 128;
  c.max_act_batch = 4000;
  c.noise_std_initial = 0.3F;
  c.noise_std_final = 0.1F;
  c.noise_decay_steps = 1000;
  c.seed = 17;
  return c;
}

std::vector<float> random_obs(const MaddpgConfig& c, int formations, std::uint32_t index) {
  std::vector<float> obs(static_cast<std::size_t>(c.num_agents * c.obs_dim * formations));
  rng::Lane lane(3, rng::Stream::test, index);
  for (float& x : obs) x = lane.next_normal();
  return obs;
}

TEST(Act, DeterministicActionsAreTheInferenceBitsTimesTheScale) {
  const MaddpgConfig c = act_config();
  MaddpgLearner learner = make_learner(c);
  // Train a little so the actor is not near zero.
  par::Executor ex({1, par::Backend::openmp});
  const testing::OwnedMinibatch mb = testing::random_minibatch(c, 0);
  for (int k = 0; k < 20; ++k) update(learner, ex, mb.view());
  const int formations = 100;  // one block
  const std::vector<float> obs = random_obs(c, formations, 1);
  std::vector<float> actions(static_cast<std::size_t>(c.num_agents * c.act_dim * formations));
  act(learner, ex, obs.data(), formations, 0, false, actions.data());
  for (int i = 0; i < c.num_agents; ++i) {
    MlpInference inference(actor_shape(learner, i), actor_params(learner, i), formations);
    const Eigen::Map<const Eigen::MatrixXf> x(obs.data() + i * c.obs_dim * formations, formations,
                                              c.obs_dim);
    const Eigen::Map<const Eigen::MatrixXf> out = inference.forward(x);
    for (int e = 0; e < c.act_dim; ++e) {
      for (int k = 0; k < formations; ++k) {
        ASSERT_EQ(actions[static_cast<std::size_t>((i * c.act_dim + e) * formations + k)],
                  c.action_scale * out(k, e));
      }
    }
  }
}

TEST(Act, NoiseHasTheScheduledStdAndIsClippedAndKeyed) {
  MaddpgConfig c = act_config();
  c.action_scale = 0.5F;
  MaddpgLearner learner = make_learner(c);
  par::Executor ex({1, par::Backend::openmp});
  const int formations = 4000;
  const std::vector<float> obs = random_obs(c, formations, 2);
  const std::size_t n = static_cast<std::size_t>(c.num_agents * c.act_dim * formations);
  std::vector<float> clean(n), noisy(n), again(n), later(n);
  act(learner, ex, obs.data(), formations, 500, false, clean.data());
  act(learner, ex, obs.data(), formations, 500, true, noisy.data());
  act(learner, ex, obs.data(), formations, 500, true, again.data());
  act(learner, ex, obs.data(), formations, 501, true, later.data());
  EXPECT_EQ(noisy, again);
  EXPECT_NE(noisy, later);
  const double want_std = 0.2;  // halfway from 0.3 to 0.1
  EXPECT_FLOAT_EQ(noise_std(c, 500), 0.2F);
  double sum = 0.0, sq = 0.0;
  std::size_t unclipped = 0;
  bool clipped_seen = false;
  for (std::size_t k = 0; k < n; ++k) {
    ASSERT_LE(std::abs(noisy[k]), c.action_scale);
    if (std::abs(noisy[k]) == c.action_scale) {
      clipped_seen = true;
      continue;
    }
    // Fresh actors output ~0, so unclipped noise is never near the box edge's cut.
    if (std::abs(clean[k]) > 0.05F) continue;
    const double d = static_cast<double>(noisy[k] - clean[k]);
    sum += d;
    sq += d * d;
    ++unclipped;
  }
  ASSERT_GT(unclipped, n / 2);
  const double mean = sum / static_cast<double>(unclipped);
  const double std_dev = std::sqrt(sq / static_cast<double>(unclipped) - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.01);
  // Clipping at |a| = 0.5 = 2.5 std trims the tails a little: the std of the rest is lower.
  EXPECT_NEAR(std_dev, want_std, 0.02);
  EXPECT_TRUE(clipped_seen);
}

TEST(Act, RejectsTooManyFormations) {
  const MaddpgConfig c = act_config();
  MaddpgLearner learner = make_learner(c);
  par::Executor ex({1, par::Backend::openmp});
  std::vector<float> buf(static_cast<std::size_t>(c.num_agents * c.obs_dim * 4001));
  std::vector<float> out(static_cast<std::size_t>(c.num_agents * c.act_dim * 4001));
  EXPECT_THROW(act(learner, ex, buf.data(), 4001, 0, false, out.data()), std::invalid_argument);
}

TEST(Update, RejectsAMinibatchOfTheWrongSize) {
  MaddpgConfig c = act_config();
  MaddpgLearner learner = make_learner(c);
  par::Executor ex({1, par::Backend::openmp});
  c.batch_size = 32;
  const testing::OwnedMinibatch small = testing::random_minibatch(c, 0);
  try {
    update(learner, ex, small.view());
    FAIL() << "accepted 32 rows for batch_size 64";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("batch_size 64"), std::string::npos) << e.what();
  }
  EXPECT_EQ(learner.update_count, 0);
}

TEST(NoiseSchedule, DecaysLinearlyThenStays) {
  const MaddpgConfig c = act_config();
  EXPECT_FLOAT_EQ(noise_std(c, 0), 0.3F);
  EXPECT_FLOAT_EQ(noise_std(c, 250), 0.25F);
  EXPECT_FLOAT_EQ(noise_std(c, 1000), 0.1F);
  EXPECT_FLOAT_EQ(noise_std(c, 100000), 0.1F);
}

TEST(MaddpgConfigValidate, NamesKeyValueAndRange) {
  MaddpgConfig c;
  c.gamma = 1.5F;
  try {
    c.validate();
    FAIL() << "gamma 1.5 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "maddpg.gamma: 1.5 is outside the valid range 0..1");
  }
  c = MaddpgConfig{};
  c.num_agents = 0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = MaddpgConfig{};
  c.critic_hidden = {};
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = MaddpgConfig{};
  c.lr_actor = std::nanf("");
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = MaddpgConfig{};
  c.algo = Algo::ddpg;
  c.policy_knowledge = PolicyKnowledge::inferred;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  EXPECT_THROW(policy_knowledge_from_string("guessed"), std::invalid_argument);
  EXPECT_EQ(algo_from_string("ddpg"), Algo::ddpg);
  EXPECT_NO_THROW(MaddpgConfig{}.validate());
}

}  // namespace
}  // namespace formation::maddpg
