#pragma once
/// @file recycling_channel.hpp
/// A pair of SPSC rings that hands filled objects (e.g. LidarScan) from a producer thread to a
/// consumer thread and their emptied buffers back, so that a driver fills the point vector of a
/// scan the estimator has finished with: no allocation in steady state.
///
///   producer: acquire(obj) -> fill obj -> publish(std::move(obj))
///   consumer: receive(obj) -> use obj -> release(std::move(obj))
///
/// The channel owns `objects` objects, made at construction by `make()` (e.g. a LidarScan with
/// its point vector reserved). They circulate: in the full ring, in the consumer's hands, in the
/// return ring, in the producer's hands or in the producer's private stash. When the consumer
/// falls behind, the full ring drops its oldest object (counted) and the producer keeps it in
/// its stash as the next buffer to fill; when no object is free at all, acquire() takes the
/// oldest one out of the full ring (counted as dropped too). So the newest data always wins, and
/// objects are never lost or created after construction.
///
/// Thread-safety: acquire()/publish() on one producer thread, receive()/release() on one consumer
/// thread; counters() from any thread.

#include <cstddef>
#include <utility>
#include <vector>

#include "liod/runtime/spsc_ring.hpp"

namespace liod::runtime {

template <typename T>
class RecyclingChannel {
 public:
  /// `capacity`: objects the full ring can hold (rounded up to a power of two); `objects`:
  /// objects made with make() (at least 1; capacity + 2 lets the producer and the consumer each
  /// hold one while the ring is full).
  template <typename Make>
  RecyclingChannel(std::size_t capacity, std::size_t objects, Make&& make)
      : full_(capacity), free_(objects == 0 ? 1 : objects) {
    const std::size_t n = objects == 0 ? 1 : objects;
    stash_.reserve(n);  // every object could end up here; never grows beyond
    for (std::size_t i = 0; i < n; ++i) {
      T obj = make();
      stash_.push_back(std::move(obj));
    }
    objects_ = n;
  }

  /// Producer. Moves an object to fill into `out` (its contents are whatever the consumer left:
  /// the caller clears it, keeping capacity). False only when every object is held by the
  /// consumer or already by the producer.
  bool acquire(T& out) noexcept {
    if (!stash_.empty()) {
      out = std::move(stash_.back());
      stash_.pop_back();
      return true;
    }
    if (free_.try_pop(out)) return true;
    return full_.evict_oldest(out);
  }

  /// Producer. Hands `obj` to the consumer; if the full ring is full its oldest object is
  /// dropped (counted) and kept as the producer's next buffer.
  void publish(T&& obj) noexcept {
    T evicted{};
    if (full_.push_drop_oldest(std::move(obj), evicted)) stash_.push_back(std::move(evicted));
  }

  /// Consumer. Moves the oldest published object into `out`; false when none is waiting.
  bool receive(T& out) noexcept { return full_.try_pop(out); }

  /// Consumer. Returns an object for reuse. The return ring holds every object, so this cannot
  /// fail while objects are only those the channel made; a foreign object beyond that count is
  /// rejected (counted in return_counters().rejected) and destroyed.
  void release(T&& obj) noexcept { (void)free_.try_push(std::move(obj)); }

  /// Any thread. True when a published object waits for the consumer.
  bool has_data() const noexcept { return full_.has_data(); }

  /// Counters of the full ring (pushed = published, popped = received, dropped).
  RingCounters counters() const noexcept { return full_.counters(); }
  /// Counters of the return ring.
  RingCounters return_counters() const noexcept { return free_.counters(); }
  std::size_t objects() const noexcept { return objects_; }
  std::size_t capacity() const noexcept { return full_.capacity(); }

 private:
  SpscRing<T> full_;      ///< producer -> consumer
  SpscRing<T> free_;      ///< consumer -> producer
  std::vector<T> stash_;  ///< producer-only; capacity reserved for every object
  std::size_t objects_ = 0;
};

}  // namespace liod::runtime
