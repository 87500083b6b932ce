#pragma once
/// @file bytes.hpp
/// Byte order, once for every decoder and encoder: bounds-checked little-endian reads from byte
/// spans, and little- and big-endian loads and stores for callers that checked the bounds (the
/// wire formats are little-endian but for Xbus, Xsens CAN, J1939 fields and IP/UDP headers).
/// Never reinterpret_cast a packet: check the bounds, memcpy, and fix the byte order explicitly.
/// Independent of the host's byte order.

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

namespace bytes_detail {
/// The unsigned integer of T's size.
template <typename T>
using UintOf = std::conditional_t<
    sizeof(T) == 1, std::uint8_t,
    std::conditional_t<sizeof(T) == 2, std::uint16_t,
                       std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>>;
}  // namespace bytes_detail

/// The big-endian value of type T at p (bounds checked by the caller).
template <typename T>
requires std::is_arithmetic_v<T>
inline T load_be(const std::uint8_t* p) {
  using U = bytes_detail::UintOf<T>;
  U u = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) u = static_cast<U>((u << 8U) | p[i]);
  return std::bit_cast<T>(u);
}

/// Stores `value` little-endian at p (bounds checked by the caller).
template <typename T>
requires std::is_arithmetic_v<T>
inline void store_le(std::uint8_t* p, T value) {
  auto u = std::bit_cast<bytes_detail::UintOf<T>>(value);
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    p[i] = static_cast<std::uint8_t>(u & 0xFFU);
    if constexpr (sizeof(T) > 1) u = static_cast<bytes_detail::UintOf<T>>(u >> 8U);
  }
}

/// Stores `value` big-endian at p (bounds checked by the caller).
template <typename T>
requires std::is_arithmetic_v<T>
inline void store_be(std::uint8_t* p, T value) {
  auto u = std::bit_cast<bytes_detail::UintOf<T>>(value);
  for (std::size_t i = sizeof(T); i-- > 0;) {
    p[i] = static_cast<std::uint8_t>(u & 0xFFU);
    if constexpr (sizeof(T) > 1) u = static_cast<bytes_detail::UintOf<T>>(u >> 8U);
  }
}

/// The unsigned big-endian value of the `n` bytes at p (n <= 8).
inline std::uint64_t load_uint_be(const std::uint8_t* p, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < n; ++i) v = (v << 8U) | p[i];
  return v;
}

/// Stores the low `n` bytes of v at p, little-endian (n <= 8).
inline void store_uint_le(std::uint8_t* p, std::uint64_t v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i, v >>= 8U) p[i] = static_cast<std::uint8_t>(v & 0xFFU);
}

/// Stores the low `n` bytes of v at p, big-endian (n <= 8).
inline void store_uint_be(std::uint8_t* p, std::uint64_t v, std::size_t n) {
  for (std::size_t i = n; i-- > 0; v >>= 8U) p[i] = static_cast<std::uint8_t>(v & 0xFFU);
}

/// Bits [shift, shift + width) of a little-endian word of `bytes` bytes at p (width <= 32).
inline std::uint32_t load_bits_le(const std::uint8_t* p, int bytes, int shift, int width) {
  std::uint64_t w = 0;
  for (int i = bytes - 1; i >= 0; --i) w = (w << 8) | p[i];
  const std::uint64_t mask = width >= 64 ? ~0ULL : ((1ULL << width) - 1ULL);
  return static_cast<std::uint32_t>((w >> shift) & mask);
}

}  // namespace liod::drivers
