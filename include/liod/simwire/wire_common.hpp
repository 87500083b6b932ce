#pragma once
/// @file wire_common.hpp
/// What liod-sim's wire-format writers hand their packets to.

#include <cstdint>
#include <expected>
#include <functional>
#include <span>
#include <string>

#include "liod/sim/recording_faults.hpp"
#include "liod/types/stamp.hpp"

namespace liod::simwire {

/// Receives one UDP payload: its capture time [ns, LiDAR clock], source and destination ports and
/// bytes (valid during the call only).
using UdpSink = std::function<std::expected<void, std::string>(
    StampNs, std::uint16_t, std::uint16_t, std::span<const std::uint8_t>)>;

/// A writer's lost LiDAR data packets: those a sim::PacketLoss says are lost are not sent (their
/// returns are not in the pcap; other streams, IMU or position packets, are not touched).
class LostPackets {
 public:
  /// null: none lost. `loss` must outlive the writer.
  void set_packet_loss(const sim::PacketLoss* loss) { loss_ = loss; }
  /// Data packets not sent because they were lost.
  [[nodiscard]] std::size_t lost_packets() const { return lost_; }

 protected:
  /// True, and counted, when packet `packet` (on the writer's packet grid) is lost.
  bool drop_packet(std::uint64_t packet) {
    if (loss_ == nullptr || !loss_->lost(packet)) return false;
    ++lost_;
    return true;
  }

 private:
  const sim::PacketLoss* loss_ = nullptr;
  std::size_t lost_ = 0;
};

}  // namespace liod::simwire
