#pragma once
/// @file xbus.hpp
/// Xsens Xbus framing (drivers/FORMATS.md §5.1-§5.3): message ids, checksum, the standard and the
/// extended-length form, message builders for the start-up commands, acknowledgement and error
/// parsing, and a streaming parser that resynchronises after garbage. Pure code over byte spans:
/// no I/O, no clocks. Functions are thread-safe; an XbusParser is used by one thread at a time.
///
/// Frame: PRE(0xFA) BID MID LEN [LENEXT_hi LENEXT_lo when LEN = 0xFF] DATA... CS, where CS makes
/// the 8-bit sum of every byte after the preamble zero. Payload scalars are big-endian.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "liod/drivers/bytes.hpp"

namespace liod::drivers::xsens {

inline constexpr std::uint8_t kPreamble = 0xFA;
inline constexpr std::uint8_t kMasterBusId = 0xFF;  ///< BID of all single-device traffic
inline constexpr std::uint8_t kExtendedLengthMarker = 0xFF;
inline constexpr std::size_t kMaxStandardPayloadBytes = 254;
inline constexpr std::size_t kMaxExtendedPayloadBytes = 0xFFFF;
inline constexpr std::size_t kStandardOverheadBytes = 5;  ///< PRE BID MID LEN ... CS
inline constexpr std::size_t kExtendedOverheadBytes = 7;  ///< PRE BID MID 0xFF LENEXT(2) ... CS

/// Xbus message ids used by liod ([XS-ROS] xsxbusmessageid.h; drivers/FORMATS.md §5.2).
enum class MessageId : std::uint8_t {
  kReqDid = 0x00,
  kDeviceId = 0x01,
  kInitMt = 0x02,
  kInitMtResults = 0x03,
  kReqConfiguration = 0x0C,
  kConfiguration = 0x0D,
  kGoToMeasurement = 0x10,
  kGoToMeasurementAck = 0x11,
  kReqFirmwareRev = 0x12,
  kFirmwareRev = 0x13,
  kReqBaudrate = 0x18,
  kReqBaudrateAck = 0x19,
  kGoToConfig = 0x30,
  kGoToConfigAck = 0x31,
  kMtData2 = 0x36,
  kReset = 0x40,
  kResetAck = 0x41,
  kError = 0x42,
  kWarning = 0x43,
  kSetOutputConfiguration = 0xC0,
  kOutputConfiguration = 0xC1,
};

/// A human-readable name of a message id ("GoToConfig", "MTData2", "0x5A" when unknown).
[[nodiscard]] std::string message_name(std::uint8_t mid);

/// The acknowledgement id of a request: MID + 1 (drivers/FORMATS.md §5.1).
[[nodiscard]] constexpr std::uint8_t ack_id(MessageId request) {
  return static_cast<std::uint8_t>(static_cast<std::uint8_t>(request) + 1U);
}

/// One frame; `payload` points into the buffer it was decoded from.
struct Frame {
  std::uint8_t bus_id = kMasterBusId;
  std::uint8_t message_id = 0;
  Bytes payload;
};

/// The checksum byte of a frame with this header and payload (sum of BID..CS is 0 mod 256).
[[nodiscard]] std::uint8_t checksum(std::uint8_t bus_id, std::uint8_t message_id, Bytes payload);

/// Bytes a framed message with `payload_bytes` of payload occupies (standard form up to 254 bytes,
/// extended form above).
[[nodiscard]] constexpr std::size_t framed_size(std::size_t payload_bytes) {
  return payload_bytes <= kMaxStandardPayloadBytes ? payload_bytes + kStandardOverheadBytes
                                                   : payload_bytes + kExtendedOverheadBytes;
}

/// Writes a framed message into `out`; returns the bytes written, 0 when `out` is too small or
/// the payload exceeds 65535 bytes.
[[nodiscard]] std::size_t build_message(std::uint8_t message_id, Bytes payload,
                                        std::span<std::uint8_t> out,
                                        std::uint8_t bus_id = kMasterBusId);
[[nodiscard]] inline std::size_t build_message(MessageId id, Bytes payload,
                                               std::span<std::uint8_t> out) {
  return build_message(static_cast<std::uint8_t>(id), payload, out);
}

enum class FrameStatus : std::uint8_t {
  kOk,
  kNeedMore,     ///< the bytes end before the frame does
  kBadPreamble,  ///< the first byte is not 0xFA
  kBadChecksum,  ///< complete frame whose checksum does not sum to zero
  kTooLong,      ///< declared payload larger than the caller's limit
};
[[nodiscard]] std::string_view to_string(FrameStatus s);

/// Decodes the frame starting at data[0]; on kOk `out.payload` points into `data` and `size` is
/// the frame's length in bytes. Any BID is accepted here.
[[nodiscard]] FrameStatus decode_frame(Bytes data, Frame& out, std::size_t& size,
                                       std::size_t max_payload_bytes = kMaxExtendedPayloadBytes);

/// Counters of an XbusParser; every byte fed ends up in a frame or in garbage_bytes.
struct ParserCounters {
  std::uint64_t frames = 0;            ///< valid frames delivered
  std::uint64_t frame_bytes = 0;       ///< bytes of the delivered frames
  std::uint64_t garbage_bytes = 0;     ///< bytes outside valid frames (noise, broken frames)
  std::uint64_t bad_checksums = 0;     ///< complete frames with a wrong checksum
  std::uint64_t truncated_frames = 0;  ///< frames cut short: a valid frame began inside them,
                                       ///< or the stream ended (finish()) inside them
  std::uint64_t oversize_frames = 0;   ///< headers declaring more than max_payload_bytes
};

/// Streaming Xbus parser: bytes in, valid frames out, resynchronising on the next preamble after
/// noise, a wrong checksum or a truncated frame. Only frames with BID 0xFF are delivered (every
/// single-device message uses it), which also rejects most false preambles. Memory is allocated
/// once in the constructor; feeding and parsing never allocate.
class XbusParser {
 public:
  /// @param max_payload_bytes largest payload accepted (longer declared lengths are noise).
  explicit XbusParser(std::size_t max_payload_bytes = 4096);

