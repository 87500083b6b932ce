#include "imu_source.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <optional>

#include "host_clock.hpp"
#include "liod/core/clock_mapper.hpp"
#include "liod/core/imu_arrival_guard.hpp"
#include "liod/drivers/can/imu_assembler.hpp"
#include "liod/drivers/can/j1939.hpp"
#include "liod/drivers/can/socketcan.hpp"
#include "liod/drivers/xsens/device.hpp"
#include "liod/drivers/xsens/serial_transport.hpp"
#include "liod/drivers/xsens/usb_transport.hpp"
#include "liod/setup/sensor_setup.hpp"

namespace liod::app {
namespace {

std::string u64(const std::atomic<std::uint64_t>& a) {
  return std::to_string(a.load(std::memory_order_relaxed));
}

/// Mapper of a 10 kHz device clock (Xsens SampleTimeFine / CAN SampleTime); wrap_ticks 0 when
/// the caller unwraps.
std::expected<ClockMapper, std::string> device_clock(int rate_hz, std::uint64_t wrap_ticks) {
  ClockMapperConfig c;
  c.tick_ns = 100'000.0;
  c.wrap_ticks = wrap_ticks;
  if (rate_hz > 0) c.expected_period_ns = kNsPerSecond / rate_hz;
  auto m = ClockMapper::create(c);
  if (!m) return std::unexpected("clock mapper: " + m.error());
  return m;
}

// ---- The LiDAR's built-in IMU over UDP.
class LidarImuSource final : public ImuSource, private drivers::sensor::Sink {
 public:
  LidarImuSource(std::unique_ptr<drivers::sensor::LidarStream> stream, drivers::io::UdpReceiver rx,
                 ImuArrivalGuard guard, std::uint16_t port)
      : stream_(std::move(stream)), rx_(std::move(rx)), guard_(std::move(guard)), port_(port) {}

  [[nodiscard]] std::string describe() const override { return "UDP " + std::to_string(port_); }
  void poll(ImuRecordSink& sink) override {
    sink_ = &sink;
    // Everything received before `asked` is in the socket's queue by now: once delivered, the
    // watermark may pass it.
    const StampNs asked = realtime_ns();
    auto batch = rx_.receive(kUdpReceiveTimeoutMs);
    if (!batch) return;
    const StampNs delivered = delivered_up_to(*batch, asked, kUdpReceiveTimeoutMs);
    for (const drivers::io::UdpDatagram& d : *batch) {
      counters_.packets.fetch_add(1, std::memory_order_relaxed);
      counters_.last_packet_ns.store(steady_ns(), std::memory_order_relaxed);
      receive_ns_ = d.capture_ns;
      (void)stream_->push(d, *this);
    }
    sink.on_delivered(guard_.delivered_up_to(delivered));
    const ImuArrivalCounters& g = guard_.counters();
    counters_.placed.store(g.placed, std::memory_order_relaxed);
    counters_.unplaced.store(g.unplaced, std::memory_order_relaxed);
    counters_.rejected.store(g.rejected, std::memory_order_relaxed);
    malformed_.store(stream_->counters().malformed, std::memory_order_relaxed);
    kernel_drops_.store(rx_.counters().kernel_drops, std::memory_order_relaxed);
    counters_.filtered_source.store(rx_.counters().filtered_source, std::memory_order_relaxed);
  }
  [[nodiscard]] std::vector<std::pair<std::string, std::string>> diagnostics() const override {
    return {{"imu_kernel_drops", u64(kernel_drops_)},
            {"imu_filtered_source", u64(counters_.filtered_source)},
            {"imu_malformed", u64(malformed_)},
            {"imu_rejected", u64(counters_.rejected)}};
  }

 private:
  void on_scan(const LidarScan& /*scan*/, const drivers::sensor::SweepInfo& /*info*/) override {}
  /// The warm-up consensus, jump confirmation and clock model (imu_arrival_guard.hpp).
  void on_imu(const ImuSample& sample) override {
    for (const ImuRecord& r : guard_.push(sample, receive_ns_)) sink_->on_record(r);
  }

  std::unique_ptr<drivers::sensor::LidarStream> stream_;
  drivers::io::UdpReceiver rx_;
  ImuArrivalGuard guard_;
  std::uint16_t port_;
  ImuRecordSink* sink_ = nullptr;
  StampNs receive_ns_ = 0;
  std::atomic<std::uint64_t> malformed_{0};     ///< IMU datagrams the decoder rejected
  std::atomic<std::uint64_t> kernel_drops_{0};  ///< the receiver's count, for other threads
};

// ---- An Xsens MTi (serial or USB).
class XsensImuSource final : public ImuSource {
 public:
  XsensImuSource(std::unique_ptr<drivers::xsens::Transport> transport,
                 drivers::xsens::DeviceOptions options, ClockMapper clock)
      : transport_(std::move(transport)),
        clock_(std::move(clock)),
        device_(*transport_, options, &realtime_ns,
                [this](const drivers::xsens::XsensImuSample& s) { on_sample(s); }) {}

