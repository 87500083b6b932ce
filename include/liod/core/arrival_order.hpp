#pragma once
/// @file arrival_order.hpp
/// The one order in which LiveOdometry takes its two input streams: by the host time each record
/// was received, the IMU sample first on a tie. The daemon's LiDAR and IMU threads deliver
/// through separate rings, so the order in which their records reach the estimator thread
/// depends on scheduling; taking them by receive time instead, with each stream's watermark
/// saying up to when it has delivered everything, makes the sequence LiveOdometry sees a function
/// of the input alone: a pcap of the same datagrams replays (liod-replay) through the same
/// sequence, hence the same resets, drops and poses.
/// Pure; no clock, no allocation.

#include <cstdint>
#include <optional>

#include "liod/types/stamp.hpp"

namespace liod {

enum class NextInput : std::uint8_t {
  kWait,  ///< neither head may go yet: the other stream may still deliver something earlier
  kImu,
  kScan,
};

/// The head of each stream (the receive time of its oldest record not yet taken, or nullopt
/// when the stream has nothing queued) and each stream's watermark: every record of that stream
/// received at or before it has been delivered (is queued or was taken). A receive time of 0
/// (unknown) is taken at once.
struct ArrivalHeads {
  std::optional<StampNs> imu;
  std::optional<StampNs> scan;
  StampNs imu_watermark = 0;
  StampNs scan_watermark = 0;
};

/// The earlier of two heads; a lone head when the other stream has delivered everything up to
/// its receive time; else kWait.
constexpr NextInput next_in_arrival_order(const ArrivalHeads& h) {
  if (h.imu && h.scan) return *h.imu <= *h.scan ? NextInput::kImu : NextInput::kScan;
  if (h.imu) return *h.imu == 0 || *h.imu <= h.scan_watermark ? NextInput::kImu : NextInput::kWait;
  if (h.scan) {
    return *h.scan == 0 || *h.scan <= h.imu_watermark ? NextInput::kScan : NextInput::kWait;
  }
  return NextInput::kWait;
}

}  // namespace liod
