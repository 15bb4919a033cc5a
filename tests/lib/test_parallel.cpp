#include "formation/par/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <thread>
#include <vector>

#include "formation/core/rng.h"

namespace formation::par {
namespace {

// Values whose float sum depends on the order of additions.
std::vector<float> awkward_values(std::int64_t n) {
  rng::Lane lane(7, rng::Stream::test, 0);
  std::vector<float> v(static_cast<std::size_t>(n));
  for (auto& x : v) x = lane.next_normal() * std::pow(10.0F, lane.next_uniform(-6.0F, 6.0F));
  return v;
}

std::uint32_t bits(float x) {
  std::uint32_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

TEST(Executor, RejectsBadThreadCounts) {
  EXPECT_THROW(Executor({0, Backend::openmp}), std::invalid_argument);
  EXPECT_THROW(Executor({257, Backend::tbb}), std::invalid_argument);
  try {
    Executor e({-1, Backend::tbb});
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "threads: -1 is outside the valid range 1..256");
  }
}

TEST(Executor, BackendNames) {
  EXPECT_EQ(backend_from_string("omp"), Backend::openmp);
  EXPECT_EQ(backend_from_string("tbb"), Backend::tbb);
  EXPECT_THROW(backend_from_string("cuda"), std::invalid_argument);
}

TEST(Executor, ForEachBlockVisitsEveryBlockOnce) {
  for (Backend backend : {Backend::openmp, Backend::tbb}) {
    for (int threads : {1, 2, 3, 8}) {
      Executor ex({threads, backend});
      std::vector<std::atomic<int>> hits(1000);
      ex.for_each_block(1000, [&](std::int64_t b) { hits[static_cast<std::size_t>(b)]++; });
      for (auto& h : hits) ASSERT_EQ(h.load(), 1);
    }
  }
}

// Bodies that run at the same time must see different worker indices, all in [0, threads):
// every body marks its index busy for a while and fails if another body holds it.
TEST(Executor, WorkerIndexIsInRangeAndNotSharedByConcurrentBodies) {
  for (Backend backend : {Backend::openmp, Backend::tbb}) {
    for (int threads : {1, 2, 3, 8}) {
      Executor ex({threads, backend});
      std::vector<std::atomic<int>> busy(static_cast<std::size_t>(threads));
      std::atomic<int> out_of_range{0};
      std::atomic<int> shared{0};
      ex.for_each_block(64, [&](std::int64_t) {
        const int w = ex.worker_index();
        if (w < 0 || w >= threads) {
          out_of_range.fetch_add(1);
          return;
        }
        if (busy[static_cast<std::size_t>(w)].fetch_add(1) != 0) shared.fetch_add(1);
        volatile double x = 0.0;
        for (int k = 0; k < 20000; ++k) x = x + 1.0;
        busy[static_cast<std::size_t>(w)].fetch_sub(1);
      });
      EXPECT_EQ(out_of_range.load(), 0) << to_string(backend) << " threads " << threads;
      EXPECT_EQ(shared.load(), 0) << to_string(backend) << " threads " << threads;
      EXPECT_EQ(ex.worker_index(), 0);
    }
  }
}

TEST(Executor, ForEachTaskInOrderVisitsEveryTaskOnceWithDistinctWorkerIndices) {
  for (Backend backend : {Backend::openmp, Backend::tbb}) {
    for (int threads : {1, 2, 3, 8}) {
      Executor ex({threads, backend});
      std::vector<std::atomic<int>> hits(1000);
      std::vector<std::atomic<int>> busy(static_cast<std::size_t>(threads));
      std::atomic<int> bad_index{0};
      ex.for_each_task_in_order(1000, [&](std::int64_t t) {
        hits[static_cast<std::size_t>(t)]++;
        const int w = ex.worker_index();
        if (w < 0 || w >= threads || busy[static_cast<std::size_t>(w)].fetch_add(1) != 0) {
          bad_index.fetch_add(1);
          return;
        }
        volatile double x = 0.0;
        for (int k = 0; k < 2000; ++k) x = x + 1.0;
        busy[static_cast<std::size_t>(w)].fetch_sub(1);
      });
      for (auto& h : hits) ASSERT_EQ(h.load(), 1);
      EXPECT_EQ(bad_index.load(), 0) << to_string(backend) << " threads " << threads;
    }
  }
}

// The contract the update relies on: a task may wait for any lower task to finish, because
// every lower task was handed out before it. Here every task t > 0 waits for task t - 1 to
// finish; a hand-out in any other order (a static split, a reversed or shuffled list) leaves
// some task waiting for one that no free thread will take, and the wait gives up after 10 s.
TEST(Executor, ForEachTaskInOrderLetsATaskWaitForTheTaskBeforeIt) {
  for (Backend backend : {Backend::openmp, Backend::tbb}) {
    for (int threads : {1, 2, 3, 8}) {
      Executor ex({threads, backend});
      constexpr std::int64_t kTasks = 1000;
      std::vector<std::atomic<int>> finished(kTasks);
      std::atomic<int> gave_up{0};
      ex.for_each_task_in_order(kTasks, [&](std::int64_t t) {
        if (t > 0) {
          const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
          while (finished[static_cast<std::size_t>(t - 1)].load(std::memory_order_acquire) == 0) {
            if (gave_up.load() != 0 || std::chrono::steady_clock::now() > deadline) {
              gave_up.store(1);
              break;
            }
            std::this_thread::yield();
          }
        }
        finished[static_cast<std::size_t>(t)].store(1, std::memory_order_release);
      });
      EXPECT_EQ(gave_up.load(), 0) << to_string(backend) << " threads " << threads;
      for (auto& f : finished) ASSERT_EQ(f.load(), 1);
    }
  }
}

TEST(Executor, ReduceBlocksHasTheSameBitsForEveryThreadCountAndBackend) {
  for (std::int64_t n : {1, 2, 3, 7, 60, 1000, 1023}) {
    const std::vector<float> v = awkward_values(n);
    const auto leaf = [&](std::int64_t b) { return v[static_cast<std::size_t>(b)]; };
    const float want = Executor({1, Backend::openmp}).reduce_blocks<float>(n, leaf);
    for (Backend backend : {Backend::openmp, Backend::tbb}) {
      for (int threads : {1, 2, 3, 8}) {
        Executor ex({threads, backend});
        for (int repeat = 0; repeat < 5; ++repeat) {
          ASSERT_EQ(bits(ex.reduce_blocks<float>(n, leaf)), bits(want))
              << "n=" << n << " threads=" << threads << " backend=" << to_string(backend);
        }
      }
    }
  }
}

TEST(Executor, ReduceBlocksIsTheBisectionTree) {
  // For 3 leaves the tree is a + (b + c): different from the serial (a + b) + c here.
  const std::vector<float> v = {1.0F, 1e8F, -1e8F};
  const float got = Executor({2, Backend::tbb}).reduce_blocks<float>(3, [&](std::int64_t b) {
    return v[static_cast<std::size_t>(b)];
  });
  EXPECT_EQ(got, 1.0F + (1e8F + -1e8F));
  EXPECT_NE(got, (1.0F + 1e8F) + -1e8F);
}

TEST(TreeReduce, RowsMatchScalarTreeForEveryThreadCount) {
  const std::int64_t blocks = 13;
  const std::int64_t len = 2500;
  const std::vector<float> base = awkward_values(blocks * len);
  std::vector<float> want(static_cast<std::size_t>(len));
  for (std::int64_t i = 0; i < len; ++i) {
    want[static_cast<std::size_t>(i)] =
        Executor({1, Backend::openmp}).reduce_blocks<float>(blocks, [&](std::int64_t b) {
          return base[static_cast<std::size_t>(b * len + i)];
        });
  }
  for (Backend backend : {Backend::openmp, Backend::tbb}) {
    for (int threads : {1, 2, 3, 8}) {
      std::vector<float> work = base;
      tree_reduce_rows(Executor({threads, backend}), work.data(), blocks, len, len);
      for (std::int64_t i = 0; i < len; ++i) {
        ASSERT_EQ(bits(work[static_cast<std::size_t>(i)]), bits(want[static_cast<std::size_t>(i)]));
      }
    }
  }
}

TEST(TreeReduce, RankCoversFinishToTheSameBitsAsOneProcess) {
  const std::int64_t blocks = 60;
  const std::vector<float> v = awkward_values(blocks);
  const auto leaf = [&](std::int64_t b) { return v[static_cast<std::size_t>(b)]; };
  const float want = Executor().reduce_blocks<float>(blocks, leaf);
  for (int ranks : {1, 2, 3, 4, 5, 8}) {
    std::vector<TreeNode> nodes;
    std::vector<float> values;
    for (int r = 0; r < ranks; ++r) {
      const std::int64_t lo = blocks * r / ranks;
      const std::int64_t hi = blocks * (r + 1) / ranks;
      for (const TreeNode& node : tree_nodes_of_range(blocks, lo, hi)) {
        nodes.push_back(node);
        values.push_back(detail::bisection_sum<float>(node.begin, node.end, leaf));
      }
    }
    const float got = tree_finish<float>(blocks, nodes, [&](std::size_t i) { return values[i]; });
    EXPECT_EQ(bits(got), bits(want)) << "ranks=" << ranks;
  }
}

}  // namespace
}  // namespace formation::par
