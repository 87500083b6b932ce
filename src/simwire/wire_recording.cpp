/// @file wire_recording.cpp
/// One wire-format recording: the vendor writer behind a pcap, sweeps reordered into sweep order.

#include "liod/simwire/wire_recording.hpp"

#include <fstream>
#include <utility>

#include "liod/drivers/livox/livox.hpp"
#include "liod/drivers/velodyne/velodyne.hpp"

namespace liod::simwire {

namespace {

constexpr const char* kHesaiAngleFile = "hesai_angle_correction.csv";
constexpr const char* kHesaiFiretimeFile = "hesai_firetime_correction.csv";
constexpr const char* kVelodyneCalibrationFile = "velodyne_calibration.yaml";
constexpr const char* kOusterMetadataFile = "ouster_metadata.json";

WireRecordingError bad_argument(std::string message) {
  return WireRecordingError{.bad_argument = true, .message = std::move(message)};
}

WireRecordingError write_error(std::string message) {
  return WireRecordingError{.bad_argument = false, .message = std::move(message)};
}

}  // namespace

bool parse_wire_format(std::string_view name, WireFormat& format) {
  static constexpr std::pair<std::string_view, WireFormat> kNames[] = {
      {"none", WireFormat::kNone},
      {"ouster", WireFormat::kOuster},
      {"velodyne", WireFormat::kVelodyne},
      {"livox", WireFormat::kLivox},
      {"hesai", WireFormat::kHesai}};
  for (const auto& [n, f] : kNames) {
    if (n == name) {
      format = f;
      return true;
    }
  }
  return false;
}

std::expected<std::unique_ptr<WireRecording>, WireRecordingError> WireRecording::create(
    WireFormat format, const std::filesystem::path& dir, const sim::ScanSimulator& lidar,
    const std::vector<ImuSample>& imu, const Eigen::Isometry3d& T_imu_lidar) {
  std::unique_ptr<WireRecording> recording(new WireRecording(dir, lidar));
  if (auto r = recording->open(format, imu, T_imu_lidar); !r) return std::unexpected(r.error());
  return recording;
}

WireRecording::WireRecording(const std::filesystem::path& dir, const sim::ScanSimulator& lidar)
    : dir_(dir), lidar_(lidar) {}

WireRecording::~WireRecording() = default;

std::expected<void, WireRecordingError> WireRecording::open(WireFormat format,
                                                            const std::vector<ImuSample>& imu,
                                                            const Eigen::Isometry3d& T_imu_lidar) {
  const UdpSink udp_sink = [this](StampNs capture_ns, std::uint16_t source_port,
                                  std::uint16_t destination_port,
                                  std::span<const std::uint8_t> bytes) {
    return write_udp(capture_ns, source_port, destination_port, bytes);
  };
  if (format == WireFormat::kVelodyne) {
    auto w = VelodyneWireWriter::create(lidar_, udp_sink);
    if (!w) return std::unexpected(bad_argument(w.error()));
    if (calibration_differs(w->calibration(), drivers::velodyne::default_calibration(w->model()))) {
      velodyne_calibration_file_ = kVelodyneCalibrationFile;
      auto r =
          write_side_file(velodyne_calibration_file_, velodyne_calibration_yaml(w->calibration()));
      if (!r) return r;
    }
    if (auto r = open_pcap("velodyne.pcap"); !r) return r;
    velodyne_.emplace(std::move(*w));
  }
  if (format == WireFormat::kLivox) {
    auto w = LivoxWireWriter::create(lidar_, imu, udp_sink);
    if (!w) return std::unexpected(bad_argument(w.error()));
    if (auto r = open_pcap("livox.pcap"); !r) return r;
    livox_ = std::move(*w);
  }
  if (format == WireFormat::kHesai) {
    auto w = HesaiWireWriter::create(lidar_, udp_sink);
    if (!w) return std::unexpected(bad_argument(w.error()));
    if (auto r = write_side_file(kHesaiAngleFile, hesai_angle_csv(w->calibration().angles)); !r) {
      return r;
    }
    auto r = write_side_file(kHesaiFiretimeFile, hesai_firetime_csv(w->calibration().firetimes));
    if (!r) return r;
    if (r = open_pcap("hesai.pcap"); !r) return r;
    hesai_.emplace(std::move(*w));
  }
  if (format == WireFormat::kOuster) {
    auto meta = ouster_metadata_for(lidar_.config().model, T_imu_lidar);
    if (!meta) return std::unexpected(bad_argument(meta.error()));
    if (auto r = write_side_file(kOusterMetadataFile, ouster_metadata_json(*meta)); !r) return r;
    if (auto r = open_pcap("ouster.pcap"); !r) return r;
    PacketSink sink = [this](StampNs capture_ns, std::uint16_t port,
                             std::span<const std::uint8_t> bytes) {
      return write_udp(capture_ns, port, port, bytes);
    };
    auto w = OusterWireWriter::create(*meta, imu, std::move(sink));
    if (!w) return std::unexpected(write_error(w.error()));
    ouster_.emplace(std::move(*w));
  }
  return {};
}

std::expected<void, WireRecordingError> WireRecording::open_pcap(const std::string& name) {
  auto p = drivers::io::PcapWriter::create((dir_ / name).string());
  if (!p) return std::unexpected(write_error(p.error()));
  pcap_.emplace(std::move(*p));
  return {};
}

std::expected<void, WireRecordingError> WireRecording::write_side_file(const std::string& name,
                                                                       const std::string& text) {
  std::ofstream f(dir_ / name);
  f << text;
  if (!f) return std::unexpected(write_error((dir_ / name).string() + ": write failed"));
  return {};
}

std::expected<void, std::string> WireRecording::write_udp(StampNs capture_ns,
                                                          std::uint16_t source_port,
                                                          std::uint16_t destination_port,
                                                          std::span<const std::uint8_t> bytes) {
  drivers::io::UdpDatagram d;
  d.capture_ns = capture_ns;
  d.source = drivers::io::IpAddress::v4(192, 168, 1, 10);
  d.source_port = source_port;
  d.destination = drivers::io::IpAddress::v4(192, 168, 1, 1);
  d.destination_port = destination_port;
  d.payload = bytes;
  return pcap_->write(d);
}

bool WireRecording::needs_rays() const {
  return ouster_ || velodyne_ || hesai_;
}

std::expected<void, std::string> WireRecording::add_sweep(std::size_t k, LidarScan scan,
                                                          std::vector<sim::RayReturn> rays) {
  PendingSweep& p = pending_[k];
  p.rays = std::move(rays);
  if (livox_) p.scan = std::move(scan);
  std::expected<void, std::string> first;
  for (auto it = pending_.find(next_); it != pending_.end(); it = pending_.find(next_)) {
    std::expected<void, std::string> r;
    if (ouster_) r = ouster_->add_sweep(lidar_, next_, it->second.rays);
    if (velodyne_) r = velodyne_->add_sweep(next_, it->second.rays);
    if (hesai_) r = hesai_->add_sweep(next_, it->second.rays);
    if (livox_) r = livox_->add_sweep(it->second.scan);
    if (!r && first) first = std::unexpected(r.error());
    pending_.erase(it);
    ++next_;
  }
  return first;
}

std::expected<void, std::string> WireRecording::finish() {
  std::expected<void, std::string> r;
  if (ouster_) r = ouster_->finish();
  if (velodyne_) r = velodyne_->finish();
  if (hesai_) r = hesai_->finish();
  if (livox_) r = livox_->finish();
  if (r) r = pcap_->close();
  return r;
}

void WireRecording::set_packet_loss(const sim::PacketLoss* loss) {
  packet_loss_ = loss != nullptr;
  if (ouster_) ouster_->set_packet_loss(loss);
  if (velodyne_) velodyne_->set_packet_loss(loss);
  if (hesai_) hesai_->set_packet_loss(loss);
  if (livox_) livox_->set_packet_loss(loss);
}

std::size_t WireRecording::lost_packets() const {
  if (ouster_) return ouster_->lost_packets();
  if (velodyne_) return velodyne_->lost_packets();
  if (hesai_) return hesai_->lost_packets();
  if (livox_) return livox_->lost_packets();
  return 0;
}

void WireRecording::describe(nlohmann::json& j) const {
  if (ouster_) {
    j["files"]["wire_pcap"] = "ouster.pcap";
    j["files"]["wire_metadata"] = kOusterMetadataFile;
    j["wire"] = {{"format", "ouster"},
                 {"lidar_packets", ouster_->lidar_packets()},
                 {"imu_packets", ouster_->imu_packets()},
                 {"capture_latency_ns", OusterWireWriter::kCaptureLatencyNs}};
  }
  if (velodyne_) {
    j["files"]["wire_pcap"] = "velodyne.pcap";
    if (!velodyne_calibration_file_.empty()) {
      j["files"]["wire_calibration"] = velodyne_calibration_file_;
    }
    j["wire"] = {{"format", "velodyne"},
                 {"return_mode", "strongest"},
                 {"data_port", VelodyneWireWriter::kDataPort},
                 {"position_port", VelodyneWireWriter::kPositionPort},
                 {"data_packets", velodyne_->data_packets()},
                 {"position_packets", velodyne_->position_packets()},
                 {"unencodable_returns", velodyne_->clamped_returns()},
                 {"distance_resolution_m", velodyne_->calibration().distance_resolution_m},
                 {"calibration", velodyne_calibration_file_.empty() ? std::string("built-in")
                                                                    : velodyne_calibration_file_},
                 {"capture_latency_ns", VelodyneWireWriter::kCaptureLatencyNs}};
  }
  if (hesai_) {
    j["files"]["wire_pcap"] = "hesai.pcap";
    j["files"]["wire_calibration"] = kHesaiAngleFile;
    j["files"]["wire_firetime"] = kHesaiFiretimeFile;
    j["wire"] = {{"format", "hesai"},
                 {"model", std::string(kXt32ModelName)},
                 {"return_mode", "strongest"},
                 {"data_port", HesaiWireWriter::kDataPort},
                 {"data_packets", hesai_->data_packets()},
                 {"unencodable_returns", hesai_->clamped_returns()},
                 {"distance_resolution_m", hesai_->distance_unit_m()},
                 {"calibration", "built-in PandarXT32 tables (written as the two CSVs)"},
                 {"capture_latency_ns", HesaiWireWriter::kCaptureLatencyNs}};
  }
  if (livox_) {
    j["files"]["wire_pcap"] = "livox.pcap";
    j["wire"] = {{"format", "livox"},
                 {"data_type", "cartesian_high"},
                 {"time_type", "ptp"},
                 {"point_port", drivers::livox::kHostPointPort},
                 {"imu_port", drivers::livox::kHostImuPort},
                 {"point_packets", livox_->point_packets()},
                 {"imu_packets", livox_->imu_packets()},
                 {"retimed_points", livox_->encoder_stats().retimed},
                 {"clamped_points", livox_->encoder_stats().clamped},
                 {"capture_latency_ns", LivoxWireWriter::kCaptureLatencyNs}};
  }
  if (packet_loss_) j["wire"]["lost_packets"] = lost_packets();
}

}  // namespace liod::simwire
