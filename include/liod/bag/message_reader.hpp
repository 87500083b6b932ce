#pragma once
/// @file message_reader.hpp
/// A bounds-checked cursor over one serialized ROS message, in either encoding:
/// - ROS 1: little endian, no padding; string = uint32 length + bytes; variable array = uint32
///   count + elements; time = uint32 sec + uint32 nsec; std_msgs/Header = uint32 seq + time +
///   string frame_id.
/// - CDR (ROS 2): a 4-byte encapsulation header (0x00 0x01 = little endian, 0x00 0x00 = big
///   endian, then two option bytes), then each primitive aligned to its own size (at most 8)
///   counted from the end of that header; string = uint32 length including the terminating NUL
///   + bytes + NUL; sequence = uint32 count + elements; builtin_interfaces/Time = int32 sec +
///   uint32 nanosec; std_msgs/Header = Time + string frame_id (no seq).
/// Every read returns false once the message is exhausted or malformed, and the cursor stays
/// failed: decoders read all fields, then check ok() once.

#include <bit>
#include <cstdint>
#include <cstring>
#include <expected>
#include <span>
#include <string>

#include "liod/bag/bag.hpp"

namespace liod::bag {

static_assert(std::endian::native == std::endian::little,
              "MessageReader swaps bytes for big-endian CDR only: a little-endian host");

struct RosHeader {
  std::uint32_t seq = 0;  ///< ROS 1 only
  std::int64_t stamp_ns = 0;
  std::string frame_id;
};

class MessageReader {
 public:
  /// For CDR the encapsulation header is checked and skipped (an unknown kind is an error).
  static std::expected<MessageReader, std::string> open(Encoding encoding,
                                                        std::span<const std::uint8_t> data) {
    MessageReader r(encoding, data);
    if (encoding == Encoding::kCdr) {
      if (data.size() < 4) return std::unexpected("CDR message shorter than its 4-byte header");
      if (data[0] != 0x00 || (data[1] != 0x00 && data[1] != 0x01)) {
        return std::unexpected("CDR encapsulation kind " + std::to_string(data[0]) + "," +
                               std::to_string(data[1]) + " is not plain CDR");
      }
      r.big_endian_ = data[1] == 0x00;
      r.base_ = 4;
      r.pos_ = 4;
    }
    return r;
  }

  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] std::size_t remaining() const { return ok_ ? data_.size() - pos_ : 0; }
  [[nodiscard]] Encoding encoding() const { return encoding_; }

  bool u8(std::uint8_t& v) { return prim(v); }
  bool i8(std::int8_t& v) { return prim(v); }
  bool boolean(bool& v) {
    std::uint8_t b = 0;
    if (!prim(b)) return false;
    v = b != 0;
    return true;
  }
  bool u16(std::uint16_t& v) { return prim(v); }
  bool i16(std::int16_t& v) { return prim(v); }
  bool u32(std::uint32_t& v) { return prim(v); }
  bool i32(std::int32_t& v) { return prim(v); }
  bool u64(std::uint64_t& v) { return prim(v); }
  bool i64(std::int64_t& v) { return prim(v); }
  bool f32(float& v) { return prim(v); }
  bool f64(double& v) { return prim(v); }

  /// A variable-length array's or sequence's element count (checked against what is left, at
  /// `min_element_size` bytes each).
  bool length(std::uint32_t& n, std::size_t min_element_size = 1) {
    if (!u32(n)) return false;
    if (min_element_size > 0 && n > remaining() / min_element_size) return fail();
    return true;
  }
  bool string(std::string& s) {
    std::uint32_t n = 0;
    if (!length(n)) return false;
    if (encoding_ == Encoding::kCdr) {
      if (n == 0) {  // tolerated: some writers emit an empty string as length 0
        s.clear();
        return true;
      }
      s.assign(reinterpret_cast<const char*>(data_.data() + pos_), n - 1);
    } else {
      s.assign(reinterpret_cast<const char*>(data_.data() + pos_), n);
    }
    pos_ += n;
    return true;
  }
  /// `n` raw bytes (a uint8[] payload), without copying; aligned to nothing.
  bool bytes(std::span<const std::uint8_t>& out, std::size_t n) {
    if (!ok_ || n > data_.size() - pos_) return fail();
    out = data_.subspan(pos_, n);
    pos_ += n;
    return true;
  }
  /// A uint8[] with its length prefix.
  bool byte_array(std::span<const std::uint8_t>& out) {
    std::uint32_t n = 0;
    return length(n) && bytes(out, n);
  }
  /// ROS 1 time (uint32 sec, uint32 nsec) or builtin_interfaces/Time (int32 sec, uint32 nanosec).
  bool stamp(std::int64_t& ns) {
    std::uint32_t nsec = 0;
    std::int64_t sec = 0;
    if (encoding_ == Encoding::kRos1) {
      std::uint32_t s = 0;
      if (!u32(s)) return false;
      sec = s;
    } else {
      std::int32_t s = 0;
      if (!i32(s)) return false;
      sec = s;
    }
    if (!u32(nsec)) return false;
    ns = sec * 1'000'000'000 + static_cast<std::int64_t>(nsec);
    return true;
  }
  bool header(RosHeader& h) {
    if (encoding_ == Encoding::kRos1 && !u32(h.seq)) return false;
    return stamp(h.stamp_ns) && string(h.frame_id);
  }
  /// Skips to the next multiple of `n` (CDR only; ROS 1 has no padding).
  bool align(std::size_t n) {
    if (!ok_) return false;
    if (encoding_ == Encoding::kRos1 || n <= 1) return true;
    const std::size_t off = (pos_ - base_) % n;
    if (off == 0) return true;
    const std::size_t pad = n - off;
    if (pad > data_.size() - pos_) return fail();
    pos_ += pad;
    return true;
  }

 private:
  MessageReader(Encoding e, std::span<const std::uint8_t> d) : encoding_(e), data_(d) {}
  bool fail() {
    ok_ = false;
    return false;
  }
  template <typename T>
  bool prim(T& v) {
    if (!align(sizeof(T))) return false;
    if (sizeof(T) > data_.size() - pos_) return fail();
    unsigned char b[sizeof(T)];
    std::memcpy(b, data_.data() + pos_, sizeof(T));
    if (big_endian_) {
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    }
    std::memcpy(&v, b, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }

  Encoding encoding_;
  std::span<const std::uint8_t> data_;
  std::size_t base_ = 0;
  std::size_t pos_ = 0;
  bool big_endian_ = false;  // CDR big endian (the host is little endian: static_assert above)
  bool ok_ = true;
};

}  // namespace liod::bag
