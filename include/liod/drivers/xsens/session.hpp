#pragma once
/// @file session.hpp
/// Start-up of an MTi as a pure state machine: GoToConfig -> SetOutputConfiguration ->
/// GoToMeasurement, each waiting for its acknowledgement with a time-out and retries; device Error
/// messages end the start-up with the error named. Time is an input (now_ns on every call): the
/// session reads no clock and does no I/O; the bytes to send are taken from pending_output().
/// Not thread-safe: one session per device, used by its driver thread.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "liod/drivers/xsens/mtdata2.hpp"
#include "liod/drivers/xsens/xbus.hpp"
#include "liod/types/stamp.hpp"

namespace liod::drivers::xsens {

/// The output configuration of a LIO front end: PacketCounter and SampleTimeFine with every packet,
/// Acceleration and RateOfTurn at `rate_hz` in `precision`; optionally DeltaV/DeltaQ and
/// StatusWord (for the clip flags) at the same rate.
[[nodiscard]] OutputConfiguration imu_output_configuration(
    std::uint16_t rate_hz, Precision precision = Precision::kFloat32, bool with_increments = false,
    bool with_status_word = true);

struct SessionOptions {
  OutputConfiguration output = imu_output_configuration(400);
  StampNs ack_timeout_ns = 500'000'000;  ///< per attempt [ns]
  int max_attempts = 3;                  ///< sends of each command before giving up
  /// Require the OutputConfiguration ack to echo exactly the requested configuration.
  bool require_exact_echo = true;
};

enum class SessionState : std::uint8_t {
  kIdle,
  kGoingToConfig,       ///< GoToConfig sent, waiting for GoToConfigAck
  kConfiguringOutput,   ///< SetOutputConfiguration sent, waiting for OutputConfiguration
  kGoingToMeasurement,  ///< GoToMeasurement sent, waiting for GoToMeasurementAck
  kMeasuring,
  kFailed,
};
[[nodiscard]] std::string_view to_string(SessionState s);

struct SessionCounters {
  std::uint64_t sends = 0;  ///< commands written (including retries)
  std::uint64_t retries = 0;
  std::uint64_t timeouts = 0;  ///< attempts that ended without an ack
  std::uint64_t device_errors = 0;
  std::uint64_t warnings = 0;
  std::uint64_t ignored_frames = 0;  ///< frames not expected in the current state
};

class DeviceSession {
 public:
  explicit DeviceSession(SessionOptions options = {});

  /// Begins (or restarts) the start-up: queues GoToConfig.
  void start(StampNs now_ns);
  /// Feeds one received frame. Returns true when it is measurement data (MTData2 while
  /// measuring), which the caller decodes; acks and errors are consumed here.
  bool on_frame(const Frame& frame, StampNs now_ns);
  /// Advances time: re-sends on time-out, fails after max_attempts.
  void on_time(StampNs now_ns);

  /// Bytes to write to the device (empty when none); clear_output() after writing them.
  [[nodiscard]] Bytes pending_output() const { return {output_.data(), output_size_}; }
  void clear_output() { output_size_ = 0; }

  [[nodiscard]] SessionState state() const { return state_; }
  [[nodiscard]] bool measuring() const { return state_ == SessionState::kMeasuring; }
  [[nodiscard]] bool failed() const { return state_ == SessionState::kFailed; }
  /// Why the session failed, e.g. "no ack to SetOutputConfiguration within 500 ms (3 attempts)".
  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] const std::optional<DeviceError>& last_device_error() const {
    return last_device_error_;
  }
  /// The configuration the device acknowledged (valid once past kConfiguringOutput).
  [[nodiscard]] const OutputConfiguration& acknowledged_output() const { return acked_; }
  [[nodiscard]] const SessionCounters& counters() const { return counters_; }
  [[nodiscard]] const SessionOptions& options() const { return options_; }

 private:
  void send(SessionState next, StampNs now_ns);
  void fail(std::string message);
  [[nodiscard]] MessageId pending_command() const;

  SessionOptions options_;
  SessionState state_ = SessionState::kIdle;
  StampNs sent_at_ns_ = 0;
  int attempts_ = 0;
  std::array<std::uint8_t, 256> output_{};
  std::size_t output_size_ = 0;
  std::string error_;
  std::optional<DeviceError> last_device_error_;
  OutputConfiguration acked_;
  SessionCounters counters_;
};

}  // namespace liod::drivers::xsens
