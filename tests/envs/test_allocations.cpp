// Zero heap allocations per step: this binary links the shared counting allocator
// (tests/support) and counts what FormationBatch::step and analytic_actions allocate once
// warmed up (thread pools started), for both backends.
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <vector>

#include "formation/envs/analytic_controller.h"
#include "formation/envs/formation_batch.h"
#include "support/alloc_counter.h"

namespace formation::envs {
namespace {

TEST(Allocations, CounterWorks) {
  const std::int64_t before = test::allocation_count();
  auto* v = new std::vector<int>(10);
  test::keep_allocation(v);
  delete v;
  EXPECT_GE(test::allocation_count() - before, 2);
}

TEST(Allocations, NoneInStepOrController) {
  for (par::Backend backend : {par::Backend::openmp, par::Backend::tbb}) {
    for (int threads : {1, 2}) {
      FormationParams params;
      params.horizon = 10;  // several resets inside the counted window
      FormationBatch batch(params, 1000, 1, rng::Stream::initial_state, 64);
      const par::Executor executor({threads, backend});
      std::vector<float> actions(static_cast<std::size_t>(batch.action_size()));
      AnalyticControllerParams controller;
      controller.avoidance = true;
      for (int t = 0; t < 3; ++t) {  // warm-up: thread pools, lazy runtime state
        analytic_actions(executor, batch, controller, actions);
        batch.step(executor, actions);
      }
      const std::int64_t before = test::allocation_count();
      for (int t = 0; t < 40; ++t) {
        analytic_actions(executor, batch, controller, actions);
        actions[5] = std::numeric_limits<float>::quiet_NaN();
        batch.step(executor, actions);
      }
      const std::int64_t after = test::allocation_count();
      EXPECT_EQ(after - before, 0) << par::to_string(backend) << " x" << threads;
      EXPECT_EQ(batch.state().episode_index[0], 4U);  // 43 steps, T = 10: four resets happened
      EXPECT_EQ(batch.nonfinite_actions(), 40U);
    }
  }
}

}  // namespace
}  // namespace formation::envs
