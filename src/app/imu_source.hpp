#pragma once
/// @file imu_source.hpp
/// The daemon's IMU device sources, one thread each (the pipeline's IMU thread calls poll() in a
/// loop): the LiDAR's built-in IMU over UDP, an Xsens MTi on a serial port or native USB (device
/// set-up and re-plug by drivers/xsens XsensDevice), a CAN IMU on SocketCAN (kernel filters and
/// receive stamps, drivers/can). Every sample leaves with its time on the estimator's clock:
///   - built-in IMU: the sensor's own clock, with the host offset from the ClockMapper when it
///     could place the sample (mapped), else unmapped (the estimator still uses it; the publisher
///     withholds host stamps for it); a sample the mapper refuses (a repeated or earlier stamp,
///     or one inconsistent with its arrival: a corrupted packet) is dropped and counted
///     (rejected);
///   - external IMUs: the host clock (CLOCK_REALTIME), which is the LiDAR's clock for Velodyne and
///     Hesai. Device time (Xsens SampleTimeFine, Xsens CAN SampleTime) goes through the ClockMapper
///     with the host receive time; J1939 samples take the kernel receive stamp. A sample the mapper
///     cannot place is dropped and counted, never passed on with a wrong stamp.
/// Thread-safety: poll() and the sink run on the source's thread; counters() and last_error()
/// may be read from any thread.

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <expected>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "host_clock.hpp"
#include "liod/config/config.hpp"
#include "liod/core/imu_arrival_guard.hpp"
#include "liod/drivers/io/udp_receiver.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/stamp.hpp"

namespace liod::app {

/// The samples a source delivers: liod::ImuRecord (liod/core/imu_arrival_guard.hpp).
using liod::ImuRecord;

/// Where a source delivers its samples (on the source's thread; must not block).
class ImuRecordSink {
 public:
  virtual ~ImuRecordSink() = default;
  virtual void on_record(const ImuRecord& record) = 0;
  /// Every sample received (received_ns) at or before `received_ns` has been delivered: the
  /// stream's watermark for taking the two streams in arrival order (arrival_order.hpp). Called
  /// at the end of each poll.
  virtual void on_delivered(StampNs received_ns) = 0;
};

/// Counters of a source, written by its thread, readable from any thread.
struct ImuSourceCounters {
  std::atomic<std::uint64_t> packets{0};   ///< datagrams / reads with bytes / CAN frames
  std::atomic<std::uint64_t> placed{0};    ///< samples placed on the host clock
  std::atomic<std::uint64_t> unplaced{0};  ///< samples the clock mapper could not place
  std::atomic<std::uint64_t> rejected{0};  ///< decoder / stream / assembler / clock rejects
  std::atomic<std::uint64_t> errors{0};    ///< device errors (open failures, unplug, bus-off)
  /// Datagrams from another sender than lidar.source_address (UDP sources).
  std::atomic<std::uint64_t> filtered_source{0};
  std::atomic<HostMonoNs> last_packet_ns{0};  ///< steady clock of the last packet [ns]
};

class ImuSource {
 public:
  virtual ~ImuSource() = default;
  /// "UDP 7503", "serial /dev/ttyUSB0 @ 921600", "can0 (j1939, source address 128)".
  [[nodiscard]] virtual std::string describe() const = 0;
  /// One bounded iteration (waits at most ~100 ms for data); samples go to `sink`.
  virtual void poll(ImuRecordSink& sink) = 0;
  /// Closes the device (shutdown).
  virtual void close() {}
  /// Name/value pairs for /diagnostics (any thread; takes a lock, not for the hot path).
  [[nodiscard]] virtual std::vector<std::pair<std::string, std::string>> diagnostics() const = 0;

  [[nodiscard]] const ImuSourceCounters& counters() const { return counters_; }
  /// The last device error ("" when none), any thread.
  [[nodiscard]] std::string last_error() const {
    const std::lock_guard lock(error_mutex_);
    return last_error_;
  }

 protected:
  void set_error(const std::string& e) {
    const std::lock_guard lock(error_mutex_);
    last_error_ = e;
  }
  ImuSourceCounters counters_;

 private:
  mutable std::mutex error_mutex_;
  std::string last_error_;
};

/// The watermark of a UDP stream after one receive that began at `asked` (CLOCK_REALTIME) with
/// a time-out of `timeout_ms`: a batch delivers everything up to its last datagram (datagrams
/// queue in receive order); a receive that returned nothing after waiting out its time-out found
/// the queue empty until about now, so everything received up to now, less
/// kReceiveStampMarginNs (the kernel stamps a datagram a little before it queues it), is
/// delivered; one that returned nothing at once (every datagram filtered out) tells nothing new.
inline constexpr StampNs kReceiveStampMarginNs = 2'000'000;
/// How long a UDP device thread (the LiDAR's, the built-in IMU's) waits in one receive [ms]: the
/// bound on how far its watermark lags the clock while its device is silent, and its stop latency.
inline constexpr int kUdpReceiveTimeoutMs = 20;
inline HostRealNs delivered_up_to(std::span<const drivers::io::UdpDatagram> batch, HostRealNs asked,
                                  int timeout_ms) {
  if (!batch.empty()) return batch.back().capture_ns;
  const HostRealNs now = realtime_ns();
  const bool waited = now - asked >= static_cast<StampNs>(timeout_ms) * 1'000'000 - 1'000'000;
  return waited ? now - kReceiveStampMarginNs : asked - 1;
}

/// Opens the UDP receiver of a port (the pipeline's socket options); errors name the keys.
using UdpOpener =
    std::function<std::expected<drivers::io::UdpReceiver, std::string>(std::uint16_t port)>;

/// Checks the imu section against the LiDAR without touching a device (liod --check-config and
/// make_imu_source): the source name, the protocol / address / rate values, and that an external
/// IMU comes with a LiDAR stamped on the host clock. Errors name the key and its value.
std::expected<void, std::string> check_imu_config(const config::LiodConfig& cfg,
                                                  const drivers::sensor::LidarStream& lidar);

/// The source imu.source names: lidar | xsens_serial | xsens_usb | can. Opens the device once to
/// check it is there (errors name the key: imu.device, imu.can_interface, ...); an external IMU
/// needs a LiDAR whose stamps are on the host clock (Velodyne, Hesai).
std::expected<std::unique_ptr<ImuSource>, std::string> make_imu_source(
    const config::LiodConfig& cfg, const drivers::sensor::SensorSpec& spec,
    const drivers::sensor::LidarStream& lidar, const UdpOpener& open_udp);

}  // namespace liod::app
