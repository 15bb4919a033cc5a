// Counts heap allocations of the whole process (every thread) while enabled. The test binary
// interposes malloc/calloc/realloc/memalign (alloc_counter.cpp), so operator new, Eigen's
// aligned_malloc and the threading runtimes are all seen.
#pragma once

#include <cstddef>
#include <cstdint>

namespace formation::test {

struct AllocStats {
  std::int64_t calls = 0;
  std::int64_t bytes = 0;
  std::int64_t largest = 0;  // largest single request
};

// Counts allocations from construction to stats(); scopes do not nest.
class AllocCounter {
 public:
  AllocCounter();
  ~AllocCounter();
  AllocCounter(const AllocCounter&) = delete;
  AllocCounter& operator=(const AllocCounter&) = delete;
  AllocStats stats() const;
};

}  // namespace formation::test
