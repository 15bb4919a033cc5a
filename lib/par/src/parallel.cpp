#include "formation/par/parallel.h"

#include <omp.h>

#include <algorithm>

namespace formation::par {

std::string_view to_string(Backend backend) { return backend == Backend::openmp ? "omp" : "tbb"; }

Backend backend_from_string(std::string_view name) {
  if (name == "omp" || name == "openmp") return Backend::openmp;
  if (name == "tbb") return Backend::tbb;
  throw std::invalid_argument("backend: '" + std::string(name) + "' is not one of omp, tbb");
}

Executor::Executor(ExecutorConfig config) : config_(config) {
  if (config_.threads < 1 || config_.threads > 256) {
    throw std::invalid_argument("threads: " + std::to_string(config_.threads) +
                                " is outside the valid range 1..256");
  }
  // The arena exists for both backends so that switching backends never changes allocation.
  arena_ = std::make_unique<oneapi::tbb::task_arena>(config_.threads);
}

int Executor::worker_index() const {
  if (config_.threads == 1) return 0;
  // Bodies of a parallel loop run in this executor's OpenMP team or TBB arena, whose indices are
  // 0 .. threads-1. Anything else is the caller running a loop serially (one block), possibly
  // itself a thread of another team or arena: then no other body runs, and 0 is free.
  const int index = config_.backend == Backend::openmp
                        ? omp_get_thread_num()
                        : oneapi::tbb::this_task_arena::current_thread_index();
  return index < 0 || index >= config_.threads ? 0 : index;
}

namespace {
template <class T>
void tree_reduce_range_impl(T* partials, std::int64_t stride, std::int64_t len, std::int64_t begin,
                            std::int64_t end) {
  if (end - begin <= 1) return;
  const std::int64_t mid = begin + (end - begin) / 2;
  tree_reduce_range_impl(partials, stride, len, begin, mid);
  tree_reduce_range_impl(partials, stride, len, mid, end);
  T* left = partials + begin * stride;
  const T* right = partials + mid * stride;
  for (std::int64_t i = 0; i < len; ++i) left[i] += right[i];
}
}  // namespace

void tree_reduce_range(float* partials, std::int64_t stride, std::int64_t len, std::int64_t begin,
                       std::int64_t end) {
  tree_reduce_range_impl(partials, stride, len, begin, end);
}

void tree_reduce_range(double* partials, std::int64_t stride, std::int64_t len, std::int64_t begin,
                       std::int64_t end) {
  tree_reduce_range_impl(partials, stride, len, begin, end);
}

void tree_reduce_rows(const Executor& executor, float* partials, std::int64_t num_blocks,
                      std::int64_t stride, std::int64_t len) {
  // Columns in fixed chunks of 1024 floats (4 KiB): independent of the thread count.
  constexpr std::int64_t chunk = 1024;
  const std::int64_t num_chunks = num_blocks_for(len, chunk);
  executor.for_each_block(num_chunks, [&](std::int64_t c) {
    const std::int64_t first = c * chunk;
    const std::int64_t count = std::min(chunk, len - first);
    tree_reduce_range(partials + first, stride, count, 0, num_blocks);
  });
}

std::vector<TreeNode> tree_nodes_of_range(std::int64_t num_blocks, std::int64_t range_begin,
                                          std::int64_t range_end) {
  std::vector<TreeNode> out;
  if (range_begin >= range_end) return out;
  struct Rec {
    std::int64_t lo, hi;
    std::vector<TreeNode>& out;
    void visit(std::int64_t begin, std::int64_t end) {
      if (end <= lo || begin >= hi) return;
      if (begin >= lo && end <= hi) {
        out.push_back({begin, end});
        return;
      }
      const std::int64_t mid = begin + (end - begin) / 2;
      visit(begin, mid);
      visit(mid, end);
    }
  };
  Rec{range_begin, range_end, out}.visit(0, num_blocks);
  return out;
}

}  // namespace formation::par
