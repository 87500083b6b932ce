#pragma once
/// @file bytes.hpp
/// Bounds-checked little-endian reads from byte spans, for every decoder. Never reinterpret_cast a
/// packet: check the bounds, memcpy, and fix the byte order explicitly.

#include <bit>
#include <cstdint>
#include <cstring>
#include <span>
#include <type_traits>

namespace liod::drivers {

using Bytes = std::span<const std::uint8_t>;

/// The little-endian value of type T at `offset`; false (out untouched) when it does not fit.
template <typename T>
requires std::is_arithmetic_v<T>
[[nodiscard]] inline bool read_le(Bytes data, std::size_t offset, T& out) {
  if (offset > data.size() || data.size() - offset < sizeof(T)) return false;
  T v;
  std::memcpy(&v, data.data() + offset, sizeof(T));
  if constexpr (std::endian::native == std::endian::big && sizeof(T) > 1) {
    if constexpr (std::is_integral_v<T>) {
      v = std::byteswap(v);
    } else {
      using U = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
      v = std::bit_cast<T>(std::byteswap(std::bit_cast<U>(v)));
    }
  }
  out = v;
  return true;
}

/// The little-endian value at `offset` when the caller has already checked the bounds.
template <typename T>
requires std::is_arithmetic_v<T>
inline T load_le(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  if constexpr (std::endian::native == std::endian::big && sizeof(T) > 1) {
    if constexpr (std::is_integral_v<T>) {
      v = std::byteswap(v);
    } else {
      using U = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
      v = std::bit_cast<T>(std::byteswap(std::bit_cast<U>(v)));
    }
  }
  return v;
}

/// Bits [shift, shift + width) of a little-endian word of `bytes` bytes at p (width <= 32).
inline std::uint32_t load_bits_le(const std::uint8_t* p, int bytes, int shift, int width) {
  std::uint64_t w = 0;
  for (int i = bytes - 1; i >= 0; --i) w = (w << 8) | p[i];
  const std::uint64_t mask = width >= 64 ? ~0ULL : ((1ULL << width) - 1ULL);
  return static_cast<std::uint32_t>((w >> shift) & mask);
}

}  // namespace liod::drivers
