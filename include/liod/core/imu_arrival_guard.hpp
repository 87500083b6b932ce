#pragma once
/// @file imu_arrival_guard.hpp
/// The checks an IMU stream stamped on the sensor's own clock (a LiDAR's built-in IMU) passes
/// before the estimator sees it, judged from each sample's stamp and the host time it arrived:
///  - warm-up consensus: the first kWarmupSamples samples are held until a majority agrees on
///    the clocks' offset (receive time minus stamp, within kWarmupToleranceNs); those go on in
///    stamp order, the others are rejected (the reference every later check compares with must
///    not be one corrupted or stale datagram);
///  - jump-ahead confirmation: a stamp running ahead of its arrival by more than kJumpAheadNs
///    since the last sample passed is rejected until kJumpConfirmSamples consecutive samples
///    continue it consistently (one corrupted stamp far ahead would otherwise restart the clock
///    model and the estimator);
///  - the clock model (ClockMapper): a repeated or earlier stamp, or one that disagrees with its
///    arrival (the legacy Ouster IMU packet has no CRC), is rejected; a sample it places carries
///    its host-clock offset (mapped), one it cannot place yet goes on unmapped (right for the
///    estimator, whose clock is the sensor's; the publisher withholds host stamps for it).
/// The daemon's IMU thread runs it on the receive times of the datagrams, liod-replay on a
/// pcap's capture times, so that a recording replays through the same decisions.
///
/// Time: only from the inputs; a receive time of 0 (unknown) passes the sample unchecked and
/// unmapped. Allocation: none after create(). Thread-safety: one owner.

#include <array>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <optional>
#include <span>
#include <string>

#include "liod/core/clock_mapper.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/stamp.hpp"

namespace liod {

/// An IMU sample on the estimator's clock, with its host-clock offset when known and the time
/// the host received it.
struct ImuRecord {
  ImuSample sample;
  bool mapped = false;               ///< host_minus_sensor_ns is valid
  StampNs host_minus_sensor_ns = 0;  ///< host time minus sample stamp [ns]
  /// When the host received the data that completed the sample (CLOCK_REALTIME [ns]; the kernel
  /// receive stamp where the transport has one; 0 = unknown).
  HostRealNs received_ns = 0;
};

/// What the guard counted: every sample pushed is exactly one of these or still held.
struct ImuArrivalCounters {
  std::uint64_t placed = 0;    ///< passed, mapped onto the host clock
  std::uint64_t unplaced = 0;  ///< passed, not mapped (the clock model warms up, or no time)
  std::uint64_t rejected = 0;  ///< dropped: warm-up outlier, unconfirmed jump, clock model
};

class ImuArrivalGuard {
 public:
  /// Samples held for the warm-up consensus.
  static constexpr std::size_t kWarmupSamples = 16;
  /// Offsets within this of the consensus agree with it [ns].
  static constexpr StampNs kWarmupToleranceNs = 100'000'000;
  /// A stamp ahead of its arrival by more than this since the last sample passed is a jump (or
  /// a corrupted stamp) to confirm [ns].
  static constexpr StampNs kJumpAheadNs = 1'000'000'000;
  /// Consecutive samples continuing a jump consistently (stamp and arrival steps within
  /// kJumpToleranceNs) before it is passed on.
  static constexpr int kJumpConfirmSamples = 5;
  static constexpr StampNs kJumpToleranceNs = 50'000'000;

  /// `clock` models the sensor clock against the host's (ticks of 1 ns: stamps are ns).
  static std::expected<ImuArrivalGuard, std::string> create(const ClockMapperConfig& clock = {});

  /// One sample and its receive time. Returns the records it releases, in stamp order (none
  /// while the warm-up holds it, the held ones when the warm-up agrees); valid until the next
  /// call.
  std::span<const ImuRecord> push(const ImuSample& sample, StampNs received_ns);

  /// The receive time of the oldest sample held (nothing received later than that has been
  /// released before it), or nullopt when none is held.
  [[nodiscard]] std::optional<StampNs> oldest_held_ns() const;
  /// The stream's watermark after the guard (arrival_order.hpp): `delivered` (everything the
  /// transport received up to then has been pushed here), held back before the oldest sample the
  /// warm-up still holds.
  [[nodiscard]] HostRealNs delivered_up_to(HostRealNs delivered) const;

  [[nodiscard]] const ImuArrivalCounters& counters() const { return counters_; }

 private:
  explicit ImuArrivalGuard(ClockMapper clock) : clock_(std::move(clock)) {}

  bool unconfirmed_jump(StampNs stamp_ns, StampNs received_ns);
  /// The checks after the warm-up; appends to out_ what passes.
  void pass(const ImuSample& sample, StampNs received_ns);
  void release_warmup();

  struct Held {
    ImuSample sample;
    StampNs received_ns = 0;
  };

  ClockMapper clock_;
  ImuArrivalCounters counters_;
  bool warm_ = false;
  std::array<Held, kWarmupSamples> held_{};
  std::size_t held_count_ = 0;
  std::array<ImuRecord, kWarmupSamples> out_{};
  std::size_t out_count_ = 0;
  // The last sample passed (stamp and arrival) and the run of samples continuing a jump.
  bool have_last_ = false;
  StampNs last_stamp_ns_ = 0;
  StampNs last_received_ns_ = 0;
  int jump_run_ = 0;
  StampNs jump_stamp_ns_ = 0;
  StampNs jump_received_ns_ = 0;
};

}  // namespace liod
