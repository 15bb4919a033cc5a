// Counts the heap allocations of the whole process (every thread) for the tests that check a hot
// path allocates nothing. Link the target formation_test_support into the test binary: in normal
// builds alloc_counter.cpp interposes malloc/calloc/realloc/memalign/aligned_alloc/posix_memalign,
// so operator new in every form, Eigen's aligned_malloc and the threading runtimes are all seen.
// Under ASan/TSan the sanitizer owns malloc, so every form of operator new is counted instead
// (Eigen's aligned_malloc and C-level mallocs are then not seen).
#pragma once

#include <cstddef>
#include <cstdint>

namespace formation::test {

// Allocations made by the whole process since it started; take differences around a hot loop.
std::int64_t allocation_count();

// Makes `p` escape into another translation unit, so the compiler cannot elide a new/delete pair
// a test makes on purpose to check the counter (GCC removes such pairs at -O2 otherwise).
void keep_allocation(const void* p);

struct AllocStats {
  std::int64_t calls = 0;
  std::int64_t bytes = 0;
  std::int64_t largest = 0;  // largest single request
};

// Counts allocations (calls, bytes, largest request) from construction to stats(); scopes do
// not nest.
class AllocCounter {
 public:
  AllocCounter();
  ~AllocCounter();
  AllocCounter(const AllocCounter&) = delete;
  AllocCounter& operator=(const AllocCounter&) = delete;
  AllocStats stats() const;
};

}  // namespace formation::test
