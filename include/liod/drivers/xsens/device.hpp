#pragma once
/// @file device.hpp
/// One MTi: a Transport, the Xbus parser, the start-up session and the sample stream tied
/// together. step() does one bounded iteration (open when due, write commands, read once with a
/// time-out, dispatch frames, handle ack time-outs); on a transport error or a failed start-up the
/// device is closed and re-opened after `reopen_interval_ns` (USB re-plug, serial adapter back),
/// without restarting the process. The host clock is a callable given by the owner (the receive
/// stamp is taken right after each read); the protocol pieces inside read no clock.
/// Not thread-safe: owned by one driver thread; the sink is called on that thread.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "liod/drivers/xsens/sample_stream.hpp"
#include "liod/drivers/xsens/session.hpp"
#include "liod/drivers/xsens/transport.hpp"
#include "liod/drivers/xsens/xbus.hpp"

namespace liod::drivers::xsens {

struct DeviceOptions {
  SessionOptions session;
  /// nominal_rate_hz 0 = take the Acceleration rate of session.output.
  SampleStreamOptions stream;
  StampNs reopen_interval_ns = 1'000'000'000;
  int read_timeout_ms = 20;
  int write_timeout_ms = 100;
  std::size_t read_chunk_bytes = 512;
  std::size_t max_payload_bytes = 2048;
};

enum class DeviceState : std::uint8_t {
  kClosed,     ///< not open; the next open is tried at next_open_ns()
  kStarting,   ///< open, start-up session running
  kMeasuring,  ///< streaming samples
};
[[nodiscard]] std::string_view to_string(DeviceState s);

struct DeviceCounters {
  std::uint64_t opens = 0;
  std::uint64_t open_failures = 0;
  std::uint64_t disconnects = 0;       ///< transport errors while open (unplug, hang-up)
  std::uint64_t startup_failures = 0;  ///< sessions that failed (time-out, device error)
  std::uint64_t bytes_read = 0;
  std::uint64_t mtdata2 = 0;      ///< MTData2 messages while measuring
  std::uint64_t mtdata2_bad = 0;  ///< MTData2 payloads that did not decode (truncated items)
  std::uint64_t samples = 0;      ///< samples handed to the sink
};

class XsensDevice {
 public:
  using Clock = std::function<StampNs()>;
  using SampleSink = std::function<void(const XsensImuSample&)>;

  XsensDevice(Transport& transport, DeviceOptions options, Clock host_clock, SampleSink sink);

  void step();
  /// Closes the transport (e.g. before shutting down); the next step() re-opens when due.
  void close();

  [[nodiscard]] DeviceState state() const { return state_; }
  /// The last error: open failure, transport error or session failure ("" when none yet).
  [[nodiscard]] const std::string& last_error() const { return last_error_; }
  [[nodiscard]] StampNs next_open_ns() const { return next_open_ns_; }
  [[nodiscard]] const DeviceCounters& counters() const { return counters_; }
  [[nodiscard]] const ParserCounters& parser_counters() const { return parser_.counters(); }
  [[nodiscard]] const SampleStreamCounters& stream_counters() const { return stream_.counters(); }
  [[nodiscard]] const DeviceSession& session() const { return session_; }

 private:
  void lose(const std::string& why, StampNs now_ns, bool disconnect);
  bool flush_output();
  void on_frame(const Frame& frame, StampNs receive_ns);

  Transport& transport_;
  DeviceOptions options_;
  Clock clock_;
  SampleSink sink_;
  XbusParser parser_;
  DeviceSession session_;
  SampleStream stream_;
  MtData2 packet_;
  std::vector<std::uint8_t> read_buffer_;
  DeviceState state_ = DeviceState::kClosed;
  StampNs next_open_ns_ = 0;
  std::string last_error_;
  DeviceCounters counters_;
};

}  // namespace liod::drivers::xsens
