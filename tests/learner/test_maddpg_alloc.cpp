// update() and act() do no heap allocation: the binary links the shared counting allocator
// (tests/support).
#include <gtest/gtest.h>

#include <cstdint>

#include "formation/lib/maddpg/maddpg.h"
#include "maddpg_test_util.h"
#include "support/alloc_counter.h"

namespace formation::maddpg {
namespace {

class ZeroAllocation : public ::testing::TestWithParam<testing::Mode> {};

TEST_P(ZeroAllocation, UpdateAndActAllocateNothing) {
  MaddpgConfig c;
  c.num_agents = 4;
  c.obs_dim = 12;
  c.batch_size = 512;
  c.block_size = 128;
  c.max_act_batch = 300;
  c.algo = GetParam().first;
  c.policy_knowledge = GetParam().second;
  MaddpgLearner learner = make_learner(c);
  const testing::OwnedMinibatch mb = testing::random_minibatch(c, 3);
  std::vector<float> obs(static_cast<std::size_t>(c.num_agents * c.obs_dim * 300), 0.1F);
  std::vector<float> actions(static_cast<std::size_t>(c.num_agents * c.act_dim * 300));
  for (par::Backend backend : {par::Backend::openmp, par::Backend::tbb}) {
    for (int threads : {1, 2}) {
      par::Executor ex({threads, backend});
      update(learner, ex, mb.view());  // warm-up: thread pools start here
      act(learner, ex, obs.data(), 300, 0, true, actions.data());
      const std::int64_t start = formation::test::allocation_count();
      for (int k = 0; k < 3; ++k) {
        update(learner, ex, mb.view());
        act(learner, ex, obs.data(), 300, k, true, actions.data());
      }
      EXPECT_EQ(formation::test::allocation_count() - start, 0)
          << "threads " << threads << " backend " << par::to_string(backend);
    }
  }
}

TEST(ZeroAllocationCounter, CountsAllocations) {
  const std::int64_t start = formation::test::allocation_count();
  auto* p = new std::vector<int>(10);
  formation::test::keep_allocation(p);
  delete p;
  EXPECT_GE(formation::test::allocation_count() - start, 2);
}

INSTANTIATE_TEST_SUITE_P(Modes, ZeroAllocation, testing::all_modes(), testing::mode_name);

}  // namespace
}  // namespace formation::maddpg