  [[nodiscard]] std::string describe() const override { return transport_->describe(); }
  void poll(ImuRecordSink& sink) override {
    sink_ = &sink;
    const std::uint64_t bytes_before = device_.counters().bytes_read;
    const std::uint64_t errors_before = errors();
    // Samples are stamped at the read that completes them: everything stamped before `asked`
    // is delivered when the step returns.
    const StampNs asked = realtime_ns();
    device_.step();
    sink.on_delivered(asked - 1);
    if (device_.counters().bytes_read != bytes_before) {
      counters_.packets.fetch_add(1, std::memory_order_relaxed);
      counters_.last_packet_ns.store(steady_ns(), std::memory_order_relaxed);
    }
    if (const std::uint64_t e = errors(); e != errors_before) {
      counters_.errors.store(e, std::memory_order_relaxed);
      set_error(device_.last_error());
    }
    const drivers::xsens::SampleStreamCounters& sc = device_.stream_counters();
    counters_.rejected.store(sc.duplicates + sc.non_monotonic + sc.clock_jumps + sc.no_time +
                                 sc.no_inertial + device_.counters().mtdata2_bad,
                             std::memory_order_relaxed);
    state_.store(static_cast<int>(device_.state()), std::memory_order_relaxed);
    configured_.store(device_.session().measuring(), std::memory_order_relaxed);
  }
  void close() override { device_.close(); }
  [[nodiscard]] std::vector<std::pair<std::string, std::string>> diagnostics() const override {
    const auto state = static_cast<drivers::xsens::DeviceState>(state_.load());
    return {{"imu_device_state", std::string(drivers::xsens::to_string(state))},
            {"imu_configured", configured_.load() ? "true" : "false"},
            {"imu_device_errors", u64(counters_.errors)},
            {"imu_placed", u64(counters_.placed)},
            {"imu_unplaced", u64(counters_.unplaced)},
            {"imu_rejected", u64(counters_.rejected)}};
  }

 private:
  [[nodiscard]] std::uint64_t errors() const {
    const drivers::xsens::DeviceCounters& c = device_.counters();
    return c.open_failures + c.disconnects + c.startup_failures;
  }
  void on_sample(const drivers::xsens::XsensImuSample& s) {
    // The stream unwraps SampleTimeFine within an epoch; a new epoch is a new device clock.
    if (s.clock_epoch != epoch_) {
      epoch_ = s.clock_epoch;
      clock_.reset();
    }
    const ClockMapResult m =
        clock_.map(static_cast<std::uint64_t>(s.device_ticks), s.host_receive_ns);
    if (!m.placed()) {
      counters_.unplaced.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    ImuRecord r;
    r.sample = s.imu;
    r.sample.stamp_ns = m.host_ns;
    r.received_ns = s.host_receive_ns;
    r.mapped = true;
    r.host_minus_sensor_ns = 0;  // the sample is on the host clock already
    counters_.placed.fetch_add(1, std::memory_order_relaxed);
    sink_->on_record(r);
  }

  std::unique_ptr<drivers::xsens::Transport> transport_;
  ClockMapper clock_;
  drivers::xsens::XsensDevice device_;
  ImuRecordSink* sink_ = nullptr;
  std::uint32_t epoch_ = 0;
  std::atomic<int> state_{0};
  std::atomic<bool> configured_{false};
};

// ---- A CAN IMU on SocketCAN.
class CanImuSource final : public ImuSource {
 public:
  CanImuSource(drivers::can::CanSocket socket, const drivers::can::CanImuAssemblerConfig& ac,
               ClockMapper clock, std::string what)
      : socket_(std::move(socket)),
        assembler_(ac),
        clock_(std::move(clock)),
        what_(std::move(what)) {}

