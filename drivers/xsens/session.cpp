/// @file session.cpp
/// MTi start-up state machine (drivers/FORMATS.md §5.2, §5.3).

#include "liod/drivers/xsens/session.hpp"

#include <cstdio>

namespace liod::drivers::xsens {

OutputConfiguration imu_output_configuration(std::uint16_t rate_hz, Precision precision,
                                             bool with_increments, bool with_status_word) {
  OutputConfiguration c;
  c.add(xdi::kPacketCounter, kRateEveryPacket);
  c.add(xdi::kSampleTimeFine, kRateEveryPacket);
  c.add(make_data_id(xdi::kAcceleration, precision), rate_hz);
  c.add(make_data_id(xdi::kRateOfTurn, precision), rate_hz);
  if (with_increments) {
    c.add(make_data_id(xdi::kDeltaV, precision), rate_hz);
    c.add(make_data_id(xdi::kDeltaQ, precision), rate_hz);
  }
  if (with_status_word) c.add(xdi::kStatusWord, kRateEveryPacket);
  return c;
}

std::string_view to_string(SessionState s) {
  switch (s) {
    case SessionState::kIdle:
      return "idle";
    case SessionState::kGoingToConfig:
      return "waiting for GoToConfigAck";
    case SessionState::kConfiguringOutput:
      return "waiting for OutputConfiguration ack";
    case SessionState::kGoingToMeasurement:
      return "waiting for GoToMeasurementAck";
    case SessionState::kMeasuring:
      return "measuring";
    case SessionState::kFailed:
      return "failed";
  }
  return "?";
}

DeviceSession::DeviceSession(SessionOptions options) : options_(options) {
  if (options_.max_attempts < 1) options_.max_attempts = 1;
}

MessageId DeviceSession::pending_command() const {
  switch (state_) {
    case SessionState::kConfiguringOutput:
      return MessageId::kSetOutputConfiguration;
    case SessionState::kGoingToMeasurement:
      return MessageId::kGoToMeasurement;
    default:
      return MessageId::kGoToConfig;
  }
}

void DeviceSession::send(SessionState next, StampNs now_ns) {
  state_ = next;
  sent_at_ns_ = now_ns;
  const std::span<std::uint8_t> out{output_};
  switch (next) {
    case SessionState::kGoingToConfig:
      output_size_ = build_go_to_config(out);
      break;
    case SessionState::kConfiguringOutput:
      output_size_ = build_set_output_configuration(options_.output, out);
      break;
    case SessionState::kGoingToMeasurement:
      output_size_ = build_go_to_measurement(out);
      break;
    default:
      output_size_ = 0;
      return;
  }
  ++counters_.sends;
}

void DeviceSession::fail(std::string message) {
  state_ = SessionState::kFailed;
  output_size_ = 0;
  error_ = std::move(message);
}

void DeviceSession::start(StampNs now_ns) {
  error_.clear();
  last_device_error_.reset();
  acked_ = {};
  attempts_ = 1;
  send(SessionState::kGoingToConfig, now_ns);
}

bool DeviceSession::on_frame(const Frame& frame, StampNs now_ns) {
  const auto mid = static_cast<MessageId>(frame.message_id);
  if (mid == MessageId::kMtData2) {
    if (state_ == SessionState::kMeasuring) return true;
    ++counters_.ignored_frames;  // still streaming from before GoToConfig
    return false;
  }
  if (mid == MessageId::kWarning) {
    ++counters_.warnings;
    return false;
  }
  const bool waiting = state_ == SessionState::kGoingToConfig ||
                       state_ == SessionState::kConfiguringOutput ||
                       state_ == SessionState::kGoingToMeasurement;
  if (mid == MessageId::kError) {
    ++counters_.device_errors;
    last_device_error_ = parse_error(frame.payload);
    if (waiting) {
      const std::string what = last_device_error_.has_value() ? describe(*last_device_error_)
                                                              : "device error (empty payload)";
      fail(what + " in reply to " + message_name(static_cast<std::uint8_t>(pending_command())));
    }
    return false;
  }
  switch (state_) {
    case SessionState::kGoingToConfig:
      if (mid == MessageId::kGoToConfigAck) {
        attempts_ = 1;
        send(SessionState::kConfiguringOutput, now_ns);
        return false;
      }
      break;
    case SessionState::kConfiguringOutput:
      if (mid == MessageId::kOutputConfiguration) {
        if (!parse_output_configuration(frame.payload, acked_)) {
          fail("OutputConfiguration ack of " + std::to_string(frame.payload.size()) +
               " bytes is not a list of 4-byte entries");
          return false;
        }
        if (options_.require_exact_echo && !(acked_ == options_.output)) {
          char text[160];
          std::snprintf(text, sizeof(text),
                        "device acknowledged %zu output entries differing from the %zu requested "
                        "(first acked XDI 0x%04X)",
                        acked_.count, options_.output.count,
                        acked_.count > 0 ? acked_.entries[0].data_id : 0U);
          fail(text);
          return false;
        }
        attempts_ = 1;
        send(SessionState::kGoingToMeasurement, now_ns);
        return false;
      }
      break;
    case SessionState::kGoingToMeasurement:
      if (mid == MessageId::kGoToMeasurementAck) {
        state_ = SessionState::kMeasuring;
        output_size_ = 0;
        return false;
      }
      break;
    default:
      break;
  }
  ++counters_.ignored_frames;
  return false;
}

void DeviceSession::on_time(StampNs now_ns) {
  const bool waiting = state_ == SessionState::kGoingToConfig ||
                       state_ == SessionState::kConfiguringOutput ||
                       state_ == SessionState::kGoingToMeasurement;
  if (!waiting || now_ns - sent_at_ns_ < options_.ack_timeout_ns) return;
  ++counters_.timeouts;
  if (attempts_ >= options_.max_attempts) {
    const std::string command = message_name(static_cast<std::uint8_t>(pending_command()));
    fail("no ack to " + command + " within " + std::to_string(options_.ack_timeout_ns / 1'000'000) +
         " ms (" + std::to_string(attempts_) + (attempts_ == 1 ? " attempt)" : " attempts)"));
    return;
  }
  ++attempts_;
  ++counters_.retries;
  send(state_, now_ns);
}

}  // namespace liod::drivers::xsens
