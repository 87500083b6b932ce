#pragma once
/// @file spsc_ring.hpp
/// Bounded single-producer single-consumer ring with an optional drop-oldest push, for the
/// daemon's pipeline (device thread -> estimator thread -> publisher thread).
///
/// Design (per-slot sequence numbers, after D. Vyukov's bounded MPMC queue, 2010,
/// https://www.1024cores.net/home/lock-free-algorithms/queues/bounded-mpmc-queue):
///  - Positions are 64-bit counters that never wrap in practice; position p lives in slot
///    p & mask. Each slot carries `seq`:
///      seq == p          the slot is free for the producer's position p;
///      seq == p + 1      the slot holds the element of position p (published);
///      seq == p + N      the element of position p was taken; free for position p + N.
///  - tail_ (next position to write) is written by the producer only.
///  - head_ (next position to read) is advanced with a compare-and-swap by whoever takes the
///    oldest element: the consumer in try_pop(), or the producer when it evicts the oldest
///    element to make room (push_drop_oldest(), evict_oldest()). The CAS decides ownership:
///    exactly one side wins position h and only the winner touches the slot's value; the
///    loser re-reads head_. Because head_ only grows, there is no ABA problem.
///  - The winner moves the value out and releases the slot with seq = h + N (release store);
///    the producer writes a slot only after reading seq == p (acquire), so the consumer's move
///    out happens-before the producer's next write into the same slot, and the producer's write
///    happens-before the consumer's read (seq = p + 1 release / acquire).
///
/// Progress: try_push never loops; try_pop and evict_oldest retry only when the other side
/// took the element they were after (each retry means the other side made progress: lock-free).
/// push_drop_oldest on a full ring may find the consumer in the middle of taking the very slot it
/// needs (the consumer won the CAS but has not finished moving the value out); it then spins until
/// that one move finishes (a bounded amount of work on the other thread, yielding the CPU while it
/// waits). The consumer never waits for the producer.
///
/// Storage: capacity rounded up to a power of two, at least 2 (with one slot, "published for p"
/// and "free for p + N" would be the same sequence number), allocated once in the constructor; no
/// allocation afterwards. T must be default-constructible and nothrow move-assignable; values
/// are moved in and out (a T owning a std::vector hands its buffer over, so buffers can be
/// recycled: see RecyclingChannel). try_pop() move-assigns into `out`: pass a moved-from or
/// empty object if its old buffer should not be freed.
///
/// Thread-safety: one producer thread calls try_push / push_drop_oldest / evict_oldest, one
/// consumer thread calls try_pop; counters(), size(), has_data() and capacity() may be called
/// from any thread (snapshots). Checked by tests/unit/runtime/test_spsc_ring.cpp under TSan
/// (weakening the publishing store to relaxed makes TSan report the race there).

#include <atomic>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <thread>
#include <type_traits>
#include <utility>

namespace liod::runtime {

/// A snapshot of a ring's counters. pushed == popped + dropped + (elements in the ring).
struct RingCounters {
  std::uint64_t pushed = 0;    ///< elements accepted by try_push / push_drop_oldest
  std::uint64_t popped = 0;    ///< elements taken by the consumer
  std::uint64_t dropped = 0;   ///< elements evicted by the producer (drop-oldest)
  std::uint64_t rejected = 0;  ///< try_push calls refused because the ring was full
};

/// Cache-line size used to keep the producer's and the consumer's hot fields apart.
inline constexpr std::size_t kCacheLineBytes = 64;

template <typename T>
class SpscRing {
  static_assert(std::is_default_constructible_v<T>, "SpscRing<T>: T must be default-constructible");
  static_assert(std::is_nothrow_move_assignable_v<T>,
                "SpscRing<T>: T must be nothrow move-assignable");

