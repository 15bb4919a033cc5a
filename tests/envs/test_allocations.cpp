// Zero heap allocations per step: this binary replaces the global operator new/delete with
// counting versions and counts what FormationBatch::step and analytic_actions allocate once
// warmed up (thread pools started), for both backends.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "formation/envs/analytic_controller.h"
#include "formation/envs/formation_batch.h"

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t& tag) noexcept {
  return operator new(size, tag);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace formation::envs {
namespace {

TEST(Allocations, CounterWorks) {
  const long before = g_allocations.load();
  auto* v = new std::vector<int>(10);
  delete v;
  EXPECT_GE(g_allocations.load() - before, 2);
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
      const long before = g_allocations.load();
      for (int t = 0; t < 40; ++t) {
        analytic_actions(executor, batch, controller, actions);
        actions[5] = std::numeric_limits<float>::quiet_NaN();
        batch.step(executor, actions);
      }
      const long after = g_allocations.load();
      EXPECT_EQ(after - before, 0) << par::to_string(backend) << " x" << threads;
      EXPECT_EQ(batch.state().episode_index[0], 4U);  // 43 steps, T = 10: four resets happened
      EXPECT_EQ(batch.nonfinite_actions(), 40U);
    }
  }
}

}  // namespace
}  // namespace formation::envs
