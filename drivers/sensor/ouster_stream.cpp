// Ouster OS0/OS1/OS2: lidar packets through ouster::FrameAssembler (one sweep per frame id), IMU
// packets (LEGACY or ACCEL32_GYRO32_NMEA) through ouster::decode_*_imu. Stamps: the packets' own
// column / IMU time stamps (the sensor's timestamp_mode clock).
#include <array>
#include <optional>
#include <utility>

#include "liod/drivers/ouster/frame_assembler.hpp"
#include "liod/drivers/ouster/imu.hpp"
#include "liod/drivers/ouster/metadata.hpp"
#include "streams.hpp"

namespace liod::drivers::sensor::detail {
namespace {

namespace os = liod::drivers::ouster;

enum class ImuFormat : std::uint8_t { kLegacy, kNmea };

DropReason reason_of(os::PacketStatus s) {
  switch (s) {
    case os::PacketStatus::kOk:
    case os::PacketStatus::kWrongSize:
      return DropReason::kWrongSize;
    case os::PacketStatus::kBadInitId:
    case os::PacketStatus::kBadSerial:
      return DropReason::kWrongSensor;
    case os::PacketStatus::kBadCrc:
      return DropReason::kBadCrc;
    case os::PacketStatus::kFrameIdMismatch:
      return DropReason::kInconsistent;
  }
  return DropReason::kWrongSize;
}

DropReason reason_of(os::ImuStatus s) {
  switch (s) {
    case os::ImuStatus::kOk:
    case os::ImuStatus::kWrongSize:
      return DropReason::kWrongSize;
    case os::ImuStatus::kBadCrc:
      return DropReason::kBadCrc;
    case os::ImuStatus::kNoValid:
      return DropReason::kNoValidData;
  }
  return DropReason::kWrongSize;
}

class OusterStream final : public LidarStream {
 public:
  OusterStream(const KnownModel& model, os::FrameAssembler assembler, StreamPorts ports,
               ImuFormat imu_format, int imu_measurements, bool imu_crc)
      : model_(model),
        assembler_(std::move(assembler)),
        ports_(ports),
        imu_format_(imu_format),
        imu_measurements_(imu_measurements),
        imu_crc_(imu_crc),
        imu_samples_(static_cast<std::size_t>(std::max(imu_measurements, 1))) {}

  [[nodiscard]] const KnownModel& model() const override { return model_; }
  [[nodiscard]] const StreamPorts& ports() const override { return ports_; }
  [[nodiscard]] const CommonCounters& counters() const override { return counters_; }

  PushResult push(const io::UdpDatagram& datagram, Sink& sink) override {
    if (datagram.destination_port == ports_.lidar) return push_lidar(datagram.payload, sink);
    if (ports_.imu && datagram.destination_port == *ports_.imu) {
      return push_imu(datagram.payload, sink);
    }
    return count_push(counters_, PushResult::kOtherPort);
  }

  void flush(Sink& sink) override {
    if (assembler_.flush(sweep_)) emit(sink, /*flushed=*/true);
  }

  [[nodiscard]] std::vector<Counter> stats() const override {
    std::vector<Counter> out;
    append_common(counters_, out);
    const os::AssemblerStats& s = assembler_.stats();
    out.push_back({"ouster.packets", s.packets});
    out.push_back({"ouster.bad_packets", s.bad_packets});
    out.push_back({"ouster.late_packets", s.late_packets});
    out.push_back({"ouster.reordered_packets", s.reordered_packets});
    out.push_back({"ouster.duplicate_columns", s.duplicate_columns});
    out.push_back({"ouster.lost_columns", s.lost_columns});
    out.push_back({"ouster.outside_window_columns", s.outside_window_columns});
    out.push_back({"ouster.sweeps", s.sweeps});
    out.push_back({"ouster.partial_sweeps", s.partial_sweeps});
    out.push_back({"ouster.imu_wrong_size",
                   imu_status_[static_cast<std::size_t>(os::ImuStatus::kWrongSize)]});
    out.push_back(
        {"ouster.imu_bad_crc", imu_status_[static_cast<std::size_t>(os::ImuStatus::kBadCrc)]});
    out.push_back(
        {"ouster.imu_no_valid", imu_status_[static_cast<std::size_t>(os::ImuStatus::kNoValid)]});
    return out;
  }

 private:
  PushResult push_lidar(Bytes payload, Sink& sink) {
    const os::AssemblerStats before = assembler_.stats();
    const bool finished = assembler_.add_packet(payload, sweep_);
    const os::AssemblerStats& after = assembler_.stats();
    // A packet of a newer frame may finish the previous sweep even when it is itself rejected.
    if (finished) emit(sink, /*flushed=*/false);
    if (after.bad_packets != before.bad_packets) {
      return count_drop(counters_, reason_of(assembler_.last_status()));
    }
    if (after.late_packets != before.late_packets) return count_drop(counters_, DropReason::kStale);
    return count_push(counters_, PushResult::kLidar);
  }

