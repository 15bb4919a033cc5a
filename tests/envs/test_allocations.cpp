// Zero heap allocations in the analytic controller: this binary links the shared counting
// allocator (tests/support) and counts what analytic_actions allocates once warmed up (thread
// pools started), for both backends. The env step's own count is in the shared env test set
// (env_conformance.h).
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

TEST(Allocations, NoneInTheAnalyticController) {
  for (par::Backend backend : {par::Backend::openmp, par::Backend::tbb}) {
    for (int threads : {1, 2}) {
      FormationParams params;
      params.horizon = 10;  // several resets between the counted calls
      FormationBatch batch(params, 1000, 1, rng::Stream::initial_state, 64);
      const par::Executor executor({threads, backend});
      std::vector<float> actions(static_cast<std::size_t>(batch.action_size()));
      AnalyticControllerParams controller;
      controller.avoidance = true;
      for (int t = 0; t < 3; ++t) {  // warm-up: thread pools, lazy runtime state
        analytic_actions(executor, batch, controller, actions);
        batch.step(executor, actions);
      }
      std::int64_t in_controller = 0;
      for (int t = 0; t < 40; ++t) {
        const std::int64_t before = test::allocation_count();
        analytic_actions(executor, batch, controller, actions);
        in_controller += test::allocation_count() - before;
        actions[5] = std::numeric_limits<float>::quiet_NaN();
        batch.step(executor, actions);
      }
      EXPECT_EQ(in_controller, 0) << par::to_string(backend) << " x" << threads;
      EXPECT_EQ(batch.state().episode_index[0], 4U);  // 43 steps, T = 10: four resets happened
      EXPECT_EQ(batch.nonfinite_actions(), 40U);
    }
  }
}

}  // namespace
}  // namespace formation::envs
