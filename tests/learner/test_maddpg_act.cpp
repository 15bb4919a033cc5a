// act(): the deterministic actions are the robots' inference bits times the action scale;
// exploration noise has the scheduled std, is keyed by (seed, formation, env step) and is
// clipped to the action box. MaddpgConfig::validate names key, value and range.
#include <gtest/gtest.h>

#include <algorithm>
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

TEST(Act, PerFormationNoiseScalesEachFormationsStdByItsOwnFactor) {
  MaddpgConfig c = act_config();
  c.action_scale = 100.0F;  // no clipping: the noise itself is measured
  c.noise_scale_min = 0.0F;
  c.noise_scale_max = 2.0F;
  MaddpgLearner learner = make_learner(c);
  par::Executor ex({2, par::Backend::openmp});
  const int formations = 200;
  const std::vector<float> obs = random_obs(c, formations, 4);
  const std::size_t n = static_cast<std::size_t>(c.num_agents * c.act_dim * formations);
  std::vector<float> clean(n), noisy(n);
  act(learner, ex, obs.data(), formations, 500, false, clean.data());
  // The factors: fixed per formation (the same at every step), uniform over [0, 2].
  double factor_sum = 0.0;
  float factor_min = 2.0F, factor_max = 0.0F;
  const int drawn = 4000;
  for (int f = 0; f < drawn; ++f) {
    const float factor = noise_scale(c, f);
    ASSERT_GE(factor, 0.0F);
    ASSERT_LE(factor, 2.0F);
    factor_sum += static_cast<double>(factor);
    factor_min = std::min(factor_min, factor);
    factor_max = std::max(factor_max, factor);
  }
  EXPECT_NEAR(factor_sum / drawn, 1.0, 0.05);
  EXPECT_LT(factor_min, 0.01F);
  EXPECT_GT(factor_max, 1.99F);
  // Over many steps the noise of formation f has std noise_std * factor_f.
  const std::vector<int> probes = {0, 1, 2, 100, 199};
  std::vector<double> sq(probes.size(), 0.0);
  const int steps = 400;
  for (int step = 0; step < steps; ++step) {
    act(learner, ex, obs.data(), formations, 500 + step, true, noisy.data());
    for (std::size_t p = 0; p < probes.size(); ++p) {
      for (int a = 0; a < c.num_agents * c.act_dim; ++a) {
        const auto k = static_cast<std::size_t>(a * formations + probes[p]);
        const double d = static_cast<double>(noisy[k] - clean[k]);
        sq[p] += d * d;
      }
    }
  }
  // The schedule's std changes over these steps; its mean square is averaged the same way.
  double schedule_sq = 0.0;
  for (int step = 0; step < steps; ++step) {
    const double s = static_cast<double>(noise_std(c, 500 + step));
    schedule_sq += s * s;
  }
  for (std::size_t p = 0; p < probes.size(); ++p) {
    const double factor = static_cast<double>(noise_scale(c, probes[p]));
    const double measured = std::sqrt(sq[p] / (steps * c.num_agents * c.act_dim));
    EXPECT_NEAR(measured, factor * std::sqrt(schedule_sq / steps), 0.05 * factor + 1e-6)
        << "formation " << probes[p];
  }
  // Equal bounds: one factor for every formation, exactly that value.
  c.noise_scale_min = c.noise_scale_max = 0.5F;
  EXPECT_EQ(noise_scale(c, 7), 0.5F);
}

