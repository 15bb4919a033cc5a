// An allocator for the large arrays that one loop streams side by side (the environment's
// structure-of-arrays fields): each array starts at its own offset within a 4 KiB page.
//
// Why: glibc serves every allocation above its mmap threshold (128 KiB and up) from fresh pages,
// so every such array starts at the same page offset (16), and with B a multiple of 1024 every
// N x B row does too. A loop that reads x[k], y[k], theta[k] and writes obs[k] then touches
// addresses equal modulo 4 KiB: they compete for the same L1 sets (8 ways for ~10-40 streams),
// and a load whose address matches an older store's in the low 12 bits waits for it (4K
// aliasing). What spreading them gains on the environment step: docs/envs.md, "Arrays spread
// over the page".
//
// Where an array starts changes no value (every loop over these arrays is elementwise), so the
// spread is a pure speed choice: consecutive large allocations move by 17 cache lines, a step
// that touches every one of the 64 line offsets of a page before repeating one and leaves 16
// lines (a 256-formation chunk of a row) between neighbours.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <new>
#include <vector>

namespace formation {

namespace detail {

inline constexpr std::size_t kSpreadLine = 64;
inline constexpr std::size_t kSpreadPage = 4096;
// Arrays smaller than this share pages with others anyway; they get plain 64-byte alignment.
inline constexpr std::size_t kSpreadMinBytes = 16 * 1024;

// Line offset (0..63) of the next large array; one counter for the process.
inline std::size_t next_spread_line() {
  static std::atomic<std::uint32_t> counter{0};
  constexpr std::uint32_t kStride = 17;  // odd: cycles through all 64 line offsets
  return (counter.fetch_add(1, std::memory_order_relaxed) * kStride) % (kSpreadPage / kSpreadLine);
}

}  // namespace detail

template <class T>
struct PageSpreadAllocator {
  using value_type = T;

  PageSpreadAllocator() noexcept = default;
  template <class U>
  PageSpreadAllocator(const PageSpreadAllocator<U>& /*other*/) noexcept {}  // NOLINT: rebinding

  T* allocate(std::size_t n) {
    if (n > (std::numeric_limits<std::size_t>::max() - detail::kSpreadPage) / sizeof(T)) {
      throw std::bad_array_new_length();
    }
    const std::size_t bytes = n * sizeof(T);
    if (bytes < detail::kSpreadMinBytes) {
      return static_cast<T*>(::operator new (bytes, std::align_val_t{detail::kSpreadLine}));
    }
    // A page-aligned block with one page to spare; the array starts `line` lines into it, so
    // deallocate() finds the block by rounding down to the page.
    auto* raw = static_cast<std::byte*>(
        ::operator new (bytes + detail::kSpreadPage, std::align_val_t{detail::kSpreadPage}));
    return reinterpret_cast<T*>(raw + detail::kSpreadLine * detail::next_spread_line());
  }

  void deallocate(T* p, std::size_t n) noexcept {
    if (n * sizeof(T) < detail::kSpreadMinBytes) {
      ::operator delete (p, std::align_val_t{detail::kSpreadLine});
      return;
    }
    const std::uintptr_t at = reinterpret_cast<std::uintptr_t>(p);
    ::operator delete (reinterpret_cast<void*>(at - at % detail::kSpreadPage),
                       std::align_val_t{detail::kSpreadPage});
  }

  template <class U>
  bool operator==(const PageSpreadAllocator<U>& /*other*/) const noexcept {
    return true;
  }
};

// A std::vector whose storage comes from PageSpreadAllocator.
template <class T>
using SpreadVector = std::vector<T, PageSpreadAllocator<T>>;

}  // namespace formation
