#pragma once
/// @file mcap_format.hpp
/// MCAP's framing (https://mcap.dev/spec), shared by the reader and the writer (internal to
/// liod_bag): the magic, the record opcodes, little-endian fields, CRC-32 and chunk compression.

#include <array>
#include <cstdint>
#include <cstring>
#include <expected>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace liod::bag::mcap {

inline constexpr std::array<std::uint8_t, 8> kMagic = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// A record's opcode and length prefix.
inline constexpr std::size_t kRecordPrefix = 9;
/// The footer record: prefix + summary_start + summary_offset_start + summary_crc.
inline constexpr std::size_t kFooterRecord = kRecordPrefix + 8 + 8 + 4;

/// CRC-32 (ISO-HDLC, as zlib), continuing from `crc` (0 to start).
std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc = 0);

/// Decompresses a chunk's records; the result must be `uncompressed_size` bytes long.
std::expected<std::vector<std::uint8_t>, std::string> decompress(std::string_view compression,
                                                                 std::span<const std::uint8_t> in,
                                                                 std::uint64_t uncompressed_size);
/// Compresses with "zstd" or "lz4" (LZ4 frame format); "" copies.
std::expected<std::vector<std::uint8_t>, std::string> compress(std::string_view compression,
                                                               std::span<const std::uint8_t> in);

/// A bounds-checked little-endian cursor over a record's content.
class Cursor {
 public:
  explicit Cursor(std::span<const std::uint8_t> d) : d_(d) {}
  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] std::size_t pos() const { return pos_; }
  [[nodiscard]] std::size_t left() const { return ok_ ? d_.size() - pos_ : 0; }
  template <typename T>
  T get() {
    T v{};
    if (!ok_ || sizeof(T) > d_.size() - pos_) {
      ok_ = false;
      return v;
    }
    std::memcpy(&v, d_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::span<const std::uint8_t> take(std::uint64_t n) {
    if (!ok_ || n > d_.size() - pos_) {
      ok_ = false;
      return {};
    }
    auto s = d_.subspan(pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return s;
  }
  std::string str() {
    const auto n = get<std::uint32_t>();
    const auto s = take(n);
    return {reinterpret_cast<const char*>(s.data()), s.size()};
  }
  /// The rest of the content.
  std::span<const std::uint8_t> rest() { return take(left()); }

 private:
  std::span<const std::uint8_t> d_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

/// Appends little-endian fields to a byte buffer.
class Out {
 public:
  explicit Out(std::vector<std::uint8_t>& b) : b_(b) {}
  template <typename T>
  void put(T v) {
    unsigned char x[sizeof(T)];
    std::memcpy(x, &v, sizeof(T));
    b_.insert(b_.end(), x, x + sizeof(T));
  }
  void bytes(std::span<const std::uint8_t> s) { b_.insert(b_.end(), s.begin(), s.end()); }
  void str(std::string_view s) {
    put(static_cast<std::uint32_t>(s.size()));
    b_.insert(b_.end(), s.begin(), s.end());
  }
  /// Starts a record: opcode and a length patched by end_record().
  std::size_t begin_record(Op op) {
    put(static_cast<std::uint8_t>(op));
    const std::size_t at = b_.size();
    put(std::uint64_t{0});
    return at;
  }
  void end_record(std::size_t at) {
    const std::uint64_t n = b_.size() - at - 8;
    std::memcpy(b_.data() + at, &n, 8);
  }

 private:
  std::vector<std::uint8_t>& b_;
};

}  // namespace liod::bag::mcap
