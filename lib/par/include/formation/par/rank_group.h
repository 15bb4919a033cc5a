// The processes that share the work of one training run (MPI ranks, or threads in the tests).
// lib/ never calls MPI: the trainer implements this interface with MPI, and maddpg::update
// spreads the minibatch's gradient blocks over the group through it.
//
// Why the bits do not depend on the group's size: every rank computes the per-block results of
// its own contiguous block range, exactly as one process computes them, then every rank receives
// every other rank's block results verbatim (bytes, no arithmetic on the way), and each rank
// sums all blocks in the one fixed tree of par::tree_reduce_range, as one process does.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace formation::par {

class RankGroup {
 public:
  virtual ~RankGroup() = default;
  virtual int rank() const = 0;  // 0 .. size() - 1
  virtual int size() const = 0;  // >= 1
  // Collective: every rank passes its own bytes (`mine`, counts[rank()] of them) and receives
  // every rank's bytes concatenated in rank order in `all` (the sum of counts, identical on every
  // rank).
  virtual void allgather(std::span<const std::byte> mine, std::span<std::byte> all,
                         std::span<const std::int64_t> counts) const = 0;
  // Collective: true on every rank when any rank passes true.
  virtual bool any(bool mine) const = 0;
};

// Rank r's share of num_blocks blocks: contiguous, in rank order, sizes differing by at most one
// (the first num_blocks % size ranks take one more). Empty when size > num_blocks for the last
// ranks.
struct BlockRange {
  std::int64_t begin = 0;
  std::int64_t end = 0;
  std::int64_t size() const { return end - begin; }
};
inline BlockRange block_range_of_rank(std::int64_t num_blocks, int rank, int size) {
  const std::int64_t base = num_blocks / size;
  const std::int64_t extra = num_blocks % size;
  const auto r = static_cast<std::int64_t>(rank);
  const std::int64_t begin = r * base + (r < extra ? r : extra);
  return {begin, begin + base + (r < extra ? 1 : 0)};
}

}  // namespace formation::par
