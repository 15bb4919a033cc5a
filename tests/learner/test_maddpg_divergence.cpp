// maddpg::update names the first network whose loss, gradient norm or updated weights are not
// finite (UpdateMetrics::non_finite_network / non_finite_quantity), and nothing on a healthy one.
#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <vector>

#include "formation/lib/maddpg/maddpg.h"
#include "maddpg_test_util.h"

namespace formation::maddpg {
namespace {

constexpr float nan_value = std::numeric_limits<float>::quiet_NaN();
constexpr float inf_value = std::numeric_limits<float>::infinity();

struct Reported {
  std::string network;
  std::string quantity;
};

// One update of a fresh learner of `mode` after `poison` changed it.
template <class Poison>
Reported update_after(testing::Mode mode, const Poison& poison) {
  const MaddpgConfig c = testing::three_agent_config(mode.first, mode.second, 64);
  par::Executor ex(par::ExecutorConfig{2, par::Backend::openmp});
  MaddpgLearner learner = make_learner(c);
  const testing::OwnedMinibatch mb = testing::random_minibatch(c, 0);
  poison(learner);
  const UpdateMetrics m = update(learner, ex, mb.view());
  return {m.non_finite_network, m.non_finite_quantity};
}

class Divergence : public ::testing::TestWithParam<testing::Mode> {};

TEST_P(Divergence, HealthyUpdatesReportNothing) {
  const MaddpgConfig c = testing::three_agent_config(GetParam().first, GetParam().second, 64);
  par::Executor ex(par::ExecutorConfig{2, par::Backend::openmp});
  MaddpgLearner learner = make_learner(c);
  for (std::uint32_t u = 0; u < 6; ++u) {
    const testing::OwnedMinibatch mb = testing::random_minibatch(c, u);
    const UpdateMetrics m = update(learner, ex, mb.view());
    EXPECT_EQ(m.non_finite_network, "") << "update " << u;
    EXPECT_EQ(m.non_finite_quantity, "") << "update " << u;
  }
}

// A NaN output bias (the last parameter, mlp_shape.h) makes every output NaN, whatever the
// activations do with a NaN (a ReLU may squash one in a hidden layer; then the weights report).
TEST_P(Divergence, NaNCriticWeightIsTheCriticsLoss) {
  const Reported r = update_after(
      GetParam(), [](MaddpgLearner& l) { l.agents[1].critic.params.back() = nan_value; });
  EXPECT_EQ(r.network, "critic 1");
  EXPECT_EQ(r.quantity, "loss");
}

TEST_P(Divergence, OverflowingAdamStepIsTheNetworksWeights) {
  // Finite loss and gradient; a negative second moment makes the step's square root NaN.
  const Reported r = update_after(GetParam(), [](MaddpgLearner& l) {
    for (float& v : l.agents[2].critic.adam.v) v = -inf_value;
  });
  EXPECT_EQ(r.network, "critic 2");
  EXPECT_EQ(r.quantity, "weights");
}

TEST_P(Divergence, NaNActorWeightIsTheActor) {
  // The critics' targets read the target actor, untouched here: the first bad network is the
  // actor, on an update that steps the actors (matd3: update_count + 1 a multiple of the policy
  // delay; an update that does not leaves the actors alone). Its NaN actions pass
  // the critic's ReLUs, which may squash them (then its gradient, through the tanh head, or its
  // weights report), so only the network is certain.
  const Reported r = update_after(GetParam(), [](MaddpgLearner& l) {
    l.agents[0].actor.params.back() = nan_value;
    l.update_count = l.config.policy_delay - 1;
  });
  EXPECT_EQ(r.network, "actor 0");
  EXPECT_NE(r.quantity, "");
}

INSTANTIATE_TEST_SUITE_P(Modes, Divergence, testing::all_modes(), testing::mode_name);

TEST(DivergenceMatd3, NaNTwinCriticWeightIsTheTwinCritic) {
  const Reported r = update_after({Algo::matd3, PolicyKnowledge::known}, [](MaddpgLearner& l) {
    l.agents[2].twin_critic.params.back() = nan_value;
  });
  EXPECT_EQ(r.network, "twin_critic 2");
  EXPECT_EQ(r.quantity, "loss");
}

TEST(DivergenceInferred, NaNApproximationWeightIsThePair) {
  // Agent 1's model of agent 2; the critics read its target, untouched here.
  const Reported r = update_after({Algo::maddpg, PolicyKnowledge::inferred}, [](MaddpgLearner& l) {
    l.agents[1].approx[2].params.back() = nan_value;
  });
  EXPECT_EQ(r.network, "approx 1->2");
  EXPECT_EQ(r.quantity, "loss");
}

TEST(DivergenceOrder, TheFirstNetworkIsReported) {
  // Critic 0 comes before actor 0 and critic 2.
  const Reported r = update_after({Algo::maddpg, PolicyKnowledge::known}, [](MaddpgLearner& l) {
    l.agents[0].actor.params[0] = nan_value;
    l.agents[2].critic.params[0] = nan_value;
    for (float& v : l.agents[0].critic.adam.v) v = -inf_value;
  });
  EXPECT_EQ(r.network, "critic 0");
  EXPECT_EQ(r.quantity, "weights");
}

}  // namespace
}  // namespace formation::maddpg
