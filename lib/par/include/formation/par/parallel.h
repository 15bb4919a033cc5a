// Deterministic parallelism over fixed-size blocks.
//
// Work is cut into blocks whose size comes from the configuration, never from the thread count.
// A block is computed sequentially and writes only its own slots. Sums over blocks use one fixed
// tree: the recursive bisection of [0, num_blocks) at begin + (end - begin) / 2, which is the
// split oneTBB's blocked_range makes, so parallel_deterministic_reduce with simple_partitioner
// and grain size 1 realizes the same tree. Per-block partials stay addressable, so MPI ranks that
// own contiguous block ranges can finish the same tree (see tree_nodes_of_range).
//
// One `threads` setting drives both runtimes: OpenMP through a num_threads clause on every
// region, TBB through an explicit task_arena (global_control does not resize the implicit arena).
#pragma once

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_reduce.h>
#include <oneapi/tbb/partitioner.h>
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace formation::par {

enum class Backend { openmp, tbb };

std::string_view to_string(Backend backend);
// Throws std::invalid_argument naming the valid values.
Backend backend_from_string(std::string_view name);

struct ExecutorConfig {
  int threads = 1;  // 1..256
  Backend backend = Backend::openmp;
};

// Owns the TBB arena. Cheap to pass by const reference; not copyable.
class Executor {
 public:
  explicit Executor(ExecutorConfig config = {});
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  int threads() const { return config_.threads; }
  Backend backend() const { return config_.backend; }
  const ExecutorConfig& config() const { return config_; }

  // Calls body(block) once for every block in [0, num_blocks), in any order, in parallel.
  template <class Body>
  void for_each_block(std::int64_t num_blocks, const Body& body) const;

  // Calls body(task) once for every task in [0, num_tasks), handed out in increasing order: a
  // free thread takes the lowest task not yet taken and runs it to its end. So a task may wait
  // (spin) for something only lower tasks produce without risking a deadlock: each of those was
  // taken before it, by a thread that is running it or has finished it. Unlike for_each_block's
  // static split, a thread slowed down by other jobs on the machine takes fewer tasks, and tasks
  // of different phases can share one parallel region. worker_index() works in body as well.
  template <class Body>
  void for_each_task_in_order(std::int64_t num_tasks, const Body& body) const;

  // The index in [0, threads()) of the thread running the current for_each_block body (0 when
  // called outside one). Bodies running at the same time get different indices, so a body may
  // use per-worker scratch memory indexed by it; its results must not depend on which it gets.
  int worker_index() const;

  // Fixed-tree sum of leaf(block) over [0, num_blocks) for a scalar type T (double, float,
  // int64). The tree is the same for every thread count and both backends.
  template <class T, class Leaf>
  T reduce_blocks(std::int64_t num_blocks, const Leaf& leaf) const;

 private:
  ExecutorConfig config_;
  std::unique_ptr<oneapi::tbb::task_arena> arena_;
};

// ---- fixed-tree reductions over addressable partials ------------------------------------------

// The sum over blocks [begin, end) in the fixed tree, computed in place: afterwards
// partials[begin*stride .. begin*stride+len) holds the node's value; other slots are clobbered.
// Serial; used per element range.
void tree_reduce_range(float* partials, std::int64_t stride, std::int64_t len, std::int64_t begin,
                       std::int64_t end);
void tree_reduce_range(double* partials, std::int64_t stride, std::int64_t len, std::int64_t begin,
                       std::int64_t end);

// Sums num_blocks rows of length len (row b starts at partials + b*stride) into row 0 with the
// fixed tree. Columns are split across threads in fixed chunks; each element's order of
// additions is the tree's, so the result has the same bits for any thread count.
void tree_reduce_rows(const Executor& executor, float* partials, std::int64_t num_blocks,
                      std::int64_t stride, std::int64_t len);

// A node of the fixed tree: the sum over blocks [begin, end).
struct TreeNode {
  std::int64_t begin;
  std::int64_t end;
};
// The maximal tree nodes that lie entirely inside [range_begin, range_end) of a tree over
// [0, num_blocks), left to right. A rank owning that range computes these; the root is then
// finished from every rank's nodes (tree_finish) with the same bits as one process.
std::vector<TreeNode> tree_nodes_of_range(std::int64_t num_blocks, std::int64_t range_begin,
                                          std::int64_t range_end);
// Given the values of a cover of [0, num_blocks) by tree nodes (as produced for consecutive
// ranges by tree_nodes_of_range), sums them in the tree's order. value(i) returns node i's value.
template <class T, class NodeValue>
T tree_finish(std::int64_t num_blocks, const std::vector<TreeNode>& nodes, const NodeValue& value);

// Number of blocks of `block_size` items covering `items` items.
inline std::int64_t num_blocks_for(std::int64_t items, std::int64_t block_size) {
  return (items + block_size - 1) / block_size;
}

// ---- implementation ----------------------------------------------------------------------------

template <class Body>
void Executor::for_each_block(std::int64_t num_blocks, const Body& body) const {
  if (num_blocks <= 0) return;
  if (config_.threads == 1 || num_blocks == 1) {
    for (std::int64_t b = 0; b < num_blocks; ++b) body(b);
    return;
  }
  if (config_.backend == Backend::openmp) {
#pragma omp parallel for schedule(static) num_threads(config_.threads)
    for (std::int64_t b = 0; b < num_blocks; ++b) body(b);
  } else {
    arena_->execute([&] {
      oneapi::tbb::parallel_for(
          oneapi::tbb::blocked_range<std::int64_t>(0, num_blocks, 1),
          [&](const oneapi::tbb::blocked_range<std::int64_t>& r) {
            for (std::int64_t b = r.begin(); b != r.end(); ++b) body(b);
          },
          // Blocks are independent, so the partitioner moves no bit. auto_partitioner hands each
          // thread a few contiguous runs of blocks and splits further only when a thread steals:
          // fewer tasks than simple_partitioner's one per block, and unlike static_partitioner
          // it keeps work stealing for a thread slowed by another process (docs/envs.md,
          // "Parallel blocks").
          oneapi::tbb::auto_partitioner());
    });
  }
}

template <class Body>
void Executor::for_each_task_in_order(std::int64_t num_tasks, const Body& body) const {
  if (num_tasks <= 0) return;
  if (config_.threads == 1 || num_tasks == 1) {
    for (std::int64_t t = 0; t < num_tasks; ++t) body(t);
    return;
  }
  // One taker per thread. fetch_add on one atomic hands out 0, 1, 2, ... in its modification
  // order, which is all the ordering needed: what a task publishes for later ones is the task's
  // own business (acquire/release on its own flags).
  std::atomic<std::int64_t> next{0};
  for_each_block(std::min<std::int64_t>(config_.threads, num_tasks), [&](std::int64_t) {
    for (std::int64_t t = next.fetch_add(1, std::memory_order_relaxed); t < num_tasks;
         t = next.fetch_add(1, std::memory_order_relaxed)) {
      body(t);
    }
  });
}

namespace detail {
template <class T, class Leaf>
T bisection_sum(std::int64_t begin, std::int64_t end, const Leaf& leaf) {
  if (end - begin == 1) return leaf(begin);
  const std::int64_t mid = begin + (end - begin) / 2;
  const T left = bisection_sum<T>(begin, mid, leaf);
  const T right = bisection_sum<T>(mid, end, leaf);
  return left + right;
}

template <class T, class Leaf>
struct DeterministicSumBody {
  const Leaf* leaf;
  T value{};
  bool empty = true;
  DeterministicSumBody(const Leaf* l) : leaf(l) {}
  DeterministicSumBody(DeterministicSumBody& other, oneapi::tbb::split) : leaf(other.leaf) {}
  void operator()(const oneapi::tbb::blocked_range<std::int64_t>& r) {
    for (std::int64_t b = r.begin(); b != r.end(); ++b) {
      const T x = (*leaf)(b);
      value = empty ? x : value + x;
      empty = false;
    }
  }
  void join(DeterministicSumBody& rhs) {
    value = empty ? rhs.value : value + rhs.value;
    empty = empty && rhs.empty;
  }
};
}  // namespace detail

template <class T, class Leaf>
T Executor::reduce_blocks(std::int64_t num_blocks, const Leaf& leaf) const {
  if (num_blocks <= 0) return T{};
  if (config_.backend == Backend::tbb && config_.threads > 1) {
    detail::DeterministicSumBody<T, Leaf> body(&leaf);
    arena_->execute([&] {
      oneapi::tbb::parallel_deterministic_reduce(
          oneapi::tbb::blocked_range<std::int64_t>(0, num_blocks, 1), body,
          oneapi::tbb::simple_partitioner());
    });
    return body.value;
  }
  if (config_.threads > 1) {
    // Leaves in parallel into a small buffer, then the tree serially.
    std::vector<T> leaves(static_cast<std::size_t>(num_blocks));
    for_each_block(num_blocks,
                   [&](std::int64_t b) { leaves[static_cast<std::size_t>(b)] = leaf(b); });
    return detail::bisection_sum<T>(
        0, num_blocks, [&](std::int64_t b) { return leaves[static_cast<std::size_t>(b)]; });
  }
  return detail::bisection_sum<T>(0, num_blocks, leaf);
}

template <class T, class NodeValue>
T tree_finish(std::int64_t num_blocks, const std::vector<TreeNode>& nodes, const NodeValue& value) {
  // Walk the tree; a node present in the cover is a leaf of this walk.
  struct Walker {
    const std::vector<TreeNode>& nodes;
    const NodeValue& value;
    std::size_t next = 0;
    T walk(std::int64_t begin, std::int64_t end) {
      if (next < nodes.size() && nodes[next].begin == begin && nodes[next].end == end) {
        return value(next++);
      }
      if (end - begin <= 1) throw std::logic_error("tree_finish: nodes do not cover the tree");
      const std::int64_t mid = begin + (end - begin) / 2;
      const T left = walk(begin, mid);
      const T right = walk(mid, end);
      return left + right;
    }
  };
  Walker walker{nodes, value};
  const T root = walker.walk(0, num_blocks);
  if (walker.next != nodes.size()) throw std::logic_error("tree_finish: extra nodes");
  return root;
}

}  // namespace formation::par
