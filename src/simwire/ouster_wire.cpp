#include "liod/simwire/ouster_wire.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>

#include "liod/drivers/ouster/imu.hpp"

namespace liod::simwire {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kMToMm = 1000.0;
constexpr std::uint16_t kPacketTypeLidar = 1;
constexpr std::uint32_t kRangeMaxMm = (1U << 19U) - 1U;  // RNG19

Eigen::Matrix4d to_mm(const Eigen::Isometry3d& T) {
  Eigen::Matrix4d m = T.matrix();
  m.topRightCorner<3, 1>() *= kMToMm;
  return m;
}

nlohmann::json row_major(const Eigen::Matrix4d& m) {
  nlohmann::json a = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) a.push_back(m(r, c));
  }
  return a;
}

}  // namespace

std::expected<drivers::ouster::Metadata, std::string> ouster_metadata_for(
    const sim::LidarModel& model, const Eigen::Isometry3d& T_imu_lidar) {
  if (model.pattern != sim::LidarPattern::kSpinning || model.groups_per_sweep <= 0 ||
      model.beam_origin_offset_m <= 0.0) {
    return std::unexpected("--wire ouster needs an Ouster model (OS1-64, OS1-128), not " +
                           model.name);
  }
  drivers::ouster::Metadata m;
  m.prod_line = model.name == "OS1-128" ? "OS-1-128" : "OS-1-64";
  m.serial = 992'000'000'001ULL;
  m.init_id = 0x51D;  // any 24-bit value: packets carry it, the decoder checks it
  m.udp_profile_lidar = "RNG19_RFL8_SIG16_NIR16";
  m.udp_profile_imu = "LEGACY";
  m.fps = model.frame_rate_hz;
  m.columns_per_frame = model.groups_per_sweep;
  m.columns_per_packet = 16;
  m.pixels_per_column = static_cast<int>(model.beams.size());
  m.lidar_mode = std::to_string(m.columns_per_frame) + "x" +
                 std::to_string(static_cast<int>(std::lround(model.frame_rate_hz)));
  m.column_window = {0, m.columns_per_frame - 1};
  for (const sim::Beam& b : model.beams) {
    m.beam_altitude_angles_deg.push_back(b.elevation_rad * kRadToDeg);
    // Simulator: theta = theta_e + azimuth_offset; Ouster: theta = theta_e - beam_azimuth.
    const double az_deg = -b.azimuth_offset_rad * kRadToDeg;
    m.beam_azimuth_angles_deg.push_back(az_deg);
    // The staggering an image needs to line beams up (real units list the same figure).
    m.pixel_shift_by_row.push_back(
        static_cast<int>(std::lround(az_deg / 360.0 * m.columns_per_frame)));
  }
  m.lidar_origin_to_beam_origin_mm = model.beam_origin_offset_m * kMToMm;
  m.beam_to_lidar_transform = Eigen::Matrix4d::Identity();
  m.beam_to_lidar_transform(0, 3) = m.lidar_origin_to_beam_origin_mm;
  m.lidar_to_sensor_transform = to_mm(model.T_output_internal);
  m.imu_to_sensor_transform = to_mm(T_imu_lidar.inverse());
  m.firmware_major = 3;
  m.firmware_minor = 0;
  return m;
}

std::string ouster_metadata_json(const drivers::ouster::Metadata& meta) {
  nlohmann::json j;
  j["sensor_info"] = {{"prod_line", meta.prod_line},
                      {"prod_sn", std::to_string(meta.serial)},
                      {"initialization_id", meta.init_id},
                      {"image_rev", "ousteros-image-prod-aries-v3.0.1+liod-sim"},
                      {"build_rev", "v3.0.1"},
                      {"status", "RUNNING"}};
  j["config_params"] = {
      {"lidar_mode", meta.lidar_mode},           {"udp_port_lidar", meta.udp_port_lidar},
      {"udp_port_imu", meta.udp_port_imu},       {"udp_profile_lidar", meta.udp_profile_lidar},
      {"udp_profile_imu", meta.udp_profile_imu}, {"columns_per_packet", meta.columns_per_packet}};
  j["lidar_data_format"] = {{"columns_per_frame", meta.columns_per_frame},
                            {"columns_per_packet", meta.columns_per_packet},
                            {"pixels_per_column", meta.pixels_per_column},
                            {"pixel_shift_by_row", meta.pixel_shift_by_row},
                            {"column_window", meta.column_window},
                            {"udp_profile_lidar", meta.udp_profile_lidar},
                            {"udp_profile_imu", meta.udp_profile_imu},
                            {"header_type", meta.header_type},
                            {"fps", static_cast<int>(std::lround(meta.fps))}};
  j["beam_intrinsics"] = {{"beam_altitude_angles", meta.beam_altitude_angles_deg},
                          {"beam_azimuth_angles", meta.beam_azimuth_angles_deg},
                          {"lidar_origin_to_beam_origin_mm", meta.lidar_origin_to_beam_origin_mm},
                          {"beam_to_lidar_transform", row_major(meta.beam_to_lidar_transform)}};
  j["lidar_intrinsics"] = {
      {"lidar_to_sensor_transform", row_major(meta.lidar_to_sensor_transform)}};
  j["imu_intrinsics"] = {{"imu_to_sensor_transform", row_major(meta.imu_to_sensor_transform)}};
  j["imu_data_format"] = {{"imu_measurements_per_packet", meta.imu_measurements_per_packet}};
  j["ouster-sdk"] = {{"output_source", "liod-sim"}};
  return j.dump(2) + "\n";
}

