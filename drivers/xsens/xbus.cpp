/// @file xbus.cpp
/// Xbus framing, checksum, streaming parser and command builders (drivers/FORMATS.md §5.1-§5.3).

#include "liod/drivers/xsens/xbus.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "liod/drivers/bytes.hpp"

namespace liod::drivers::xsens {
namespace {

constexpr std::size_t kBusIdOffset = 1;
constexpr std::size_t kMessageIdOffset = 2;
constexpr std::size_t kLengthOffset = 3;
constexpr std::size_t kStandardHeaderBytes = 4;
constexpr std::size_t kExtendedHeaderBytes = 6;
constexpr std::size_t kOutputConfigEntryBytes = 4;

std::size_t build_empty(MessageId id, std::span<std::uint8_t> out) {
  return build_message(id, Bytes{}, out);
}

}  // namespace

std::string message_name(std::uint8_t mid) {
  switch (static_cast<MessageId>(mid)) {
    case MessageId::kReqDid:
      return "ReqDID";
    case MessageId::kDeviceId:
      return "DeviceID";
    case MessageId::kInitMt:
      return "InitMT";
    case MessageId::kInitMtResults:
      return "InitMTResults";
    case MessageId::kReqConfiguration:
      return "ReqConfiguration";
    case MessageId::kConfiguration:
      return "Configuration";
    case MessageId::kGoToMeasurement:
      return "GoToMeasurement";
    case MessageId::kGoToMeasurementAck:
      return "GoToMeasurementAck";
    case MessageId::kReqFirmwareRev:
      return "ReqFWRev";
    case MessageId::kFirmwareRev:
      return "FirmwareRev";
    case MessageId::kReqBaudrate:
      return "ReqBaudrate";
    case MessageId::kReqBaudrateAck:
      return "ReqBaudrateAck";
    case MessageId::kGoToConfig:
      return "GoToConfig";
    case MessageId::kGoToConfigAck:
      return "GoToConfigAck";
    case MessageId::kMtData2:
      return "MTData2";
    case MessageId::kReset:
      return "Reset";
    case MessageId::kResetAck:
      return "ResetAck";
    case MessageId::kError:
      return "Error";
    case MessageId::kWarning:
      return "Warning";
    case MessageId::kSetOutputConfiguration:
      return "SetOutputConfiguration";
    case MessageId::kOutputConfiguration:
      return "OutputConfiguration";
  }
  char text[8];
  std::snprintf(text, sizeof(text), "0x%02X", mid);
  return text;
}

std::uint8_t checksum(std::uint8_t bus_id, std::uint8_t message_id, Bytes payload) {
  unsigned sum = bus_id + message_id;
  if (payload.size() <= kMaxStandardPayloadBytes) {
    sum += static_cast<unsigned>(payload.size());
  } else {
    sum += kExtendedLengthMarker + static_cast<unsigned>((payload.size() >> 8U) & 0xFFU) +
           static_cast<unsigned>(payload.size() & 0xFFU);
  }
  for (const std::uint8_t b : payload) sum += b;
  return static_cast<std::uint8_t>((0x100U - (sum & 0xFFU)) & 0xFFU);
}

std::size_t build_message(std::uint8_t message_id, Bytes payload, std::span<std::uint8_t> out,
                          std::uint8_t bus_id) {
  if (payload.size() > kMaxExtendedPayloadBytes) return 0;
  const std::size_t total = framed_size(payload.size());
  if (out.size() < total) return 0;
  out[0] = kPreamble;
  out[kBusIdOffset] = bus_id;
  out[kMessageIdOffset] = message_id;
  std::size_t header = kStandardHeaderBytes;
  if (payload.size() <= kMaxStandardPayloadBytes) {
    out[kLengthOffset] = static_cast<std::uint8_t>(payload.size());
  } else {
    out[kLengthOffset] = kExtendedLengthMarker;
    drivers::store_be(out.data() + kStandardHeaderBytes,
                      static_cast<std::uint16_t>(payload.size()));
    header = kExtendedHeaderBytes;
  }
  if (!payload.empty()) std::memcpy(out.data() + header, payload.data(), payload.size());
  out[header + payload.size()] = checksum(bus_id, message_id, payload);
  return total;
}

std::string_view to_string(FrameStatus s) {
  switch (s) {
    case FrameStatus::kOk:
      return "ok";
    case FrameStatus::kNeedMore:
      return "need more bytes";
    case FrameStatus::kBadPreamble:
      return "bad preamble";
    case FrameStatus::kBadChecksum:
      return "bad checksum";
    case FrameStatus::kTooLong:
      return "payload too long";
  }
  return "unknown";
}

FrameStatus decode_frame(Bytes data, Frame& out, std::size_t& size, std::size_t max_payload_bytes) {
  if (data.empty()) return FrameStatus::kNeedMore;
  if (data[0] != kPreamble) return FrameStatus::kBadPreamble;
  if (data.size() < kStandardHeaderBytes) return FrameStatus::kNeedMore;
  std::size_t header = kStandardHeaderBytes;
  std::size_t length = data[kLengthOffset];
  if (length == kExtendedLengthMarker) {
    if (data.size() < kExtendedHeaderBytes) return FrameStatus::kNeedMore;
    length = drivers::load_be<std::uint16_t>(data.data() + kStandardHeaderBytes);
    header = kExtendedHeaderBytes;
  }
  if (length > max_payload_bytes) return FrameStatus::kTooLong;
  const std::size_t total = header + length + 1;
  if (data.size() < total) return FrameStatus::kNeedMore;
  unsigned sum = 0;
  for (std::size_t i = kBusIdOffset; i < total; ++i) sum += data[i];
  if ((sum & 0xFFU) != 0) return FrameStatus::kBadChecksum;
  out.bus_id = data[kBusIdOffset];
  out.message_id = data[kMessageIdOffset];
  out.payload = data.subspan(header, length);
  size = total;
  return FrameStatus::kOk;
}

// ------------------------------------------------------------------------------------------------

XbusParser::XbusParser(std::size_t max_payload_bytes)
    : max_payload_bytes_(std::min(max_payload_bytes, kMaxExtendedPayloadBytes)),
      buffer_(2 * (max_payload_bytes_ + kExtendedOverheadBytes)) {}

void XbusParser::compact() {
  if (start_ == 0) return;
  const std::size_t n = end_ - start_;
  if (n > 0) std::memmove(buffer_.data(), buffer_.data() + start_, n);
  stream_offset_ += start_;
  start_ = 0;
  end_ = n;
}

std::size_t XbusParser::feed(Bytes data) {
  if (buffer_.size() - end_ < data.size()) compact();
  const std::size_t n = std::min(data.size(), buffer_.size() - end_);
  if (n > 0) std::memcpy(buffer_.data() + end_, data.data(), n);
  end_ += n;
  return n;
}

void XbusParser::skip(std::size_t n) {
  counters_.garbage_bytes += n;
  start_ += n;
}

bool XbusParser::next(Frame& out) {
  while (start_ < end_) {
    const std::uint8_t* begin = buffer_.data() + start_;
    const std::size_t avail = end_ - start_;
    if (begin[0] != kPreamble) {
      const auto* hit = static_cast<const std::uint8_t*>(std::memchr(begin, kPreamble, avail));
      skip(hit == nullptr ? avail : static_cast<std::size_t>(hit - begin));
      continue;
    }
    if (avail >= 2 && begin[kBusIdOffset] != kMasterBusId) {
      skip(1);
      continue;
    }
    std::size_t size = 0;
    const FrameStatus status = decode_frame(Bytes{begin, avail}, out, size, max_payload_bytes_);
    switch (status) {
      case FrameStatus::kNeedMore:
        if (!draining_) return false;
        if (!truncation_counted_) ++counters_.truncated_frames;
        truncation_counted_ = true;
        skip(1);
        continue;
      case FrameStatus::kTooLong:
        ++counters_.oversize_frames;
        skip(1);
        continue;
      case FrameStatus::kBadChecksum: {
        std::size_t header = kStandardHeaderBytes;
        std::size_t length = begin[kLengthOffset];
        if (length == kExtendedLengthMarker) {
          header = kExtendedHeaderBytes;
          length = drivers::load_be<std::uint16_t>(begin + kStandardHeaderBytes);
        }
        ++counters_.bad_checksums;
        failed_frame_end_ = stream_offset_ + start_ + header + length + 1;
        skip(1);
        continue;
      }
      case FrameStatus::kBadPreamble:  // not reached: begin[0] is the preamble
        skip(1);
        continue;
      case FrameStatus::kOk:
        break;
    }
    if (failed_frame_end_.has_value()) {
      // A valid frame starting inside a frame whose checksum failed: that frame was cut short.
      if (stream_offset_ + start_ < *failed_frame_end_ && counters_.bad_checksums > 0) {
        --counters_.bad_checksums;
        ++counters_.truncated_frames;
      }
      failed_frame_end_.reset();
    }
    truncation_counted_ = false;
    start_ += size;
    ++counters_.frames;
    counters_.frame_bytes += size;
    return true;
  }
  return false;
}

void XbusParser::drop_rest() {
  counters_.garbage_bytes += end_ - start_;
  stream_offset_ += end_;
  start_ = end_ = 0;
  failed_frame_end_.reset();
  truncation_counted_ = false;
}

void XbusParser::reset() {
  start_ = end_ = 0;
  truncation_counted_ = false;
  stream_offset_ = 0;
  failed_frame_end_.reset();
  counters_ = {};
}

// ------------------------------------------------------------------------------------------------

bool OutputConfiguration::add(std::uint16_t data_id, std::uint16_t rate_hz) {
  if (count >= entries.size()) return false;
  entries[count++] = {data_id, rate_hz};
  return true;
}

bool operator==(const OutputConfiguration& a, const OutputConfiguration& b) {
  return std::ranges::equal(a.view(), b.view());
}

bool parse_output_configuration(Bytes payload, OutputConfiguration& out) {
  out.count = 0;
  if (payload.size() % kOutputConfigEntryBytes != 0) return false;
  for (std::size_t i = 0; i < payload.size(); i += kOutputConfigEntryBytes) {
    if (!out.add(drivers::load_be<std::uint16_t>(payload.data() + i),
                 drivers::load_be<std::uint16_t>(payload.data() + i + 2))) {
      return false;
    }
  }
  return true;
}

std::size_t build_go_to_config(std::span<std::uint8_t> out) {
  return build_empty(MessageId::kGoToConfig, out);
}
std::size_t build_go_to_measurement(std::span<std::uint8_t> out) {
  return build_empty(MessageId::kGoToMeasurement, out);
}
std::size_t build_req_did(std::span<std::uint8_t> out) {
  return build_empty(MessageId::kReqDid, out);
}
std::size_t build_reset(std::span<std::uint8_t> out) {
  return build_empty(MessageId::kReset, out);
}
std::size_t build_req_output_configuration(std::span<std::uint8_t> out) {
  return build_empty(MessageId::kSetOutputConfiguration, out);
}

std::size_t build_set_output_configuration(const OutputConfiguration& config,
                                           std::span<std::uint8_t> out) {
  std::array<std::uint8_t, kMaxOutputConfigEntries * kOutputConfigEntryBytes> payload{};
  std::size_t n = 0;
  for (const OutputConfigEntry& e : config.view()) {
    drivers::store_be(payload.data() + n, e.data_id);
    drivers::store_be(payload.data() + n + 2, e.rate_hz);
    n += kOutputConfigEntryBytes;
  }
  return build_message(MessageId::kSetOutputConfiguration, Bytes{payload.data(), n}, out);
}

std::optional<DeviceError> parse_error(Bytes payload) {
  if (payload.empty()) return std::nullopt;
  DeviceError e;
  e.code = payload[0];
  constexpr std::size_t kWithDetailBytes = 5;
  if (payload.size() >= kWithDetailBytes) e.detail = drivers::load_be<std::uint32_t>(&payload[1]);
  return e;
}

std::string_view error_code_name(std::uint8_t code) {
  // [XS-ROS] xstypes/xsresultvalue.h: the codes a device reports in an Error message.
  switch (code) {
    case 0:
      return "Ok (operation was performed successfully)";
    case 1:
      return "NoBus (no bus communication possible)";
    case 2:
      return "BusNotReady (InitBus and/or SetBID are not issued)";
    case 3:
      return "InvalidPeriod (period sent is invalid)";
    case 4:
      return "InvalidMessage (the message is invalid or not implemented)";
    case 30:
      return "TimerOverflow (timer overflows during measurement)";
    case 32:
      return "BaudrateInvalid (baud rate does not comply with valid range)";
    case 33:
      return "InvalidParameter (an invalid parameter is supplied)";
    case 35:
      return "TxPcBufferFull (TX PC buffer is full)";
    case 36:
      return "TxPcBufferOverflow (TX PC buffer overflow, cannot fit full message)";
    case 40:
      return "DeviceError (the device generated an error, try updating the firmware)";
    case 41:
      return "DataOverflow (more data than the bus can handle; baud rate may be too low)";
    case 42:
      return "BufferOverflow (sample buffer full during a communication outage)";
    case 43:
      return "ExtTriggerError (external trigger not behaving as configured)";
    case 44:
      return "SampleStreamError (error in the ordering of sample data)";
    case 45:
      return "PowerDip (a dip in the power supply was detected)";
    case 46:
      return "PowerOvercurrent (a current limiter shut the device down)";
    case 47:
      return "Overheating (temperature not within operational limits)";
    case 49:
      return "InvalidFilterProfile (filter profile not available)";
    case 50:
      return "InvalidStoredSettings (settings in non-volatile memory are invalid)";
    case 53:
      return "OutputConfigError (erroneous output configuration, cannot measure)";
    default:
      return "unknown error code";
  }
}

std::string describe(const DeviceError& e) {
  char head[32];
  std::snprintf(head, sizeof(head), "device error 0x%02X ", e.code);
  std::string text = head;
  text += error_code_name(e.code);
  if (e.detail.has_value()) {
    char tail[32];
    std::snprintf(tail, sizeof(tail), ", detail 0x%08X", *e.detail);
    text += tail;
  }
  return text;
}

std::optional<std::uint32_t> parse_device_id(Bytes payload) {
  if (payload.size() < 4) return std::nullopt;
  return drivers::load_be<std::uint32_t>(payload.data());
}

}  // namespace liod::drivers::xsens
