// Hesai PandarXT32 / XT16 / Pandar64 / Pandar40P / PandarQT64: data packets through
// hesai::ScanAssembler (per-channel cut at 0 deg). Stamps: the packets' own UTC date/time fields.
// Calibration: the unit's angle correction CSV (built-in nominal angles for XT32 / XT16), the
// firetime CSV or the built-in firetimes.
#include <utility>

#include "liod/drivers/hesai/hesai.hpp"
#include "streams.hpp"

namespace liod::drivers::sensor::detail {
namespace {

namespace hs = liod::drivers::hesai;

constexpr std::uint16_t kDataPort = 2368;

DropReason reason_of(hs::PacketStatus s) {
  switch (s) {
    case hs::PacketStatus::kOk:
    case hs::PacketStatus::kWrongSize:
      return DropReason::kWrongSize;
    case hs::PacketStatus::kBadStartOfPacket:
    case hs::PacketStatus::kBadBlockFlag:
      return DropReason::kBadBlockId;
    case hs::PacketStatus::kBadHeader:
      return DropReason::kBadHeader;
    case hs::PacketStatus::kBadAzimuth:
      return DropReason::kBadAzimuth;
    case hs::PacketStatus::kUnknownReturnMode:
      return DropReason::kUnknownReturnMode;
    case hs::PacketStatus::kBadTimestamp:
      return DropReason::kBadTimestamp;
    case hs::PacketStatus::kCalibrationMismatch:
      return DropReason::kCalibrationMismatch;
  }
  return DropReason::kWrongSize;
}

class HesaiStream final : public LidarStream {
 public:
  HesaiStream(const KnownModel& model, hs::ScanAssembler assembler, StreamPorts ports)
      : model_(model), assembler_(std::move(assembler)), ports_(ports) {}

  [[nodiscard]] const KnownModel& model() const override { return model_; }
  [[nodiscard]] const StreamPorts& ports() const override { return ports_; }
  [[nodiscard]] const CommonCounters& counters() const override { return counters_; }

  PushResult push(const io::UdpDatagram& datagram, Sink& sink) override {
    if (datagram.destination_port != ports_.lidar) {
      return count_push(counters_, PushResult::kOtherPort);
    }
    const hs::ScanAssembler::Status status = assembler_.push(datagram.payload, datagram.capture_ns);
    if (status.sweep_ready) {
      assembler_.take_sweep(scan_);
      emit(sink, !assembler_.sweep_partial());
    }
    return count_lidar(counters_, status, &reason_of);
  }

  void flush(Sink& sink) override {
    // A flush may leave the channels already past the cut for a second one.
    while (assembler_.flush(scan_)) emit(sink, /*complete=*/false);
  }

  [[nodiscard]] std::vector<Counter> stats() const override {
    std::vector<Counter> out;
    append_common(counters_, out);
    const hs::StreamStats& s = assembler_.stats();
    out.push_back({"hesai.packets", s.packets});
    out.push_back({"hesai.malformed", s.malformed});
    out.push_back({"hesai.duplicates", s.duplicates});
    out.push_back({"hesai.reordered", s.reordered});
    out.push_back({"hesai.lost", s.lost});
    out.push_back({"hesai.sweeps", s.sweeps});
    out.push_back({"hesai.partial_sweeps", s.partial_sweeps});
    return out;
  }

 private:
  void emit(Sink& sink, bool complete) {
    SweepInfo info;
    info.index = counters_.sweeps;
    info.complete = complete;
    count_sweep(counters_, scan_, info);
    sink.on_scan(scan_, info);
  }

  const KnownModel& model_;
  hs::ScanAssembler assembler_;
  StreamPorts ports_;
  LidarScan scan_;
  CommonCounters counters_;
};

}  // namespace

StreamResult make_hesai_stream(const KnownModel& model, const SensorSpec& spec) {
  auto m = hs::parse_model(model.name);
  if (!m) return std::unexpected(m.error());
  if (!spec.metadata_path.empty()) {
    return std::unexpected("sensor " + std::string(model.name) +
                           " takes a calibration (angle correction CSV), not metadata");
  }
  if (!spec.calibration_path.empty()) {
    if (auto ok = require_file(spec.calibration_path, "calibration", model.name); !ok) {
      return std::unexpected(ok.error());
    }
  }
  std::expected<hs::AngleCorrection, std::string> angles =
      spec.calibration_path.empty() ? hs::default_angle_correction(*m)
                                    : hs::load_angle_csv(spec.calibration_path);
  if (!angles) return std::unexpected(angles.error());
  hs::FiretimeCorrection firetimes = hs::default_firetime_correction(*m);
  if (!spec.firetime_path.empty()) {
    if (auto ok = require_file(spec.firetime_path, "firetime", model.name); !ok) {
      return std::unexpected(ok.error());
    }
    auto loaded = hs::load_firetime_csv(spec.firetime_path);
    if (!loaded) return std::unexpected(loaded.error());
    firetimes = std::move(*loaded);
  }
  auto calibration = hs::make_calibration(*m, std::move(*angles), std::move(firetimes));
  if (!calibration) {
    const std::string file = spec.calibration_path.empty() ? "built-in" : spec.calibration_path;
    return std::unexpected("calibration '" + file + "': " + calibration.error());
  }
  hs::DecoderConfig config;
  config.model = *m;
  StreamPorts ports;
  ports.lidar = spec.lidar_port.value_or(kDataPort);
  return std::make_unique<HesaiStream>(
      model, hs::ScanAssembler(hs::Decoder(config, std::move(*calibration))), ports);
}

}  // namespace liod::drivers::sensor::detail
