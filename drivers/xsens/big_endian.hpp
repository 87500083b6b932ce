#pragma once
/// @file big_endian.hpp
/// Big-endian loads and stores for the Xbus payloads (all Xbus scalars are big-endian,
/// drivers/FORMATS.md §5.1). Callers check the bounds first.

#include <bit>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace liod::drivers::xsens::detail {

template <typename T>
requires std::is_arithmetic_v<T>
inline T load_be(const std::uint8_t* p) {
  using U = std::conditional_t<
      sizeof(T) == 1, std::uint8_t,
      std::conditional_t<sizeof(T) == 2, std::uint16_t,
                         std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>>;
  U u = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) u = static_cast<U>((u << 8U) | p[i]);
  if constexpr (sizeof(T) == 1) {
    return std::bit_cast<T>(static_cast<std::uint8_t>(u));
  } else {
    return std::bit_cast<T>(u);
  }
}

template <typename T>
requires std::is_arithmetic_v<T>
inline void store_be(std::uint8_t* p, T value) {
  using U = std::conditional_t<
      sizeof(T) == 1, std::uint8_t,
      std::conditional_t<sizeof(T) == 2, std::uint16_t,
                         std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>>;
  U u = std::bit_cast<U>(value);
  for (std::size_t i = sizeof(T); i-- > 0;) {
    p[i] = static_cast<std::uint8_t>(u & 0xFFU);
    if constexpr (sizeof(T) > 1) u = static_cast<U>(u >> 8U);
  }
}

}  // namespace liod::drivers::xsens::detail
