#pragma once
/// @file md5.hpp
/// TEST-ONLY: MD5 message digest (RFC 1321), to compare decoded fields with the Ouster SDK's
/// per-field md5 digests. Not for security. Incremental: update() any number of times, then
/// hex_digest(). Not thread-safe; one object per digest.

#include <array>
#include <bit>
#include <cstdint>
#include <span>
#include <string>

namespace liod::test {

class Md5 {
 public:
  Md5() = default;

  void update(std::span<const std::uint8_t> data) {
    for (const std::uint8_t b : data) {
      block_[fill_++] = b;
      if (fill_ == kBlockBytes) {
        compress();
        fill_ = 0;
      }
    }
    length_bytes_ += data.size();
  }

  /// Appends `value` as `bytes` little-endian bytes (a numpy array's native x86 layout).
  void update_le(std::uint64_t value, int bytes) {
    std::array<std::uint8_t, 8> le{};
    for (int i = 0; i < bytes; ++i) le[static_cast<std::size_t>(i)] = byte_of(value, i);
    update(std::span<const std::uint8_t>(le.data(), static_cast<std::size_t>(bytes)));
  }

  /// Pads (RFC 1321 sections 3.1-3.2) and returns the 32-character lower-case hex digest. The
  /// object must not be updated afterwards.
  [[nodiscard]] std::string hex_digest() {
    const std::uint64_t bit_length = length_bytes_ * kBitsPerByte;
    const std::array<std::uint8_t, 1> one{0x80};
    update(one);
    const std::array<std::uint8_t, 1> zero{0x00};
    while (fill_ != kBlockBytes - kLengthBytes) update(zero);
    for (int i = 0; i < static_cast<int>(kLengthBytes); ++i) {
      block_[fill_++] = byte_of(bit_length, i);
    }
    compress();
    fill_ = 0;
    std::string hex;
    constexpr std::string_view kDigits = "0123456789abcdef";
    for (const std::uint32_t word : state_) {
      for (int i = 0; i < 4; ++i) {
        const std::uint8_t b = byte_of(word, i);
        hex += kDigits[b >> 4U];
        hex += kDigits[b & 0x0FU];
      }
    }
    return hex;
  }

 private:
  static constexpr std::size_t kBlockBytes = 64;
  static constexpr std::size_t kLengthBytes = 8;
  static constexpr std::uint64_t kBitsPerByte = 8;

  static std::uint8_t byte_of(std::uint64_t v, int i) {
    return static_cast<std::uint8_t>((v >> (kBitsPerByte * static_cast<std::uint64_t>(i))) & 0xFFU);
  }

  // RFC 1321 section 3.4: T[i] = floor(2^32 * |sin(i + 1)|), and the per-step rotations.
  static constexpr std::array<std::uint32_t, 64> kT{
      0xd76aa478, 0xe8c7b756, 0x242070db, 0xc1bdceee, 0xf57c0faf, 0x4787c62a, 0xa8304613,
      0xfd469501, 0x698098d8, 0x8b44f7af, 0xffff5bb1, 0x895cd7be, 0x6b901122, 0xfd987193,
      0xa679438e, 0x49b40821, 0xf61e2562, 0xc040b340, 0x265e5a51, 0xe9b6c7aa, 0xd62f105d,
      0x02441453, 0xd8a1e681, 0xe7d3fbc8, 0x21e1cde6, 0xc33707d6, 0xf4d50d87, 0x455a14ed,
      0xa9e3e905, 0xfcefa3f8, 0x676f02d9, 0x8d2a4c8a, 0xfffa3942, 0x8771f681, 0x6d9d6122,
      0xfde5380c, 0xa4beea44, 0x4bdecfa9, 0xf6bb4b60, 0xbebfbc70, 0x289b7ec6, 0xeaa127fa,
      0xd4ef3085, 0x04881d05, 0xd9d4d039, 0xe6db99e5, 0x1fa27cf8, 0xc4ac5665, 0xf4292244,
      0x432aff97, 0xab9423a7, 0xfc93a039, 0x655b59c3, 0x8f0ccc92, 0xffeff47d, 0x85845dd1,
      0x6fa87e4f, 0xfe2ce6e0, 0xa3014314, 0x4e0811a1, 0xf7537e82, 0xbd3af235, 0x2ad7d2bb,
      0xeb86d391};
  static constexpr std::array<int, 16> kRotate{7, 12, 17, 22, 5, 9,  14, 20,
                                               4, 11, 16, 23, 6, 10, 15, 21};
  static constexpr int kStepsPerRound = 16;

  void compress() {
    std::array<std::uint32_t, 16> x{};
    for (std::size_t i = 0; i < x.size(); ++i) {
      for (std::size_t k = 0; k < 4; ++k) {
        x[i] |= static_cast<std::uint32_t>(block_[4 * i + k]) << (kBitsPerByte * k);
      }
    }
    std::uint32_t a = state_[0];
    std::uint32_t b = state_[1];
    std::uint32_t c = state_[2];
    std::uint32_t d = state_[3];
    for (int i = 0; i < 64; ++i) {
      const int round = i / kStepsPerRound;
      std::uint32_t f = 0;
      int g = 0;
      switch (round) {
        case 0:  // F(X,Y,Z) = XY v not(X) Z
          f = (b & c) | (~b & d);
          g = i;
          break;
        case 1:  // G(X,Y,Z) = XZ v Y not(Z)
          f = (b & d) | (c & ~d);
          g = (5 * i + 1) % kStepsPerRound;
          break;
        case 2:  // H(X,Y,Z) = X xor Y xor Z
          f = b ^ c ^ d;
          g = (3 * i + 5) % kStepsPerRound;
          break;
        default:  // I(X,Y,Z) = Y xor (X v not(Z))
          f = c ^ (b | ~d);
          g = (7 * i) % kStepsPerRound;
          break;
      }
      const std::uint32_t sum =
          a + f + kT[static_cast<std::size_t>(i)] + x[static_cast<std::size_t>(g)];
      const int s = kRotate[static_cast<std::size_t>(round * 4 + i % 4)];
      a = d;
      d = c;
      c = b;
      b = b + std::rotl(sum, s);
    }
    state_[0] += a;
    state_[1] += b;
    state_[2] += c;
    state_[3] += d;
  }

  std::array<std::uint32_t, 4> state_{0x67452301, 0xefcdab89, 0x98badcfe, 0x10325476};
  std::array<std::uint8_t, kBlockBytes> block_{};
  std::size_t fill_ = 0;
  std::uint64_t length_bytes_ = 0;
};

}  // namespace liod::test
