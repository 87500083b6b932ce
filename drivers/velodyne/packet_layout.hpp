#pragma once
/// @file packet_layout.hpp
/// Private: byte offsets of the 1206-byte data packet (drivers/FORMATS.md §1.2), shared by the
/// decoder and the model identification. Not installed.

#include <cstddef>
#include <cstdint>

namespace liod::drivers::velodyne::layout {

inline constexpr std::size_t kBlockStride = 100;
inline constexpr std::size_t kTimestampOffset = 1200;
inline constexpr std::size_t kReturnModeOffset = 1204;
inline constexpr std::size_t kProductIdOffset = 1205;
inline constexpr std::uint16_t kBlockFlag = 0xEEFF;  ///< bytes FF EE, read little-endian
inline constexpr std::uint32_t kUsPerHour = 3'600'000'000U;

}  // namespace liod::drivers::velodyne::layout