TEST(Act, UnitNoiseScalesKeepTheScheduleBits) {
  MaddpgConfig c = act_config();
  MaddpgLearner plain = make_learner(c);
  c.noise_scale_min = c.noise_scale_max = 1.0F;
  MaddpgLearner unit = make_learner(c);
  c.noise_scale_min = 0.999F;
  MaddpgLearner spread = make_learner(c);
  par::Executor ex({1, par::Backend::openmp});
  const int formations = 500;
  const std::vector<float> obs = random_obs(c, formations, 5);
  const std::size_t n = static_cast<std::size_t>(c.num_agents * c.act_dim * formations);
  std::vector<float> a(n), b(n), d(n);
  act(plain, ex, obs.data(), formations, 10, true, a.data());
  act(unit, ex, obs.data(), formations, 10, true, b.data());
  act(spread, ex, obs.data(), formations, 10, true, d.data());
  EXPECT_EQ(a, b);
  EXPECT_NE(a, d);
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

// The per-row discount of n-step returns (MinibatchView::discount) replaces gamma in the target
// y = r + discount (1 - terminal) Q'.
TEST(Update, PerRowDiscountReplacesGamma) {
  for (const PolicyKnowledge mode : {PolicyKnowledge::known, PolicyKnowledge::inferred}) {
    MaddpgConfig c = act_config();
    c.policy_knowledge = mode;
    c.gamma = 0.9F;
    par::Executor ex({2, par::Backend::openmp});
    const testing::OwnedMinibatch mb = testing::random_minibatch(c, 3);
    const auto weights_after = [&](const std::vector<float>* discount, bool all_terminal) {
      MaddpgLearner learner = make_learner(c);
      testing::OwnedMinibatch m = mb;
      if (all_terminal) std::fill(m.terminal.begin(), m.terminal.end(), 1.0F);
      MinibatchView v = m.view();
      if (discount != nullptr) v.discount = discount->data();
      for (int k = 0; k < 5; ++k) update(learner, ex, v);
      std::vector<float> w;
      for (const AgentNets& a : learner.agents) {
        w.insert(w.end(), a.critic.params.begin(), a.critic.params.end());
        w.insert(w.end(), a.actor.params.begin(), a.actor.params.end());
      }
      return w;
    };
    const auto rows = static_cast<std::size_t>(c.batch_size);
    const std::vector<float> gamma(rows, 0.9F), zero(rows, 0.0F);
    std::vector<float> mixed(rows, 0.9F);
    for (std::size_t k = 0; k < rows; k += 3) mixed[k] = 0.729F;  // 3-step returns
    const std::vector<float> plain = weights_after(nullptr, false);
    EXPECT_EQ(weights_after(&gamma, false), plain);
    EXPECT_EQ(weights_after(&zero, false), weights_after(nullptr, true));
    EXPECT_NE(weights_after(&mixed, false), plain);
  }
}

TEST(NoiseSchedule, DecaysLinearlyThenStays) {
  const MaddpgConfig c = act_config();
  EXPECT_FLOAT_EQ(noise_std(c, 0), 0.3F);
  EXPECT_FLOAT_EQ(noise_std(c, 250), 0.25F);
  EXPECT_FLOAT_EQ(noise_std(c, 1000), 0.1F);
  EXPECT_FLOAT_EQ(noise_std(c, 100000), 0.1F);
}

TEST(LearningRateSchedule, OneThenLinearThenFinal) {
  MaddpgConfig c;
  EXPECT_FLOAT_EQ(learning_rate_factor(c, 0), 1.0F);  // off by default
  EXPECT_FLOAT_EQ(learning_rate_factor(c, 1000000), 1.0F);
  c.lr_decay_start = 1000;
  c.lr_decay_end = 3000;
  c.lr_final_fraction = 0.2F;
  EXPECT_FLOAT_EQ(learning_rate_factor(c, 0), 1.0F);
  EXPECT_FLOAT_EQ(learning_rate_factor(c, 1000), 1.0F);
  EXPECT_FLOAT_EQ(learning_rate_factor(c, 2000), 0.6F);
  EXPECT_FLOAT_EQ(learning_rate_factor(c, 2500), 0.4F);
  EXPECT_FLOAT_EQ(learning_rate_factor(c, 3000), 0.2F);
  EXPECT_FLOAT_EQ(learning_rate_factor(c, 1000000), 0.2F);
  c.lr_decay_end = 1000;  // end <= start: no decay
  EXPECT_FLOAT_EQ(learning_rate_factor(c, 5000), 1.0F);
}

// The factor scales the Adam steps of every network: factor 0 freezes the online weights,
// factor 0.5 halves the step (the step is linear in the rate).
TEST(LearningRateSchedule, ScalesTheStepsOfEveryNetwork) {
  MaddpgConfig c = act_config();
  c.policy_knowledge = PolicyKnowledge::inferred;
  const testing::OwnedMinibatch mb = testing::random_minibatch(c, 3);
  par::Executor ex({1, par::Backend::openmp});
  const auto params_after_one_update = [&](float fraction) {
    MaddpgConfig d = c;
    d.lr_decay_start = 0;
    d.lr_decay_end = 1;
    d.lr_final_fraction = fraction;
    MaddpgLearner learner = make_learner(d);
    learner.update_count = 5;  // past lr_decay_end: the factor is the final fraction
    std::vector<std::vector<float>> before;
    for (const AgentNets& a : learner.agents) {
      before.push_back(a.actor.params);
      before.push_back(a.critic.params);
      for (const TrainedNet& n : a.approx) before.push_back(n.params);
    }
    update(learner, ex, mb.view());
    std::vector<std::vector<float>> steps;
    std::size_t at = 0;
    const auto step_of = [&](const std::vector<float>& now) {
      std::vector<float> step(now.size());
      for (std::size_t k = 0; k < now.size(); ++k) step[k] = now[k] - before[at][k];
      ++at;
      steps.push_back(step);
    };
    for (const AgentNets& a : learner.agents) {
      step_of(a.actor.params);
      step_of(a.critic.params);
      for (const TrainedNet& n : a.approx) step_of(n.params);
    }
    return steps;
  };
  const auto full = params_after_one_update(1.0F);
  const auto half = params_after_one_update(0.5F);
  const auto frozen = params_after_one_update(0.0F);
  ASSERT_EQ(full.size(), half.size());
  std::vector<bool> is_actor;
  for (int a = 0; a < c.num_agents; ++a) {
    is_actor.push_back(true);
    is_actor.push_back(false);
    for (int j = 0; j < c.num_agents; ++j) is_actor.push_back(false);
  }
  ASSERT_EQ(is_actor.size(), full.size());
  std::size_t moved = 0;
  for (std::size_t n = 0; n < full.size(); ++n) {
    for (std::size_t k = 0; k < full[n].size(); ++k) {
      EXPECT_EQ(frozen[n][k], 0.0F) << "network " << n << " parameter " << k;
      // Actors step through the already updated critic (whose step was scaled too), so only
      // the critics' and approximations' steps are exactly proportional.
      if (!is_actor[n]) {
        EXPECT_NEAR(half[n][k], 0.5F * full[n][k], 1e-6F + 1e-3F * std::fabs(full[n][k]))
            << "network " << n << " parameter " << k;
      }
      moved += full[n][k] != 0.0F ? 1 : 0;
    }
  }
  EXPECT_GT(moved, full.size() * 100);  // the full-rate update did move the weights
}

TEST(MaddpgConfigValidate, NamesKeyValueAndRange) {
  MaddpgConfig c;
  c.gamma = 1.5F;
  try {
    c.validate();
    FAIL() << "gamma 1.5 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "gamma: 1.5 is outside the valid range [0, 1]");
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
  c = MaddpgConfig{};
  c.noise_scale_min = 0.6F;
  c.noise_scale_max = 0.5F;
  try {
    c.validate();
    FAIL() << "noise-scale-min above noise-scale-max accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("noise-scale-min: 0.6"), std::string::npos) << e.what();
  }
  c = MaddpgConfig{};
  c.n_step = 0;
  try {
    c.validate();
    FAIL() << "n-step 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "n-step: 0 is outside the valid range [1, 64]");
  }
  c = MaddpgConfig{};
  c.lr_final_fraction = 1.5F;
  try {
    c.validate();
    FAIL() << "lr_final_fraction 1.5 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "lr-final-fraction: 1.5 is outside the valid range [0, 1]");
  }
  c = MaddpgConfig{};
  c.approx_window = -1;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  EXPECT_EQ(to_string(Algo::ddpg), "ddpg");
  EXPECT_EQ(to_string(PolicyKnowledge::inferred), "inferred");
  EXPECT_NO_THROW(MaddpgConfig{}.validate());
}

}  // namespace
}  // namespace formation::maddpg
