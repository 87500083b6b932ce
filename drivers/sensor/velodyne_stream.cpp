// Velodyne VLP-16 / VLP-32C / HDL-32E: data packets through velodyne::ScanAssembler (sweeps cut
// at the azimuth wrap); position packets are parsed and counted. Stamps: the packets'
// "microseconds past the hour" with the hour taken from the capture / kernel receive time
// (velodyne::resolve_hour). The GPRMC time is deliberately not used for the hour: switching the
// reference when the first fix arrives would make the stamps jump whenever the host clock and
// GPS disagree by more than half an hour, and a jump backwards drops packets as reordered.
#include <array>
#include <cstdio>
#include <optional>
#include <utility>

#include "assembled_stream.hpp"
#include "liod/drivers/velodyne/velodyne.hpp"

namespace liod::drivers::sensor::detail {
namespace {

namespace vel = liod::drivers::velodyne;

std::string hex_byte(std::uint8_t b) {
  char buf[8];
  std::snprintf(buf, sizeof(buf), "0x%02X", static_cast<unsigned>(b));
  return buf;
}

/// Velodyne's part of the stream: the first sweep is partial (it starts wherever the stream
/// started), the first packet with another product's id is noticed once, position packets are
/// parsed and counted.
class VelodynePolicy : public AssemblerPolicy {
 public:
  using Assembler = vel::ScanAssembler;

  VelodynePolicy(const KnownModel& model, vel::Model model_id)
      : model_(&model), model_id_(model_id) {}

  static DropReason reason_of(vel::PacketStatus s) {
    switch (s) {
      case vel::PacketStatus::kOk:
      case vel::PacketStatus::kWrongSize:
        return DropReason::kWrongSize;
      case vel::PacketStatus::kBadBlockFlag:
        return DropReason::kBadBlockId;
      case vel::PacketStatus::kBadAzimuth:
        return DropReason::kBadAzimuth;
      case vel::PacketStatus::kBadTimestamp:
        return DropReason::kBadTimestamp;
      case vel::PacketStatus::kUnknownReturnMode:
        return DropReason::kUnknownReturnMode;
      case vel::PacketStatus::kWrongProduct:
        return DropReason::kWrongProduct;
      case vel::PacketStatus::kCalibrationMismatch:
        return DropReason::kCalibrationMismatch;
    }
    return DropReason::kWrongSize;
  }

  static constexpr std::array<StatField<vel::StreamStats>, 7> kStats{{
      {"velodyne.packets", &vel::StreamStats::packets},
      {"velodyne.malformed", &vel::StreamStats::malformed},
      {"velodyne.duplicates", &vel::StreamStats::duplicates},
      {"velodyne.reordered", &vel::StreamStats::reordered},
      {"velodyne.lost", &vel::StreamStats::lost},
      {"velodyne.sweeps", &vel::StreamStats::sweeps},
      {"velodyne.product_mismatch", &vel::StreamStats::product_mismatches},
  }};

  static void take(Assembler& assembler, SweepEmitter& out) {
    assembler.take_sweep(out.scan());
    // The first sweep starts wherever the stream started, so it is a partial revolution.
    out.emit(/*complete=*/out.emitted() > 0);
  }

  static void flush(Assembler& assembler, SweepEmitter& out) {
    if (assembler.flush(out.scan())) out.emit(/*complete=*/false);
  }

  void after_lidar(const Assembler& assembler, const Assembler::Status& status, Sink& sink) {
    // The first accepted packet with another product's id (the only one counted so far).
    if (status.verdict == PacketVerdict::kAccepted && assembler.last_info().product_mismatch &&
        assembler.stats().product_mismatches == 1) {
      warn_product(sink, assembler.last_info().product_id);
    }
  }

  std::optional<PushResult> push_other(const io::UdpDatagram& d, const StreamPorts& ports,
                                       CommonCounters& counters, Sink& /*sink*/) {
    if (!ports.position || d.destination_port != *ports.position) return std::nullopt;
    const vel::PositionStatus status = vel::parse_position_packet(d.payload, position_);
    if (status != vel::PositionStatus::kOk) {
      ++bad_position_packets_;
      return count_drop(counters, status == vel::PositionStatus::kWrongSize
                                      ? DropReason::kWrongSize
                                      : DropReason::kBadHeader);
    }
    ++position_packets_;
    if (position_.is_gprmc && position_.checksum_ok && vel::gprmc_time_ns(position_.nmea)) {
      ++gprmc_fixes_;
    }
    return count_push(counters, PushResult::kAuxiliary);
  }

  void append_stats(std::vector<Counter>& out) const {
    out.push_back({"velodyne.position_packets", position_packets_});
    out.push_back({"velodyne.gprmc_fixes", gprmc_fixes_});
    out.push_back({"velodyne.bad_position_packets", bad_position_packets_});
  }

 private:
  void warn_product(Sink& sink, std::uint8_t id) const {
    const std::string_view name = model_->name;
    const std::uint8_t own = vel::product_id(model_id_);
    const bool early_vlp16 =
        model_id_ == vel::Model::kVlp16 && id == vel::product_id(vel::Model::kHdl32e);
    sink.on_notice("configured " + std::string(name) + " (product id " + hex_byte(own) +
                   ") but the packets carry product id " + hex_byte(id) + " (" +
                   std::string(vel::product_name(id)) + "): decoding as " + std::string(name) +
                   (early_vlp16 ? " (early VLP-16 firmware writes 0x21)" : "") +
                   ", counted in velodyne.product_mismatch");
  }

  const KnownModel* model_;
  vel::Model model_id_;
  vel::PositionPacket position_;
  std::uint64_t position_packets_ = 0;
  std::uint64_t gprmc_fixes_ = 0;
  std::uint64_t bad_position_packets_ = 0;
};

std::optional<vel::Model> velodyne_model(std::string_view name) {
  if (name == "VLP-16") return vel::Model::kVlp16;
  if (name == "VLP-32C") return vel::Model::kVlp32c;
  if (name == "HDL-32E") return vel::Model::kHdl32e;
  return std::nullopt;
}

}  // namespace

StreamResult make_velodyne_stream(const KnownModel& model, const SensorSpec& spec) {
  const std::optional<vel::Model> m = velodyne_model(model.name);
  if (!m) return std::unexpected("sensor " + std::string(model.name) + ": no Velodyne decoder");
  vel::Calibration calibration = vel::default_calibration(*m);
  if (!spec.calibration_path.empty()) {
    if (auto ok = require_file(spec.calibration_path, "calibration", model.name); !ok) {
      return std::unexpected(ok.error());
    }
    auto loaded = vel::load_calibration_yaml(spec.calibration_path);
    if (!loaded) return std::unexpected(loaded.error());
    if (loaded->lasers.size() != static_cast<std::size_t>(model.beams)) {
      return std::unexpected(
          "calibration '" + spec.calibration_path + "': " + std::to_string(loaded->lasers.size()) +
          " lasers, but sensor " + std::string(model.name) + " has " + std::to_string(model.beams));
    }
    calibration = std::move(*loaded);
  }
  const StreamPorts ports = velodyne_ports(spec);
  vel::DecoderConfig config;
  config.model = *m;
  return std::make_unique<AssembledStream<VelodynePolicy>>(
      model, vel::ScanAssembler(vel::Decoder(config, std::move(calibration))), ports,
      VelodynePolicy(model, *m));
}

}  // namespace liod::drivers::sensor::detail
