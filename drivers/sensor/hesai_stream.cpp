// Hesai PandarXT32 / XT16 / Pandar64 / Pandar40P / PandarQT64: data packets through
// hesai::ScanAssembler (per-channel cut at 0 deg). Stamps: the packets' own UTC date/time fields.
// Calibration: the unit's angle correction CSV (built-in nominal angles for XT32 / XT16), the
// firetime CSV or the built-in firetimes.
#include <array>
#include <utility>

#include "assembled_stream.hpp"
#include "liod/drivers/hesai/hesai.hpp"

namespace liod::drivers::sensor::detail {
namespace {

namespace hs = liod::drivers::hesai;

/// Hesai's part of the stream: a sweep is complete unless the assembler marked it partial; a
/// flush may leave the channels already past the cut for a second one.
struct HesaiPolicy : AssemblerPolicy {
  using Assembler = hs::ScanAssembler;

  static DropReason reason_of(hs::PacketStatus s) {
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

  static constexpr std::array<StatField<hs::StreamStats>, 7> kStats{{
      {"hesai.packets", &hs::StreamStats::packets},
      {"hesai.malformed", &hs::StreamStats::malformed},
      {"hesai.duplicates", &hs::StreamStats::duplicates},
      {"hesai.reordered", &hs::StreamStats::reordered},
      {"hesai.lost", &hs::StreamStats::lost},
      {"hesai.sweeps", &hs::StreamStats::sweeps},
      {"hesai.partial_sweeps", &hs::StreamStats::partial_sweeps},
  }};

  static void take(Assembler& assembler, SweepEmitter& out) {
    assembler.take_sweep(out.scan());
    out.emit(!assembler.sweep_partial());
  }

  static void flush(Assembler& assembler, SweepEmitter& out) {
    while (assembler.flush(out.scan())) out.emit(/*complete=*/false);
  }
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
  ports.lidar = spec.lidar_port.value_or(kVelodyneHesaiDataPort);
  return std::make_unique<AssembledStream<HesaiPolicy>>(
      model, hs::ScanAssembler(hs::Decoder(config, std::move(*calibration))), ports);
}

}  // namespace liod::drivers::sensor::detail
