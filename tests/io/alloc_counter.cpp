#include "alloc_counter.h"

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define FORMATION_COUNT_OPERATOR_NEW_ONLY 1
#include <new>
#endif

#ifndef FORMATION_COUNT_OPERATOR_NEW_ONLY
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* p);
}

#endif

namespace {
std::atomic<bool> g_enabled{false};
std::atomic<std::int64_t> g_calls{0};
std::atomic<std::int64_t> g_bytes{0};
std::atomic<std::int64_t> g_largest{0};

void record(std::size_t size) {
  if (!g_enabled.load(std::memory_order_relaxed)) return;
  g_calls.fetch_add(1, std::memory_order_relaxed);
  const auto s = static_cast<std::int64_t>(size);
  g_bytes.fetch_add(s, std::memory_order_relaxed);
  std::int64_t prev = g_largest.load(std::memory_order_relaxed);
  while (s > prev && !g_largest.compare_exchange_weak(prev, s, std::memory_order_relaxed)) {
  }
}
}  // namespace

#ifndef FORMATION_COUNT_OPERATOR_NEW_ONLY
// Interposes the C allocator: every heap allocation of the process is seen.
extern "C" {
void* malloc(std::size_t size) {
  record(size);
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  record(n * size);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  record(size);
  return __libc_realloc(p, size);
}
void free(void* p) { __libc_free(p); }
void* memalign(std::size_t alignment, std::size_t size) {
  record(size);
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  record(size);
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  record(size);
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}

#else
// Sanitizers own malloc; count operator new instead (Eigen's aligned_malloc is then not seen).
void* operator new(std::size_t size) {
  record(size);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, std::align_val_t al) {
  record(size);
  void* p = nullptr;
  if (posix_memalign(&p, static_cast<std::size_t>(al), size == 0 ? 1 : size) != 0) {
    throw std::bad_alloc();
  }
  return p;
}
void* operator new[](std::size_t size, std::align_val_t al) { return operator new(size, al); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
#endif

namespace formation::test {

AllocCounter::AllocCounter() {
  g_calls = 0;
  g_bytes = 0;
  g_largest = 0;
  g_enabled = true;
}
AllocCounter::~AllocCounter() { g_enabled = false; }
AllocStats AllocCounter::stats() const {
  return {g_calls.load(), g_bytes.load(), g_largest.load()};
}

}  // namespace formation::test
