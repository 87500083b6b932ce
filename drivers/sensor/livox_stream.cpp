// Livox Mid-360 (SDK2): point packets through livox::ScanAssembler (10 Hz windows of the sensor
// clock), IMU packets through livox::decode_imu. Stamps: the packets' own timestamps (PTP / GPS
// time or the free-running clock, as time_type says). No calibration file.
#include <utility>

#include "liod/drivers/livox/livox.hpp"
#include "streams.hpp"

namespace liod::drivers::sensor::detail {
namespace {

namespace lx = liod::drivers::livox;

DropReason reason_of(lx::PacketStatus s) {
  switch (s) {
    case lx::PacketStatus::kOk:
    case lx::PacketStatus::kTooShort:
    case lx::PacketStatus::kBadLength:
      return DropReason::kWrongSize;
    case lx::PacketStatus::kUnknownDataType:
    case lx::PacketStatus::kWrongDataType:
      return DropReason::kWrongDataType;
    case lx::PacketStatus::kBadCrc:
      return DropReason::kBadCrc;
    case lx::PacketStatus::kBadTimestamp:
      return DropReason::kBadTimestamp;
    case lx::PacketStatus::kBadTimeInterval:
      return DropReason::kInconsistent;
    case lx::PacketStatus::kNonFinite:
      return DropReason::kNoValidData;
  }
  return DropReason::kWrongSize;
}

/// Takes every completed sweep out of `assembler`: one per push(), or, where the assembler can
/// hold several (has_sweep(), a time jump right before a window boundary), all of them.
template <typename Assembler, typename Emit>
void take_completed(Assembler& assembler, LidarScan& scan, Emit&& emit) {
  lx::SweepInfo info;
  assembler.take_sweep(scan, &info);
  emit(!info.partial);
  if constexpr (requires { assembler.has_sweep(); }) {
    while (assembler.has_sweep()) {
      assembler.take_sweep(scan, &info);
      emit(!info.partial);
    }
  }
}

/// Emits what flush() returns and, where the assembler can hold several sweeps, the rest.
template <typename Assembler, typename Emit>
void flush_all(Assembler& assembler, LidarScan& scan, Emit&& emit) {
  lx::SweepInfo info;
  if (!assembler.flush(scan, &info)) return;
  emit(false);
  if constexpr (requires { assembler.has_sweep(); }) {
    while (assembler.has_sweep()) {
      assembler.take_sweep(scan, &info);
      emit(false);
    }
  }
}

class LivoxStream final : public LidarStream {
 public:
  LivoxStream(const KnownModel& model, lx::ScanAssemblerConfig config, StreamPorts ports)
      : model_(model), decoder_(config.decoder), assembler_(config), ports_(ports) {}

  [[nodiscard]] const KnownModel& model() const override { return model_; }
  [[nodiscard]] const StreamPorts& ports() const override { return ports_; }
  [[nodiscard]] const CommonCounters& counters() const override { return counters_; }

  PushResult push(const io::UdpDatagram& datagram, Sink& sink) override {
    if (datagram.destination_port == ports_.lidar) return push_points(datagram, sink);
    if (ports_.imu && datagram.destination_port == *ports_.imu) {
      const lx::PacketStatus status = lx::decode_imu(datagram.payload, decoder_, imu_);
      if (status != lx::PacketStatus::kOk) {
        ++bad_imu_packets_;
        return count_drop(counters_, reason_of(status));
      }
      ++counters_.imu_samples;
      sink.on_imu(imu_);
      return count_push(counters_, PushResult::kImu);
    }
    return count_push(counters_, PushResult::kOtherPort);
  }

  void flush(Sink& sink) override {
    flush_all(assembler_, scan_, [&](bool complete) { emit(sink, complete); });
  }

  [[nodiscard]] std::vector<Counter> stats() const override {
    std::vector<Counter> out;
    append_common(counters_, out);
    const lx::StreamStats& s = assembler_.stats();
    out.push_back({"livox.packets", s.packets});
    out.push_back({"livox.malformed", s.malformed});
    out.push_back({"livox.bad_crc", s.bad_crc});
    out.push_back({"livox.duplicates", s.duplicates});
    out.push_back({"livox.reordered", s.reordered});
    out.push_back({"livox.lost", s.lost});
    out.push_back({"livox.counter_resets", s.counter_resets});
    out.push_back({"livox.time_jumps", s.time_jumps});
    out.push_back({"livox.zero_points", s.zero_points});
    out.push_back({"livox.tag_rejected", s.tag_rejected});
    out.push_back({"livox.out_of_window", s.out_of_window});
    out.push_back({"livox.sweeps", s.sweeps});
    out.push_back({"livox.partial_sweeps", s.partial_sweeps});
    out.push_back({"livox.sweeps_overwritten", s.sweeps_overwritten});
    out.push_back({"livox.bad_imu_packets", bad_imu_packets_});
    return out;
  }

 private:
  PushResult push_points(const io::UdpDatagram& d, Sink& sink) {
    const lx::ScanAssembler::Status status = assembler_.push(d.payload, d.capture_ns);
    if (status.sweep_ready) {
      take_completed(assembler_, scan_, [&](bool complete) { emit(sink, complete); });
    }
    // With CrcPolicy::kEnforce a CRC mismatch rejects the packet (malformed, kBadCrc); kCount
    // (the default) keeps it.
    return count_lidar(counters_, status, &reason_of);
  }

  void emit(Sink& sink, bool complete) {
    SweepInfo info;
    info.index = counters_.sweeps;
    info.complete = complete;
    count_sweep(counters_, scan_, info);
    sink.on_scan(scan_, info);
  }

  const KnownModel& model_;
  lx::DecoderConfig decoder_;
  lx::ScanAssembler assembler_;
  StreamPorts ports_;
  LidarScan scan_;
  ImuSample imu_;
  std::uint64_t bad_imu_packets_ = 0;
  CommonCounters counters_;
};

}  // namespace

StreamResult make_livox_stream(const KnownModel& model, const SensorSpec& spec) {
  if (!spec.calibration_path.empty() || !spec.metadata_path.empty()) {
    return std::unexpected("sensor " + std::string(model.name) +
                           " takes no metadata or calibration file");
  }
  StreamPorts ports;
  ports.lidar = spec.lidar_port.value_or(lx::kHostPointPort);
  const std::uint16_t imu_port = spec.imu_port.value_or(lx::kHostImuPort);
  if (imu_port != ports.lidar) ports.imu = imu_port;
  return std::make_unique<LivoxStream>(model, lx::ScanAssemblerConfig{}, ports);
}

}  // namespace liod::drivers::sensor::detail
