// update() and act() do no heap allocation: global operator new is replaced by a counting one.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "formation/lib/maddpg/maddpg.h"
#include "maddpg_test_util.h"

namespace {
std::atomic<long> g_allocations{0};
}

// The replaced operators pair malloc with free on purpose; GCC's heuristic cannot see that.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, std::align_val_t align) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const auto a = static_cast<std::size_t>(align);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t align) { return operator new(size, align); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace formation::maddpg {
namespace {

class ZeroAllocation : public ::testing::TestWithParam<std::pair<Algo, PolicyKnowledge>> {};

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
      const long start = g_allocations.load();
      for (int k = 0; k < 3; ++k) {
        update(learner, ex, mb.view());
        act(learner, ex, obs.data(), 300, k, true, actions.data());
      }
      EXPECT_EQ(g_allocations.load() - start, 0)
          << "threads " << threads << " backend " << par::to_string(backend);
    }
  }
}

TEST(ZeroAllocationCounter, CountsAllocations) {
  const long start = g_allocations.load();
  auto* p = new std::vector<int>(10);
  delete p;
  EXPECT_GE(g_allocations.load() - start, 2);
}

INSTANTIATE_TEST_SUITE_P(Modes, ZeroAllocation,
                         ::testing::Values(std::pair{Algo::maddpg, PolicyKnowledge::known},
                                           std::pair{Algo::maddpg, PolicyKnowledge::inferred},
                                           std::pair{Algo::ddpg, PolicyKnowledge::known}),
                         [](const auto& param_info) {
                           return std::string(to_string(param_info.param.first)) + "_" +
                                  std::string(to_string(param_info.param.second));
                         });

}  // namespace
}  // namespace formation::maddpg
