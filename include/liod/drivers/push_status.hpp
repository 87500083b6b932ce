#pragma once
/// @file push_status.hpp
/// What a scan assembler's push() did with one packet, the same for every vendor (Hesai,
/// Velodyne, Livox): the packet's verdict, the decoder's own status when it was rejected, and
/// whether a sweep is ready to take. The LiDAR stream maps the verdict to its PushResult /
/// DropReason (kMalformed through the vendor's status table); the assemblers' StreamStats count
/// the same events.

#include <cstdint>

namespace liod::drivers {

/// The fate of one packet pushed into a scan assembler.
enum class PacketVerdict : std::uint8_t {
  kAccepted,   ///< decoded and added to the sweep in progress
  kMalformed,  ///< rejected by the decoder; PushStatus::packet says why
  kDuplicate,  ///< the same sequence / timestamp as the previous packet (dropped)
  kReordered,  ///< older than the previous packet (dropped)
};

/// The result of ScanAssembler::push(). `Status` is the vendor decoder's PacketStatus, whose
/// value-initialized value is kOk. Converts to bool as "a sweep is ready", so
/// `if (assembler.push(...)) assembler.take_sweep(scan);` reads as before.
template <typename Status>
struct PushStatus {
  PacketVerdict verdict = PacketVerdict::kAccepted;
  Status packet{};  ///< the decoder's status: kOk unless verdict is kMalformed
  /// A completed sweep waits for take_sweep(); a rejected packet can come with one too (a
  /// Livox sweep still waiting from an earlier packet).
  bool sweep_ready = false;

  [[nodiscard]] static constexpr PushStatus accepted(bool sweep_ready) {
    return {PacketVerdict::kAccepted, Status{}, sweep_ready};
  }
  [[nodiscard]] static constexpr PushStatus malformed(Status why, bool sweep_ready = false) {
    return {PacketVerdict::kMalformed, why, sweep_ready};
  }
  [[nodiscard]] static constexpr PushStatus duplicate(bool sweep_ready = false) {
    return {PacketVerdict::kDuplicate, Status{}, sweep_ready};
  }
  [[nodiscard]] static constexpr PushStatus reordered(bool sweep_ready = false) {
    return {PacketVerdict::kReordered, Status{}, sweep_ready};
  }

  explicit constexpr operator bool() const { return sweep_ready; }
};

}  // namespace liod::drivers
