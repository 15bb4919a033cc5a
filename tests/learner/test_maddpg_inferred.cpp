// Inferred mode: the approximations mu_hat_j^i converge to a fixed, known policy of agent j
// (mean to the policy, std to the exploration noise that generated the stored actions).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "formation/lib/maddpg/maddpg.h"
#include "maddpg_test_util.h"

namespace formation::maddpg {
namespace {

// Agent j's fixed policy: 0.8 * tanh(M_j o), M_j a fixed 2 x 3 matrix.
void fixed_policy(int j, const float* o, float* a) {
  const float m[2][2][3] = {{{1.0F, -0.5F, 0.3F}, {0.2F, 0.8F, -1.0F}},
                            {{-0.7F, 0.4F, 0.9F}, {0.6F, -0.3F, 0.5F}}};
  for (int c = 0; c < 2; ++c) {
    float z = 0.0F;
    for (int f = 0; f < 3; ++f) z += m[j][c][f] * o[f];
    a[c] = 0.8F * std::tanh(z);
  }
}

testing::OwnedMinibatch policy_minibatch(const MaddpgConfig& c, std::uint32_t index, float noise) {
  testing::OwnedMinibatch mb = testing::random_minibatch(c, index);
  rng::Lane lane(5, rng::Stream::test, index);
  const int b = c.batch_size;
  for (int j = 0; j < c.num_agents; ++j) {
    for (int k = 0; k < b; ++k) {
      float o[3];
      float a[2];
      for (int f = 0; f < 3; ++f) o[f] = mb.obs[static_cast<std::size_t>((j * 3 + f) * b + k)];
      fixed_policy(j, o, a);
      for (int e = 0; e < 2; ++e) {
        mb.act[static_cast<std::size_t>((j * 2 + e) * b + k)] = a[e] + noise * lane.next_normal();
      }
    }
  }
  return mb;
}

// Mean distance between agent i's approximation of agent j and j's policy, and the mean std.
std::pair<double, double> approximation_error(const MaddpgLearner& learner, int i, int j) {
  const MaddpgConfig& c = learner.config;
  const TrainedNet& net =
      learner.agents[static_cast<std::size_t>(i)].approx[static_cast<std::size_t>(j)];
  const int n = 500;
  nn::Matrix<float> obs(n, 3);
  rng::Lane lane(6, rng::Stream::test, 0);
  for (int k = 0; k < n; ++k)
    for (int f = 0; f < 3; ++f) obs(k, f) = lane.next_normal();
  nn::MlpWorkspace<float> ws = nn::make_workspace<float>(net.shape, n, false);
  nn::mlp_forward<float>(net.shape, net.params.data(), nn::const_rows(obs, 0, n), ws, 0);
  const auto out = nn::output_rows(ws, 0, n);
  double distance = 0.0;
  double std_sum = 0.0;
  for (int k = 0; k < n; ++k) {
    float o[3] = {obs(k, 0), obs(k, 1), obs(k, 2)};
    float a[2];
    fixed_policy(j, o, a);
    double sq = 0.0;
    for (int e = 0; e < 2; ++e) {
      // The network's tanh outputs: the mean's and the std's.
      const double mean = static_cast<double>(c.action_scale) * static_cast<double>(out(k, e));
      sq += (mean - static_cast<double>(a[e])) * (mean - static_cast<double>(a[e]));
      std_sum += static_cast<double>(c.approx_std_min) +
                 0.5 * static_cast<double>(c.approx_std_max - c.approx_std_min) *
                     (static_cast<double>(out(k, 2 + e)) + 1.0);
    }
    distance += std::sqrt(sq);
  }
  return {distance / n, std_sum / (2 * n)};
}

// Two agents with 3-d observations, small nets: the approximations are the part under test.
MaddpgConfig two_agent_inferred_config() {
  MaddpgConfig c;
  c.num_agents = 2;
  c.obs_dim = 3;
  c.actor_hidden = {16};
  c.critic_hidden = {16};
  c.approx_hidden = {32, 32};
  c.batch_size = 256;
  c.block_size = 64;
  c.policy_knowledge = PolicyKnowledge::inferred;
  c.lr_approx = 3e-3F;
  c.seed = 4;
  return c;
}

TEST(InferredPolicies, ApproximationsConvergeToAFixedKnownPolicy) {
  const MaddpgConfig c = two_agent_inferred_config();
  const float noise = 0.1F;
  MaddpgLearner learner = make_learner(c);
  par::Executor ex({1, par::Backend::openmp});
  const auto [d0_01, s0_01] = approximation_error(learner, 0, 1);
  const auto [d0_10, s0_10] = approximation_error(learner, 1, 0);
  EXPECT_GT(d0_01, 0.3);
  EXPECT_GT(d0_10, 0.3);
  UpdateMetrics last;
  for (std::uint32_t u = 0; u < 600; ++u) {
    const testing::OwnedMinibatch mb = policy_minibatch(c, u, noise);
    last = update(learner, ex, mb.view());
  }
  for (const auto& [i, j] : {std::pair{0, 1}, std::pair{1, 0}}) {
    const auto [distance, std_dev] = approximation_error(learner, i, j);
    EXPECT_LT(distance, 0.05) << "approximation of agent " << j << " by agent " << i;
    EXPECT_NEAR(std_dev, noise, 0.03) << "approximation of agent " << j << " by agent " << i;
  }
  // Gaussian NLL of N(0, 0.1^2) noise per component is log(0.1) + 0.5 log(2 pi e) ~ -0.88.
  EXPECT_LT(last.approx_loss, 2 * (-0.88 + 0.3));
}

// With latest samples (MinibatchView::approx_obs/act) the approximations fit those, not the
// minibatch: here the minibatch's actions are random noise and only the latest samples follow
// agent j's policy, so they converge only because update() reads the latest samples.
TEST(InferredPolicies, ApproximationsFitTheLatestSamplesWhenGiven) {
  const MaddpgConfig c = two_agent_inferred_config();
  MaddpgLearner with_latest = make_learner(c);
  MaddpgLearner without = make_learner(c);
  par::Executor ex({1, par::Backend::openmp});
  for (std::uint32_t u = 0; u < 600; ++u) {
    const testing::OwnedMinibatch stale = testing::random_minibatch(c, 1000 + u);
    const testing::OwnedMinibatch latest = policy_minibatch(c, u, 0.1F);
    MinibatchView view = stale.view();
    update(without, ex, view);
    view.approx_ld = latest.batch;
    view.approx_obs = latest.obs.data();
    view.approx_act = latest.act.data();
    update(with_latest, ex, view);
  }
  for (const auto& [i, j] : {std::pair{0, 1}, std::pair{1, 0}}) {
    EXPECT_LT(approximation_error(with_latest, i, j).first, 0.05)
        << "approximation of agent " << j << " by agent " << i;
    EXPECT_GT(approximation_error(without, i, j).first, 0.2)
        << "approximation of agent " << j << " by agent " << i << " fitted to random actions";
  }
  MinibatchView bad = testing::random_minibatch(c, 0).view();
  const testing::OwnedMinibatch latest = policy_minibatch(c, 0, 0.1F);
  bad.approx_ld = c.batch_size - 1;
  bad.approx_obs = latest.obs.data();
  bad.approx_act = latest.act.data();
  EXPECT_THROW(update(with_latest, ex, bad), std::invalid_argument);
}

}  // namespace
}  // namespace formation::maddpg