  /// Appends up to the free space of the internal buffer; returns the bytes taken (0 only when the
  /// buffer is full: call next() until it returns false, then feed the rest).
  std::size_t feed(Bytes data);

  /// The next valid frame in the buffered bytes; false when more bytes are needed. `out.payload`
  /// stays valid until the next feed(), finish() or reset().
  [[nodiscard]] bool next(Frame& out);

  /// Feeds all of `data` and calls on_frame(const Frame&) for every complete frame.
  template <typename OnFrame>
  void parse(Bytes data, OnFrame&& on_frame) {
    Frame frame;
    while (!data.empty()) {
      const std::size_t taken = feed(data);
      data = data.subspan(taken);
      while (next(frame)) on_frame(frame);
    }
    while (next(frame)) on_frame(frame);
  }

  /// End of stream (device closed or reset): frames that were waiting behind a truncated frame are
  /// still delivered to on_frame(const Frame&); the truncated frames are counted, the remaining
  /// bytes counted as garbage and dropped.
  template <typename OnFrame>
  void finish(OnFrame&& on_frame) {
    draining_ = true;
    Frame frame;
    while (next(frame)) on_frame(frame);
    draining_ = false;
    drop_rest();
  }
  /// finish() discarding the frames.
  void finish() {
    finish([](const Frame&) {});
  }
  /// Drops buffered bytes without counting them and zeroes the counters.
  void reset();

  [[nodiscard]] const ParserCounters& counters() const { return counters_; }
  [[nodiscard]] std::size_t buffered_bytes() const { return end_ - start_; }

 private:
  void skip(std::size_t n);
  void compact();
  void drop_rest();

  std::size_t max_payload_bytes_;
  std::vector<std::uint8_t> buffer_;
  std::size_t start_ = 0;
  std::size_t end_ = 0;
  std::uint64_t stream_offset_ = 0;                ///< stream position of buffer_[0]
  std::optional<std::uint64_t> failed_frame_end_;  ///< stream end of the last bad-checksum frame
  bool draining_ = false;            ///< inside finish(): incomplete frames are truncated
  bool truncation_counted_ = false;  ///< this drain already counted the frame being skipped
  ParserCounters counters_;
};

// ------------------------------------------------------------------------------------------------
// Commands and their replies.

/// One SetOutputConfiguration entry: data identifier (XDI, with precision and coordinate bits) and
/// output rate [Hz]; kRateEveryPacket (0xFFFF) = with every packet (drivers/FORMATS.md §5.3).
struct OutputConfigEntry {
  std::uint16_t data_id = 0;
  std::uint16_t rate_hz = 0;
  friend bool operator==(const OutputConfigEntry&, const OutputConfigEntry&) = default;
};
inline constexpr std::uint16_t kRateEveryPacket = 0xFFFF;
inline constexpr std::size_t kMaxOutputConfigEntries = 32;

/// A fixed-capacity output configuration (no allocation).
struct OutputConfiguration {
  std::array<OutputConfigEntry, kMaxOutputConfigEntries> entries{};
  std::size_t count = 0;
  /// False when full.
  bool add(std::uint16_t data_id, std::uint16_t rate_hz);
  [[nodiscard]] std::span<const OutputConfigEntry> view() const { return {entries.data(), count}; }
  friend bool operator==(const OutputConfiguration& a, const OutputConfiguration& b);
};

/// Payload of SetOutputConfiguration (0xC0) / OutputConfiguration (0xC1): 4 bytes per entry.
[[nodiscard]] bool parse_output_configuration(Bytes payload, OutputConfiguration& out);

/// Builders of the frames the driver sends; each returns the bytes written (0 if `out` is small).
[[nodiscard]] std::size_t build_go_to_config(std::span<std::uint8_t> out);
[[nodiscard]] std::size_t build_go_to_measurement(std::span<std::uint8_t> out);
[[nodiscard]] std::size_t build_req_did(std::span<std::uint8_t> out);
[[nodiscard]] std::size_t build_reset(std::span<std::uint8_t> out);
[[nodiscard]] std::size_t build_req_output_configuration(std::span<std::uint8_t> out);
[[nodiscard]] std::size_t build_set_output_configuration(const OutputConfiguration& config,
                                                         std::span<std::uint8_t> out);

/// An Error (0x42) message: one code byte, for code 40 (device error) optionally a 4-byte
/// device error type ([XS-ROS] xsresultvalue.h).
struct DeviceError {
  std::uint8_t code = 0;
  std::optional<std::uint32_t> detail;
};
[[nodiscard]] std::optional<DeviceError> parse_error(Bytes payload);
/// Name and description of an Xbus error code, e.g. "InvalidParameter (an invalid parameter is
/// supplied)"; "unknown error code" for codes not listed.
[[nodiscard]] std::string_view error_code_name(std::uint8_t code);
/// "device error 0x21 InvalidParameter (...)" plus the detail when present.
[[nodiscard]] std::string describe(const DeviceError& e);

/// DeviceId (0x01) / InitMTResults (0x03) payload: the 4-byte device id (big-endian).
[[nodiscard]] std::optional<std::uint32_t> parse_device_id(Bytes payload);

}  // namespace liod::drivers::xsens