  PushResult push_imu(Bytes payload, Sink& sink) {
    os::ImuStatus status = os::ImuStatus::kOk;
    std::size_t count = 0;
    if (imu_format_ == ImuFormat::kLegacy) {
      status = os::decode_legacy_imu(payload, imu_samples_[0]);
      count = status == os::ImuStatus::kOk ? 1 : 0;
    } else {
      status = os::decode_nmea_imu(payload, imu_measurements_, imu_crc_, imu_samples_, count);
    }
    if (status != os::ImuStatus::kOk) {
      ++imu_status_[static_cast<std::size_t>(status)];
      return count_drop(counters_, reason_of(status));
    }
    for (std::size_t i = 0; i < count; ++i) {
      ++counters_.imu_samples;
      sink.on_imu(imu_samples_[i]);
    }
    return count_push(counters_, PushResult::kImu);
  }

  void emit(Sink& sink, bool flushed) {
    scan_.start_ns = sweep_.start_ns;
    scan_.end_ns = sweep_.end_ns;
    scan_.points.swap(sweep_.points);
    SweepEmitter(counters_, scan_, sink).emit(sweep_.complete && !flushed, sweep_.frame_id);
    scan_.points.swap(sweep_.points);
  }

  const KnownModel& model_;
  os::FrameAssembler assembler_;
  StreamPorts ports_;
  ImuFormat imu_format_;
  int imu_measurements_;
  bool imu_crc_;
  os::Sweep sweep_;
  LidarScan scan_;
  std::vector<ImuSample> imu_samples_;
  std::array<std::uint64_t, 4> imu_status_{};
  CommonCounters counters_;
};

}  // namespace

StreamResult make_ouster_stream(const KnownModel& model, const SensorSpec& spec) {
  if (auto ok = require_file(spec.metadata_path, "metadata", model.name); !ok) {
    return std::unexpected(ok.error());
  }
  auto meta = os::load_metadata(spec.metadata_path);
  if (!meta) return std::unexpected(meta.error());
  const std::string where = "metadata '" + spec.metadata_path + "'";
  // An explicit model is a check of the metadata; the error says which model the metadata names.
  const auto named = [&] {
    auto detected = detect_ouster_model(spec.metadata_path);
    return detected ? "; the metadata names " + std::string(detected->model->name) +
                          " (lidar.model: auto takes it from the metadata)"
                    : std::string{};
  };
  if (meta->pixels_per_column != model.beams) {
    return std::unexpected(where + ": pixels_per_column " +
                           std::to_string(meta->pixels_per_column) + " does not match sensor " +
                           std::string(model.name) + " (" + std::to_string(model.beams) +
                           " beams)" + named());
  }
  if (!meta->prod_line.empty()) {
    // "OS-1-64-U02" belongs to OS1-64; the product line must start with the model's name.
    if (!normalize_model_name(meta->prod_line).starts_with(normalize_model_name(model.name))) {
      return std::unexpected(where + ": prod_line '" + meta->prod_line +
                             "' does not match sensor " + std::string(model.name) + named());
    }
  }
  ImuFormat imu_format = ImuFormat::kLegacy;
  if (meta->udp_profile_imu == "ACCEL32_GYRO32_NMEA") {
    imu_format = ImuFormat::kNmea;
  } else if (meta->udp_profile_imu != "LEGACY") {
    return std::unexpected(where + ": udp_profile_imu '" + meta->udp_profile_imu +
                           "' is not supported (LEGACY, ACCEL32_GYRO32_NMEA)");
  }
  if (imu_format == ImuFormat::kNmea && meta->imu_measurements_per_packet < 1) {
    return std::unexpected(where + ": imu_measurements_per_packet " +
                           std::to_string(meta->imu_measurements_per_packet) + " < 1");
  }
  auto assembler = os::FrameAssembler::create(*meta);
  if (!assembler) return std::unexpected(where + ": " + assembler.error());
  const auto port_of = [&](std::optional<std::uint16_t> given, int from_meta,
                           const char* key) -> std::expected<std::uint16_t, std::string> {
    if (given) return *given;
    if (from_meta <= 0 || from_meta > 65535) {
      return std::unexpected(where + ": " + key + " " + std::to_string(from_meta) +
                             " is not a UDP port");
    }
    return static_cast<std::uint16_t>(from_meta);
  };
  auto lidar_port = port_of(spec.lidar_port, meta->udp_port_lidar, "udp_port_lidar");
  if (!lidar_port) return std::unexpected(lidar_port.error());
  auto imu_port = port_of(spec.imu_port, meta->udp_port_imu, "udp_port_imu");
  if (!imu_port) return std::unexpected(imu_port.error());
  StreamPorts ports;
  ports.lidar = *lidar_port;
  if (*imu_port != *lidar_port) ports.imu = *imu_port;
  const bool imu_crc = meta->header_type == "STANDARD" && meta->firmware_major >= 3;
  return std::make_unique<OusterStream>(model, std::move(*assembler), ports, imu_format,
                                        meta->imu_measurements_per_packet, imu_crc);
}

}  // namespace liod::drivers::sensor::detail
