#pragma once
/// @file message_writer.hpp
/// Serializes one ROS message, the mirror of MessageReader (message_reader.hpp):
/// - CDR (ROS 2), little endian: the encapsulation header 0x00 0x01 0x00 0x00, then each
///   primitive aligned to its own size counted from the end of that header; string = uint32
///   length including the NUL + bytes + NUL; sequence = uint32 count + elements; Time = int32 sec
///   + uint32 nanosec; Header = Time + frame_id.
/// - ROS 1: little endian, packed; string = uint32 length + bytes; time = uint32 sec + uint32
///   nsec; Header = uint32 seq + time + frame_id.

#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>
#include <vector>

#include "liod/bag/bag.hpp"
#include "liod/bag/message_reader.hpp"

namespace liod::bag {

class MessageWriter {
 public:
  explicit MessageWriter(Encoding encoding) : encoding_(encoding) {
    if (encoding_ == Encoding::kCdr) {
      buf_ = {0x00, 0x01, 0x00, 0x00};
      base_ = 4;
    }
  }

  [[nodiscard]] Encoding encoding() const { return encoding_; }
  [[nodiscard]] const std::vector<std::uint8_t>& data() const { return buf_; }
  std::vector<std::uint8_t> take() { return std::move(buf_); }

  void u8(std::uint8_t v) { prim(v); }
  void i8(std::int8_t v) { prim(v); }
  void boolean(bool v) { prim(static_cast<std::uint8_t>(v ? 1 : 0)); }
  void u16(std::uint16_t v) { prim(v); }
  void i16(std::int16_t v) { prim(v); }
  void u32(std::uint32_t v) { prim(v); }
  void i32(std::int32_t v) { prim(v); }
  void u64(std::uint64_t v) { prim(v); }
  void i64(std::int64_t v) { prim(v); }
  void f32(float v) { prim(v); }
  void f64(double v) { prim(v); }

  /// A sequence's or variable array's element count.
  void length(std::size_t n) { u32(static_cast<std::uint32_t>(n)); }
  void string(std::string_view s) {
    if (encoding_ == Encoding::kCdr) {
      length(s.size() + 1);
      raw(s.data(), s.size());
      buf_.push_back(0);
    } else {
      length(s.size());
      raw(s.data(), s.size());
    }
  }
  /// Raw bytes (a fixed-size uint8[N]), aligned to nothing.
  void bytes(std::span<const std::uint8_t> b) { raw(b.data(), b.size()); }
  /// A uint8[] with its length prefix.
  void byte_array(std::span<const std::uint8_t> b) {
    length(b.size());
    bytes(b);
  }
  /// ROS 1 time or builtin_interfaces/Time of `ns` since the epoch (floor division: the nanosecond
  /// part is always in [0, 1e9)).
  void stamp(std::int64_t ns) {
    std::int64_t sec = ns / 1'000'000'000;
    std::int64_t nsec = ns % 1'000'000'000;
    if (nsec < 0) {
      nsec += 1'000'000'000;
      --sec;
    }
    if (encoding_ == Encoding::kRos1) {
      u32(static_cast<std::uint32_t>(sec));
    } else {
      i32(static_cast<std::int32_t>(sec));
    }
    u32(static_cast<std::uint32_t>(nsec));
  }
  /// std_msgs/Header (ROS 1 with its seq).
  void header(const RosHeader& h) {
    if (encoding_ == Encoding::kRos1) u32(h.seq);
    stamp(h.stamp_ns);
    string(h.frame_id);
  }
  /// Pads to the next multiple of `n` (CDR only).
  void align(std::size_t n) {
    if (encoding_ == Encoding::kRos1 || n <= 1) return;
    const std::size_t off = (buf_.size() - base_) % n;
    if (off != 0) buf_.resize(buf_.size() + (n - off), 0);
  }

 private:
  void raw(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    buf_.insert(buf_.end(), b, b + n);
  }
  template <typename T>
  void prim(T v) {
    align(sizeof(T));
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    raw(b, sizeof(T));
  }

  Encoding encoding_;
  std::vector<std::uint8_t> buf_;
  std::size_t base_ = 0;
};

}  // namespace liod::bag