  [[nodiscard]] std::string describe() const override { return what_; }
  void poll(ImuRecordSink& sink) override {
    // The queue is drained below: every frame the kernel stamped before `asked` is delivered.
    const StampNs asked = realtime_ns();
    auto r = socket_.receive(frame_, std::chrono::milliseconds(100));
    if (!r) {
      counters_.errors.fetch_add(1, std::memory_order_relaxed);
      set_error(r.error());
      return;
    }
    // Drain what is queued without waiting again.
    for (bool got = *r; got;) {
      counters_.packets.fetch_add(1, std::memory_order_relaxed);
      counters_.last_packet_ns.store(steady_ns(), std::memory_order_relaxed);
      handle(sink);
      auto more = socket_.receive(frame_, std::chrono::milliseconds(0));
      got = more && *more;
    }
    sink.on_delivered(asked - 1);
    const drivers::can::CanImuCounters& c = assembler_.counters();
    counters_.rejected.store(c.malformed + c.invalid_value + c.unstamped + c.non_monotonic,
                             std::memory_order_relaxed);
    bus_off_.store(socket_.counters().bus_off_events, std::memory_order_relaxed);
    bus_state_.store(static_cast<int>(socket_.bus_state()), std::memory_order_relaxed);
    kernel_drops_.store(socket_.counters().kernel_drops, std::memory_order_relaxed);
  }
  [[nodiscard]] std::vector<std::pair<std::string, std::string>> diagnostics() const override {
    const auto state = static_cast<drivers::can::CanBusState>(bus_state_.load());
    return {{"imu_can_bus_state", drivers::can::to_string(state)},
            {"imu_can_bus_off_events", u64(bus_off_)},
            {"imu_can_kernel_drops", u64(kernel_drops_)},
            {"imu_placed", u64(counters_.placed)},
            {"imu_unplaced", u64(counters_.unplaced)},
            {"imu_rejected", u64(counters_.rejected)}};
  }