std::expected<OusterWireWriter, std::string> OusterWireWriter::create(
    const drivers::ouster::Metadata& meta, std::vector<ImuSample> imu, PacketSink sink) {
  auto codec = drivers::ouster::LidarPacketCodec::create(meta);
  if (!codec) return std::unexpected("ouster packet codec: " + codec.error());
  return OusterWireWriter(meta, std::move(*codec), std::move(imu), std::move(sink));
}

OusterWireWriter::OusterWireWriter(drivers::ouster::Metadata meta,
                                   drivers::ouster::LidarPacketCodec codec,
                                   std::vector<ImuSample> imu, PacketSink sink)
    : meta_(std::move(meta)),
      codec_(std::move(codec)),
      packet_(codec_.make_packet()),
      buffer_(static_cast<std::size_t>(codec_.sizes().packet)),
      imu_(std::move(imu)),
      sink_(std::move(sink)) {
  const auto cells = static_cast<std::size_t>(meta_.columns_per_frame) *
                     static_cast<std::size_t>(meta_.pixels_per_column);
  column_time_ns_.resize(static_cast<std::size_t>(meta_.columns_per_frame));
  range_mm_.resize(cells);
  reflectivity_.resize(cells);
}

std::expected<void, std::string> OusterWireWriter::emit_imu_until(StampNs t_ns) {
  std::array<std::uint8_t, drivers::ouster::kLegacyImuPacketBytes> bytes{};
  while (next_imu_ < imu_.size() && imu_[next_imu_].stamp_ns <= t_ns) {
    const ImuSample& s = imu_[next_imu_++];
    if (!drivers::ouster::encode_legacy_imu(s, bytes)) {
      return std::unexpected(std::string("ouster IMU packet encoding failed"));
    }
    if (auto r = sink_(s.stamp_ns + kCaptureLatencyNs,
                       static_cast<std::uint16_t>(meta_.udp_port_imu), bytes);
        !r) {
      return r;
    }
    ++imu_packets_;
  }
  return {};
}

std::expected<void, std::string> OusterWireWriter::add_sweep(
    const sim::ScanSimulator& lidar, std::size_t k, const std::vector<sim::RayReturn>& rays) {
  const sim::LidarModel& model = lidar.config().model;
  const auto w = static_cast<std::uint64_t>(meta_.columns_per_frame);
  const auto h = static_cast<std::size_t>(meta_.pixels_per_column);
  const std::uint64_t g0 = static_cast<std::uint64_t>(k) * w;
  for (std::uint64_t m = 0; m < w; ++m) {
    const double rel_ns = static_cast<double>(g0 + m) * model.group_period_ns;
    column_time_ns_[m] = lidar.config().first_sweep_ns + static_cast<StampNs>(std::llround(rel_ns));
  }
  std::fill(range_mm_.begin(), range_mm_.end(), 0U);
  std::fill(reflectivity_.begin(), reflectivity_.end(), std::uint16_t{0});
  for (const sim::RayReturn& r : rays) {
    if (r.group < g0 || r.group >= g0 + w || r.beam >= h) {
      return std::unexpected("sweep " + std::to_string(k) +
                             ": a return outside the sweep's columns");
    }
    const std::size_t cell = static_cast<std::size_t>(r.group - g0) * h + r.beam;
    const double mm = std::round(r.range_m * kMToMm);
    range_mm_[cell] = mm <= 0.0 ? 0U : std::min(kRangeMaxMm, static_cast<std::uint32_t>(mm));
    reflectivity_[cell] = static_cast<std::uint16_t>(std::clamp(r.intensity, 0.0F, 255.0F));
  }
  const auto cpp = static_cast<std::uint64_t>(meta_.columns_per_packet);
  const auto frame_id = static_cast<std::uint32_t>(k & 0xFFFFU);
  for (std::uint64_t first = 0; first < w; first += cpp) {
    for (std::uint64_t c = 0; c < cpp; ++c) {
      const std::uint64_t m = first + c;
      drivers::ouster::ColumnHeader& col = packet_.columns[c];
      col.measurement_id = static_cast<std::uint16_t>(m);
      col.timestamp_ns = static_cast<std::uint64_t>(column_time_ns_[m]);
      col.valid = true;
      for (std::size_t row = 0; row < h; ++row) {
        const std::size_t src = static_cast<std::size_t>(m) * h + row;
        const std::size_t dst = static_cast<std::size_t>(c) * h + row;
        packet_.range_mm[dst] = range_mm_[src];
        packet_.reflectivity[dst] = reflectivity_[src];
      }
    }
    const StampNs last_column_ns = column_time_ns_[first + cpp - 1];
    if (auto r = emit_imu_until(last_column_ns); !r) return r;
    if (drop_packet((g0 + first) / cpp)) continue;
    packet_.frame_id = frame_id;
    packet_.init_id = meta_.init_id;
    packet_.serial = meta_.serial;
    packet_.packet_type = kPacketTypeLidar;
    if (!codec_.encode(packet_, buffer_)) {
      return std::unexpected(std::string("ouster lidar packet encoding failed"));
    }
    if (auto r = sink_(last_column_ns + kCaptureLatencyNs,
                       static_cast<std::uint16_t>(meta_.udp_port_lidar), buffer_);
        !r) {
      return r;
    }
    ++lidar_packets_;
  }
  return {};
}

std::expected<void, std::string> OusterWireWriter::finish() {
  return emit_imu_until(std::numeric_limits<StampNs>::max());
}

}  // namespace liod::simwire
