// Every network kernel path this CPU runs (formation/core/mlp_kernels.h) trains, acts and infers
// with the bits of the baseline path: the learner's weights, targets and Adam moments after 20
// updates in every mode, the actions of act() with and without noise, and the robots'
// MlpInference of the exported actors. A path the CPU lacks is skipped with the reason printed.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "formation/core/kernel_isa.h"
#include "formation/core/mlp_inference.h"
#include "formation/lib/maddpg/maddpg.h"
#include "maddpg_test_util.h"

namespace formation::maddpg {
namespace {

// Widths that fill whole vectors and tiles (64) and leave tails on every vector width (19, 33,
// 21 critic inputs, 5 observations); blocks of 64, 64, 64 and 8 rows.
MaddpgConfig isa_config(Algo algo, PolicyKnowledge mode) {
  MaddpgConfig c = testing::three_agent_config(algo, mode, 64);
  c.actor_hidden = {64, 19};
  c.critic_hidden = {64, 33};
  c.approx_hidden = {40};
  return c;
}

struct Trained {
  std::vector<float> weights;
  std::vector<float> explore_actions;
  std::vector<float> actions;
  std::vector<float> inference;  // MlpInference of every exported actor, scaled, on `obs`
  double critic_loss = 0.0;
  double actor_loss = 0.0;
  double approx_loss = 0.0;
  double distance = 0.0;
};

constexpr int kFormations = 77;

std::vector<float> observations(const MaddpgConfig& c) {
  std::vector<float> obs(static_cast<std::size_t>(c.num_agents * c.obs_dim * kFormations));
  rng::Lane lane(9, rng::Stream::test, 3);
  for (float& x : obs) x = 2.0F * lane.next_normal();
  return obs;
}

Trained train(const MaddpgConfig& c, KernelIsa isa) {
  const par::Executor ex({2, par::Backend::tbb});
  MaddpgLearner learner = make_learner(c, isa);
  EXPECT_EQ(kernel_isa(learner), resolve_kernel_isa(isa));
  std::vector<testing::OwnedMinibatch> batches;
  for (std::uint32_t k = 0; k < 4; ++k) batches.push_back(testing::random_minibatch(c, k));
  Trained t;
  for (int u = 0; u < 20; ++u) {
    const UpdateMetrics m = update(learner, ex, batches[static_cast<std::size_t>(u % 4)].view());
    t.critic_loss = m.critic_loss;
    t.actor_loss = m.actor_loss;
    t.approx_loss = m.approx_loss;
    t.distance = m.approx_distance;
  }
  t.weights = testing::all_weights(learner);
  const std::vector<float> obs = observations(c);
  const auto actions = static_cast<std::size_t>(c.num_agents * c.act_dim * kFormations);
  t.explore_actions.assign(actions, 0.0F);
  t.actions.assign(actions, 0.0F);
  act(learner, ex, obs.data(), kFormations, 4321, true, t.explore_actions.data());
  act(learner, ex, obs.data(), kFormations, 4321, false, t.actions.data());
  const ActorExport exported = export_actors(learner);
  for (int i = 0; i < c.num_agents; ++i) {
    const auto si = static_cast<std::size_t>(i);
    MlpInference net(exported.shapes[si], exported.params[si], kFormations, isa);
    const Eigen::Map<const Eigen::MatrixXf> o(obs.data() + i * c.obs_dim * kFormations, kFormations,
                                              c.obs_dim);
    const Eigen::MatrixXf y = net.forward(o);
    for (int col = 0; col < c.act_dim; ++col) {
      for (int k = 0; k < kFormations; ++k) t.inference.push_back(c.action_scale * y(k, col));
    }
  }
  return t;
}

class KernelIsaPaths : public ::testing::TestWithParam<testing::Mode> {};

void expect_same(const Trained& want, const Trained& got) {
  EXPECT_TRUE(testing::same_bits(want.weights, got.weights)) << "weights, targets, Adam moments";
  EXPECT_TRUE(testing::same_bits(want.explore_actions, got.explore_actions)) << "act(explore)";
  EXPECT_TRUE(testing::same_bits(want.actions, got.actions)) << "act()";
  EXPECT_TRUE(testing::same_bits(want.inference, got.inference)) << "MlpInference";
  EXPECT_EQ(want.critic_loss, got.critic_loss);
  EXPECT_EQ(want.actor_loss, got.actor_loss);
  EXPECT_EQ(want.approx_loss, got.approx_loss);
  EXPECT_EQ(want.distance, got.distance);
}

void expect_path_matches_baseline(KernelIsa isa, const testing::Mode& mode) {
  if (!kernel_isa_available(isa)) {
    GTEST_SKIP() << to_string(isa) << " is not available on this CPU or build (best here: "
                 << to_string(best_kernel_isa()) << ")";
  }
  const MaddpgConfig c = isa_config(mode.first, mode.second);
  const Trained want = train(c, KernelIsa::baseline);
  // The robots' inference is the act() path without noise.
  EXPECT_TRUE(testing::same_bits(want.actions, want.inference));
  expect_same(want, train(c, isa));
}

TEST_P(KernelIsaPaths, Avx2HasTheBaselineBits) {
  expect_path_matches_baseline(KernelIsa::avx2, GetParam());
}

TEST_P(KernelIsaPaths, Avx512HasTheBaselineBits) {
  expect_path_matches_baseline(KernelIsa::avx512, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Modes, KernelIsaPaths, testing::all_modes(), testing::mode_name);

TEST(KernelIsaPaths, AnUnavailablePathIsRefusedAtConstruction) {
  for (KernelIsa isa : {KernelIsa::avx2, KernelIsa::avx512}) {
    if (kernel_isa_available(isa)) continue;
    EXPECT_THROW(make_learner(isa_config(Algo::maddpg, PolicyKnowledge::known), isa),
                 std::invalid_argument);
    return;
  }
  GTEST_SKIP() << "every compiled path is available on this CPU: nothing to refuse";
}

}  // namespace
}  // namespace formation::maddpg