 public:
  /// Ring holding at least `min_capacity` elements (rounded up to a power of two, at least 2).
  explicit SpscRing(std::size_t min_capacity)
      : capacity_(std::bit_ceil(min_capacity < 2 ? std::size_t{2} : min_capacity)),
        mask_(capacity_ - 1),
        slots_(std::make_unique<Slot[]>(capacity_)) {
    for (std::size_t i = 0; i < capacity_; ++i) {
      slots_[i].seq.store(i, std::memory_order_relaxed);
    }
  }

  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  /// Producer. Moves `value` in and returns true, or returns false (value untouched) when full.
  bool try_push(T&& value) noexcept {
    const std::uint64_t p = tail_.load(std::memory_order_relaxed);
    Slot& slot = slots_[p & mask_];
    if (slot.seq.load(std::memory_order_acquire) != p) {
      rejected_.store(rejected_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      return false;
    }
    publish(slot, p, std::move(value));
    return true;
  }

  /// Producer. Moves `value` in; when the ring is full the oldest element is evicted (moved
  /// into `evicted`, so its buffer can be reused) and counted as dropped. Returns true when an
  /// element was evicted.
  bool push_drop_oldest(T&& value, T& evicted) noexcept {
    const std::uint64_t p = tail_.load(std::memory_order_relaxed);
    Slot& slot = slots_[p & mask_];
    bool did_evict = false;
    for (int spins = 0; slot.seq.load(std::memory_order_acquire) != p;) {
      // Full: the slot still holds position p - N. If the consumer has not claimed it, claim it
      // with the same CAS the consumer uses (only position p - N: taking any other would drop
      // an element whose slot we do not need).
      std::uint64_t oldest = p - capacity_;
      if (head_.compare_exchange_strong(oldest, oldest + 1, std::memory_order_acq_rel,
                                        std::memory_order_relaxed)) {
        evicted = std::move(slot.value);
        slot.seq.store(p, std::memory_order_release);
        dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        did_evict = true;
        break;
      }
      // The consumer won position p - N and is moving it out: wait for that one move.
      if (spins < kSpinsBeforeYield) {
        ++spins;
      } else {
        std::this_thread::yield();
      }
    }
    publish(slot, p, std::move(value));
    return did_evict;
  }

  /// Producer. As push_drop_oldest(value, evicted), discarding the evicted element.
  bool push_drop_oldest(T&& value) noexcept {
    T evicted{};
    return push_drop_oldest(std::move(value), evicted);
  }

  /// Producer. Takes the oldest element into `out` (counted as dropped) if it wins it from the
  /// consumer; false when the ring is empty or the consumer took it first.
  bool evict_oldest(T& out) noexcept {
    if (!take(out)) return false;
    dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    return true;
  }

  /// Consumer. Moves the oldest element into `out` and returns true, or returns false if empty.
  bool try_pop(T& out) noexcept {
    if (!take(out)) return false;
    popped_.store(popped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    return true;
  }

  /// Any thread. True when an element is waiting (a snapshot).
  bool has_data() const noexcept {
    const std::uint64_t h = head_.load(std::memory_order_acquire);
    return slots_[h & mask_].seq.load(std::memory_order_acquire) == h + 1;
  }

  /// Any thread. Number of elements in the ring (a snapshot, exact when both sides are idle).
  std::size_t size() const noexcept {
    const std::uint64_t h = head_.load(std::memory_order_acquire);
    const std::uint64_t t = tail_.load(std::memory_order_acquire);
    return t > h ? static_cast<std::size_t>(t - h) : 0;
  }

  std::size_t capacity() const noexcept { return capacity_; }

  /// Any thread. Relaxed snapshot of the counters.
  RingCounters counters() const noexcept {
    RingCounters c;
    c.pushed = pushed_.load(std::memory_order_relaxed);
    c.popped = popped_.load(std::memory_order_relaxed);
    c.dropped = dropped_.load(std::memory_order_relaxed);
    c.rejected = rejected_.load(std::memory_order_relaxed);
    return c;
  }

 private:
  static constexpr int kSpinsBeforeYield = 64;

  struct alignas(kCacheLineBytes) Slot {
    std::atomic<std::uint64_t> seq{0};
    T value{};
  };

  void publish(Slot& slot, std::uint64_t p, T&& value) noexcept {
    slot.value = std::move(value);
    slot.seq.store(p + 1, std::memory_order_release);
    tail_.store(p + 1, std::memory_order_release);
    pushed_.store(pushed_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }

  /// Claims the oldest position with a CAS on head_ (shared by both sides).
  bool take(T& out) noexcept {
    std::uint64_t h = head_.load(std::memory_order_relaxed);
    for (;;) {
      Slot& slot = slots_[h & mask_];
      const std::uint64_t seq = slot.seq.load(std::memory_order_acquire);
      const auto diff = static_cast<std::int64_t>(seq - (h + 1));
      if (diff < 0) return false;  // seq == h: position h not written yet (empty)
      if (diff == 0) {
        if (head_.compare_exchange_weak(h, h + 1, std::memory_order_acq_rel,
                                        std::memory_order_relaxed)) {
          out = std::move(slot.value);
          slot.seq.store(h + capacity_, std::memory_order_release);
          return true;
        }
        continue;  // h now holds the current head
      }
      h = head_.load(std::memory_order_relaxed);  // the other side took h already
    }
  }

  const std::size_t capacity_;
  const std::size_t mask_;
  std::unique_ptr<Slot[]> slots_;
  // Shared by both sides (CAS).
  alignas(kCacheLineBytes) std::atomic<std::uint64_t> head_{0};
  // Producer-written.
  alignas(kCacheLineBytes) std::atomic<std::uint64_t> tail_{0};
  std::atomic<std::uint64_t> pushed_{0};
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::uint64_t> rejected_{0};
  // Consumer-written.
  alignas(kCacheLineBytes) std::atomic<std::uint64_t> popped_{0};
};

}  // namespace liod::runtime
