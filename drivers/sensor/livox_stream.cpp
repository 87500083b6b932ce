// Livox Mid-360 (SDK2): point packets through livox::ScanAssembler (10 Hz windows of the sensor
// clock), IMU packets through livox::decode_imu. Stamps: the packets' own timestamps (PTP / GPS
// time or the free-running clock, as time_type says). No calibration file.
#include <array>

#include "assembled_stream.hpp"
#include "liod/drivers/livox/livox.hpp"

namespace liod::drivers::sensor::detail {
namespace {

namespace lx = liod::drivers::livox;

/// Livox's part of the stream: a sweep is complete unless the assembler marked it partial; one
/// packet can complete two sweeps (a time jump right before a window boundary) and a flush can
/// leave more, so both take everything waiting; IMU packets are decoded into samples.
class LivoxPolicy : public AssemblerPolicy {
 public:
  using Assembler = lx::ScanAssembler;

  explicit LivoxPolicy(lx::DecoderConfig decoder) : decoder_(decoder) {}

  static DropReason reason_of(lx::PacketStatus s) {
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

  static constexpr std::array<StatField<lx::StreamStats>, 14> kStats{{
      {"livox.packets", &lx::StreamStats::packets},
      {"livox.malformed", &lx::StreamStats::malformed},
      {"livox.bad_crc", &lx::StreamStats::bad_crc},
      {"livox.duplicates", &lx::StreamStats::duplicates},
      {"livox.reordered", &lx::StreamStats::reordered},
      {"livox.lost", &lx::StreamStats::lost},
      {"livox.counter_resets", &lx::StreamStats::counter_resets},
      {"livox.time_jumps", &lx::StreamStats::time_jumps},
      {"livox.zero_points", &lx::StreamStats::zero_points},
      {"livox.tag_rejected", &lx::StreamStats::tag_rejected},
      {"livox.out_of_window", &lx::StreamStats::out_of_window},
      {"livox.sweeps", &lx::StreamStats::sweeps},
      {"livox.partial_sweeps", &lx::StreamStats::partial_sweeps},
      {"livox.sweeps_overwritten", &lx::StreamStats::sweeps_overwritten},
  }};

  static void take(Assembler& assembler, SweepEmitter& out) {
    lx::SweepInfo info;
    while (assembler.has_sweep()) {
      assembler.take_sweep(out.scan(), &info);
      out.emit(!info.partial);
    }
  }

  static void flush(Assembler& assembler, SweepEmitter& out) {
    if (!assembler.flush(out.scan())) return;
    out.emit(/*complete=*/false);
    while (assembler.has_sweep()) {
      assembler.take_sweep(out.scan());
      out.emit(/*complete=*/false);
    }
  }

  std::optional<PushResult> push_other(const io::UdpDatagram& d, const StreamPorts& ports,
                                       CommonCounters& counters, Sink& sink) {
    if (!ports.imu || d.destination_port != *ports.imu) return std::nullopt;
    const lx::PacketStatus status = lx::decode_imu(d.payload, decoder_, imu_);
    if (status != lx::PacketStatus::kOk) {
      ++bad_imu_packets_;
      return count_drop(counters, reason_of(status));
    }
    ++counters.imu_samples;
    sink.on_imu(imu_);
    return count_push(counters, PushResult::kImu);
  }

  void append_stats(std::vector<Counter>& out) const {
    out.push_back({"livox.bad_imu_packets", bad_imu_packets_});
  }

 private:
  lx::DecoderConfig decoder_;
  ImuSample imu_;
  std::uint64_t bad_imu_packets_ = 0;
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
  const lx::ScanAssemblerConfig config;
  return std::make_unique<AssembledStream<LivoxPolicy>>(model, lx::ScanAssembler(config), ports,
                                                        LivoxPolicy(config.decoder));
}

}  // namespace liod::drivers::sensor::detail
