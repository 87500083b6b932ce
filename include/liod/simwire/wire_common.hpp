#pragma once
/// @file wire_common.hpp
/// What liod-sim's wire-format writers hand their packets to.

#include <cstdint>
#include <expected>
#include <functional>
#include <span>
#include <string>

#include "liod/types/stamp.hpp"

namespace liod::simwire {

/// Receives one UDP payload: its capture time [ns, LiDAR clock], source and destination ports and
/// bytes (valid during the call only).
using UdpSink = std::function<std::expected<void, std::string>(
    StampNs, std::uint16_t, std::uint16_t, std::span<const std::uint8_t>)>;

}  // namespace liod::simwire