 private:
  void handle(ImuRecordSink& sink) {
    if (frame_.error) return;  // the socket tracks the bus state
    const std::optional<drivers::can::CanImuSample> s = assembler_.push(frame_);
    if (!s) return;
    ImuRecord r;
    r.sample = s->imu;  // stamp: kernel receive time (CLOCK_REALTIME)
    r.received_ns = s->imu.stamp_ns;
    if (s->device_ticks_10khz) {
      const ClockMapResult m = clock_.map(*s->device_ticks_10khz, s->imu.stamp_ns);
      if (!m.placed()) {
        counters_.unplaced.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      r.sample.stamp_ns = m.host_ns;
    }
    r.mapped = true;
    counters_.placed.fetch_add(1, std::memory_order_relaxed);
    sink.on_record(r);
  }

  drivers::can::CanSocket socket_;
  drivers::can::CanImuAssembler assembler_;
  ClockMapper clock_;
  std::string what_;
  drivers::can::CanFrame frame_;
  std::atomic<std::uint64_t> bus_off_{0};
  std::atomic<std::uint64_t> kernel_drops_{0};
  std::atomic<int> bus_state_{0};
};

std::expected<std::unique_ptr<ImuSource>, std::string> make_xsens(const config::LiodConfig& cfg) {
  const config::ImuInputConfig& imu = cfg.imu;
  std::unique_ptr<drivers::xsens::Transport> transport;
  if (imu.source == config::ImuSource::kXsensSerial) {
    struct stat st {};
    if (::stat(imu.device.c_str(), &st) != 0) {
      return std::unexpected("imu.device '" + imu.device + "': " + std::strerror(errno) +
                             " (the serial port of the Xsens MTi, imu.source xsens_serial)");
    }
    transport = std::make_unique<drivers::xsens::SerialTransport>(
        drivers::xsens::SerialOptions{imu.device, imu.baud, 2});
  } else {
    transport = std::make_unique<drivers::xsens::UsbTransport>();
  }
  if (auto o = transport->open(); !o) {
    return std::unexpected(
        std::string(imu.source == config::ImuSource::kXsensSerial ? "imu.device" : "imu.source") +
        " (" + std::string(config::to_string(imu.source)) + "): " + o.error().message);
  }
  transport->close();  // the device loop opens it again and configures it
  drivers::xsens::DeviceOptions o;
  o.session.output =
      drivers::xsens::imu_output_configuration(static_cast<std::uint16_t>(imu.rate_hz));
  auto clock = device_clock(imu.rate_hz, 0);  // the sample stream unwraps SampleTimeFine
  if (!clock) return std::unexpected(clock.error());
  return std::make_unique<XsensImuSource>(std::move(transport), o, std::move(*clock));
}

std::expected<std::unique_ptr<ImuSource>, std::string> make_can(const config::LiodConfig& cfg) {
  const config::ImuInputConfig& imu = cfg.imu;
  const drivers::can::CanImuAssemblerConfig ac = setup::can_imu_assembler_config(imu);
  drivers::can::CanSocketOptions so;
  so.interface = imu.can_interface;
  std::string what = imu.can_interface + " (" + std::string(config::to_string(imu.can_protocol));
  switch (imu.can_protocol) {
    case config::CanProtocol::kJ1939: {
      const std::uint8_t sa = *ac.j1939_source_address;
      so.filters = {drivers::can::j1939_pgn_filter(drivers::can::kPgnAngularRate, sa),
                    drivers::can::j1939_pgn_filter(drivers::can::kPgnAcceleration, sa)};
      what += ", source address " + std::to_string(imu.can_source_address);
      break;
    }
    case config::CanProtocol::kXsens:
      for (const std::uint32_t id : ac.xsens_ids.ids) {
        so.filters.push_back(drivers::can::exact_filter(id, ac.xsens_ids.extended));
      }
      break;
  }
  what += ")";
  auto socket = drivers::can::CanSocket::open(so);
  if (!socket) {
    return std::unexpected("imu.can_interface '" + imu.can_interface +
                           "' (imu.source can): " + socket.error());
  }
  auto clock = device_clock(imu.rate_hz, 1ULL << 32U);
  if (!clock) return std::unexpected(clock.error());
  return std::make_unique<CanImuSource>(std::move(*socket), ac, std::move(*clock), what);
}

}  // namespace

std::expected<void, std::string> check_imu_config(const config::LiodConfig& cfg,
                                                  const drivers::sensor::LidarStream& lidar) {
  const config::ImuInputConfig& imu = cfg.imu;
  if (imu.source == config::ImuSource::kLidar) {
    if (lidar.ports().imu) return {};
    // The streams of the models with a built-in IMU leave its port unset when it is the data
    // port: the two streams cannot be told apart on one port.
    const drivers::sensor::Vendor v = lidar.model().vendor;
    if (v == drivers::sensor::Vendor::kOuster || v == drivers::sensor::Vendor::kLivox) {
      const std::string port = std::to_string(lidar.ports().lidar);
      return std::unexpected("lidar.port and lidar.imu_port are both UDP " + port +
                             " (after the defaults of lidar.model " + cfg.lidar.model +
                             "): the built-in IMU needs a port of its own");
    }
    return std::unexpected("imu.source is 'lidar' but lidar.model " + cfg.lidar.model +
                           " has no built-in IMU (use xsens_serial, xsens_usb or can)");
  }
  const drivers::sensor::Vendor v = lidar.model().vendor;
  if (v != drivers::sensor::Vendor::kVelodyne && v != drivers::sensor::Vendor::kHesai) {
    return std::unexpected("imu.source '" + std::string(config::to_string(imu.source)) +
                           "' with lidar.model " + cfg.lidar.model +
                           ": an external IMU is placed on the host clock, which only Velodyne "
                           "and Hesai sweeps are stamped on; use imu.source lidar");
  }
  if (imu.rate_hz <= 0 || imu.rate_hz > 2000) {
    return std::unexpected("imu.rate_hz " + std::to_string(imu.rate_hz) +
                           ": an IMU output rate is 1 ... 2000 Hz");
  }
  if (imu.source == config::ImuSource::kCan) {
    if (imu.can_protocol == config::CanProtocol::kJ1939 &&
        (imu.can_source_address < 0 || imu.can_source_address > 253)) {
      return std::unexpected("imu.can_source_address " + std::to_string(imu.can_source_address) +
                             ": a J1939 source address is 0 ... 253");
    }
  }
  return {};
}

std::expected<std::unique_ptr<ImuSource>, std::string> make_imu_source(
    const config::LiodConfig& cfg, const drivers::sensor::SensorSpec& spec,
    const drivers::sensor::LidarStream& lidar, const UdpOpener& open_udp) {
  if (auto c = check_imu_config(cfg, lidar); !c) return std::unexpected(c.error());
  if (cfg.imu.source == config::ImuSource::kLidar) {
    auto stream = drivers::sensor::make_lidar_stream(spec);
    if (!stream) return std::unexpected(stream.error());
    auto rx = open_udp(*lidar.ports().imu);
    if (!rx) return std::unexpected(rx.error());
    auto guard = ImuArrivalGuard::create();
    if (!guard) return std::unexpected(guard.error());
    return std::make_unique<LidarImuSource>(std::move(*stream), std::move(*rx), std::move(*guard),
                                            *lidar.ports().imu);
  }
  if (cfg.imu.source == config::ImuSource::kCan) return make_can(cfg);
  return make_xsens(cfg);
}

}  // namespace liod::app
