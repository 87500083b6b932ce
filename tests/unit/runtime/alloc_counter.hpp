#pragma once
/// @file alloc_counter.hpp
/// Counting allocator for "no heap allocation on the hot path" tests (the idea of
/// tests/integration/test_odometry_alloc.cpp as a reusable header).
///
/// Including this header REPLACES the global operator new/delete (every form) and, with glibc,
/// malloc/calloc/realloc/free of the whole executable: include it in exactly one .cpp of a test
/// executable. While counting is on (an AllocCountScope is alive) every call on every thread is
/// counted: allocations (new, malloc, calloc, realloc) and releases of a non-null pointer
/// (delete, free), since a free on the hot path takes the allocator's locks too. Under a
/// sanitizer (which brings its own allocator) nothing is replaced and kAllocCountingEnabled is
/// false: tests should GTEST_SKIP.

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define LIOD_ALLOC_COUNTER 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define LIOD_ALLOC_COUNTER 0
#endif
#endif
#ifndef LIOD_ALLOC_COUNTER
#if defined(__GLIBC__)
#define LIOD_ALLOC_COUNTER 1
#else
#define LIOD_ALLOC_COUNTER 0
#endif
#endif

namespace liod::test_support {

inline constexpr bool kAllocCountingEnabled = LIOD_ALLOC_COUNTER != 0;

/// Counts since the process started (only while counting was on).
struct AllocCounts {
  std::size_t allocations = 0;  ///< operator new (all forms), malloc, calloc, realloc
  std::size_t releases = 0;     ///< operator delete / free of a non-null pointer
};

/// Which allocation function was called.
enum class AllocKind : unsigned char { kNew, kMalloc };
/// Called on the allocating thread for every counted allocation (while counting is on), e.g. to
/// attribute allocations to threads. Must not allocate.
using AllocObserver = void (*)(AllocKind);

namespace alloc_detail {
inline std::atomic<int> g_counting{0};
inline std::atomic<std::size_t> g_allocations{0};
inline std::atomic<std::size_t> g_releases{0};
inline std::atomic<AllocObserver> g_observer{nullptr};

inline void note_allocation(AllocKind kind) {
  if (g_counting.load(std::memory_order_relaxed) > 0) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
    if (const AllocObserver f = g_observer.load(std::memory_order_relaxed)) f(kind);
  }
}
inline void note_release(const void* p) {
  if (p != nullptr && g_counting.load(std::memory_order_relaxed) > 0) {
    g_releases.fetch_add(1, std::memory_order_relaxed);
  }
}
}  // namespace alloc_detail

/// Installs (or, with nullptr, removes) the observer of counted allocations.
inline void set_alloc_observer(AllocObserver observer) {
  alloc_detail::g_observer.store(observer, std::memory_order_seq_cst);
}

inline AllocCounts alloc_counts() {
  return {alloc_detail::g_allocations.load(), alloc_detail::g_releases.load()};
}

/// Counts every thread's allocations from construction to stop() (or destruction). Scopes
/// must not overlap in time if their figures are to be separate.
class AllocCountScope {
 public:
  AllocCountScope() : start_(alloc_counts()) {
    alloc_detail::g_counting.fetch_add(1, std::memory_order_seq_cst);
  }
  ~AllocCountScope() { stop(); }
  AllocCountScope(const AllocCountScope&) = delete;
  AllocCountScope& operator=(const AllocCountScope&) = delete;

  /// Ends counting; returns the counts made inside the scope (every thread).
  AllocCounts stop() {
    if (running_) {
      alloc_detail::g_counting.fetch_sub(1, std::memory_order_seq_cst);
      const AllocCounts now = alloc_counts();
      result_ = {now.allocations - start_.allocations, now.releases - start_.releases};
      running_ = false;
    }
    return result_;
  }

 private:
  AllocCounts start_;
  AllocCounts result_;
  bool running_ = true;
};

}  // namespace liod::test_support

#if LIOD_ALLOC_COUNTER
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* p);

// glibc's documented way to replace malloc: define malloc, free, calloc and realloc.
void* malloc(std::size_t size) {
  liod::test_support::alloc_detail::note_allocation(liod::test_support::AllocKind::kMalloc);
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  liod::test_support::alloc_detail::note_allocation(liod::test_support::AllocKind::kMalloc);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  liod::test_support::alloc_detail::note_allocation(liod::test_support::AllocKind::kMalloc);
  return __libc_realloc(p, size);
}
void free(void* p) {
  liod::test_support::alloc_detail::note_release(p);
  __libc_free(p);
}
}

namespace liod::test_support::alloc_detail {
inline void* counted_new(std::size_t size) {
  note_allocation(AllocKind::kNew);
  void* p = __libc_malloc(size == 0 ? 1 : size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
inline void* counted_new_aligned(std::size_t size, std::align_val_t al) {
  note_allocation(AllocKind::kNew);
  void* p = __libc_memalign(static_cast<std::size_t>(al), size == 0 ? 1 : size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
inline void counted_delete(void* p) noexcept {
  note_release(p);
  __libc_free(p);
}
}  // namespace liod::test_support::alloc_detail

void* operator new(std::size_t size) {
  return liod::test_support::alloc_detail::counted_new(size);
}
void* operator new[](std::size_t size) {
  return liod::test_support::alloc_detail::counted_new(size);
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return liod::test_support::alloc_detail::counted_new(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return liod::test_support::alloc_detail::counted_new(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t size, std::align_val_t al) {
  return liod::test_support::alloc_detail::counted_new_aligned(size, al);
}
void* operator new[](std::size_t size, std::align_val_t al) {
  return liod::test_support::alloc_detail::counted_new_aligned(size, al);
}
void* operator new(std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  try {
    return liod::test_support::alloc_detail::counted_new_aligned(size, al);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  try {
    return liod::test_support::alloc_detail::counted_new_aligned(size, al);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept {
  liod::test_support::alloc_detail::counted_delete(p);
}
void operator delete[](void* p) noexcept {
  liod::test_support::alloc_detail::counted_delete(p);
}
void operator delete(void* p, std::size_t) noexcept {
  liod::test_support::alloc_detail::counted_delete(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  liod::test_support::alloc_detail::counted_delete(p);
}
void operator delete(void* p, const std::nothrow_t&) noexcept {
  liod::test_support::alloc_detail::counted_delete(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
  liod::test_support::alloc_detail::counted_delete(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  liod::test_support::alloc_detail::counted_delete(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  liod::test_support::alloc_detail::counted_delete(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  liod::test_support::alloc_detail::counted_delete(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  liod::test_support::alloc_detail::counted_delete(p);
}
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  liod::test_support::alloc_detail::counted_delete(p);
}
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  liod::test_support::alloc_detail::counted_delete(p);
}
#endif
