// Bitwise-equal weights after 50 updates (and equal actions) for threads 1, 2, 3, 8 and both
// backends, in every mode.
#include <gtest/gtest.h>

#include <vector>

#include "formation/lib/maddpg/maddpg.h"
#include "maddpg_test_util.h"

namespace formation::maddpg {
namespace {

MaddpgConfig small_config(Algo algo, PolicyKnowledge mode) {
  return testing::three_agent_config(algo, mode, 64);  // 64, 64, 64, 8: four blocks
}

struct RunResult {
  std::vector<float> weights;
  std::vector<float> actions;
  double last_critic_loss = 0.0;
  double last_distance = 0.0;
};

RunResult run(const MaddpgConfig& c, const par::ExecutorConfig& ec) {
  par::Executor ex(ec);
  MaddpgLearner learner = make_learner(c);
  std::vector<testing::OwnedMinibatch> batches;
  for (std::uint32_t k = 0; k < 5; ++k) batches.push_back(testing::random_minibatch(c, k));
  RunResult r;
  for (int u = 0; u < 50; ++u) {
    const UpdateMetrics m = update(learner, ex, batches[static_cast<std::size_t>(u % 5)].view());
    r.last_critic_loss = m.critic_loss;
    r.last_distance = m.approx_distance;
  }
  r.weights = testing::all_weights(learner);
  const int formations = 100;
  std::vector<float> obs(static_cast<std::size_t>(c.num_agents * c.obs_dim * formations));
  rng::Lane lane(5, rng::Stream::test, 0);
  for (float& x : obs) x = lane.next_normal();
  r.actions.assign(static_cast<std::size_t>(c.num_agents * c.act_dim * formations), 0.0F);
  act(learner, ex, obs.data(), formations, 1234, true, r.actions.data());
  return r;
}

class Determinism : public ::testing::TestWithParam<testing::Mode> {};

TEST_P(Determinism, SameBitsForEveryThreadCountAndBackend) {
  const MaddpgConfig c = small_config(GetParam().first, GetParam().second);
  const RunResult want = run(c, {1, par::Backend::openmp});
  for (par::Backend backend : {par::Backend::openmp, par::Backend::tbb}) {
    for (int threads : {1, 2, 3, 8}) {
      if (threads == 1 && backend == par::Backend::openmp) continue;
      const RunResult got = run(c, {threads, backend});
      EXPECT_TRUE(testing::same_bits(want.weights, got.weights))
          << "threads " << threads << " backend " << par::to_string(backend);
      EXPECT_TRUE(testing::same_bits(want.actions, got.actions))
          << "threads " << threads << " backend " << par::to_string(backend);
      EXPECT_EQ(want.last_critic_loss, got.last_critic_loss);
      EXPECT_EQ(want.last_distance, got.last_distance);
    }
  }
}

TEST_P(Determinism, DifferentSeedsGiveDifferentWeights) {
  MaddpgConfig c = small_config(GetParam().first, GetParam().second);
  const RunResult a = run(c, {2, par::Backend::openmp});
  c.seed += 1;
  const RunResult b = run(c, {2, par::Backend::openmp});
  EXPECT_FALSE(testing::same_bits(a.weights, b.weights));
}

INSTANTIATE_TEST_SUITE_P(Modes, Determinism, testing::all_modes(), testing::mode_name);

}  // namespace
}  // namespace formation::maddpg
