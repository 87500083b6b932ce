#include "liod/simwire/hesai_wire.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace liod::simwire {
namespace {

namespace hs = drivers::hesai;

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kFullCircleCdeg = 36000.0;
constexpr long kFullCircleCdegInt = 36000;
constexpr std::uint8_t kDistanceUnitMm = 4;  // the XT32's (drivers/FORMATS.md §4)
constexpr double kMetresPerMm = 1e-3;
constexpr double kNsPerUs = 1000.0;
constexpr long long kMaxRawDistance = 0xFFFF;
constexpr std::size_t kBlocks = HesaiWireWriter::kColumnsPerPacket;
constexpr std::size_t kChannels = 32;
/// 1-sigma range noise of the simulated unit [m] (the XT32 data sheet's +-1 cm accuracy).
constexpr double kRangeSigmaM = 0.01;

bool parse_xt32_rate(std::string_view mode, double& hz) {
  if (mode.empty() || mode == "10" || mode == "600rpm") {
    hz = 10.0;
  } else if (mode == "5" || mode == "300rpm") {
    hz = 5.0;
  } else if (mode == "20" || mode == "1200rpm") {
    hz = 20.0;
  } else {
    return false;
  }
  return true;
}

}  // namespace

hs::Calibration xt32_calibration() {
  // The built-in XT32 tables always exist (default_angle_correction fails for other models only).
  auto c = hs::default_calibration(hs::Model::kPandarXT32);
  return c ? std::move(*c) : hs::Calibration{};
}

std::expected<sim::LidarModel, std::string> xt32_lidar_model(std::string_view mode) {
  double hz = 0.0;
  if (!parse_xt32_rate(mode, hz)) {
    return std::unexpected("lidar mode '" + std::string(mode) + "' for " +
                           std::string(kXt32ModelName) +
                           ": allowed 5, 10, 20 (Hz) or 300rpm, 600rpm, 1200rpm");
  }
  const hs::Calibration cal = xt32_calibration();
  const hs::PacketLayout& l = hs::layout(hs::Model::kPandarXT32);
  if (cal.angles.elevation_deg.size() != kChannels) {
    return std::unexpected(std::string("no built-in PandarXT32 calibration"));
  }
  sim::LidarModel m;
  m.name = std::string(kXt32ModelName);
  m.pattern = sim::LidarPattern::kSpinning;
  m.frame_rate_hz = hz;
  m.min_range_m = l.min_range_m;
  m.max_range_m = l.max_range_m;
  m.range_resolution_m = kDistanceUnitMm * kMetresPerMm;
  m.range_sigma_m = kRangeSigmaM;
  m.group_period_ns = l.column_period_ns;
  m.groups_per_sweep = 0;  // sweeps are cut at the azimuth wrap
  m.clockwise = true;
  m.beam_origin_offset_m = 0.0;
  const double rev_ns = 1e9 / hz;
  const double start_rad = kSweepStartAzimuthCdeg * 0.01 * kDeg;
  for (std::size_t c = 0; c < kChannels; ++c) {
    const auto fire_ns =
        static_cast<std::uint32_t>(std::llround(cal.firetimes.firetime_us[c] * kNsPerUs));
    // Simulator: theta = -head(t_column + fire) + offset (counter-clockwise from the internal +x);
    // the output frame's clockwise azimuth from +y is -theta. Decoder: azimuth = block azimuth +
    // correction. So offset = (rotation during the firetime) - (sweep start) - correction.
    const double rotation_rad = 2.0 * std::numbers::pi * static_cast<double>(fire_ns) / rev_ns;
    const double offset_rad = rotation_rad - start_rad - cal.angles.azimuth_offset_deg[c] * kDeg;
    m.beams.push_back(sim::Beam{cal.angles.elevation_deg[c] * kDeg, offset_rad, fire_ns});
  }
  m.ring_of_beam = cal.rings;
  // Internal +x (head angle 0) -> output +y (Hesai azimuth 0).
  m.T_output_internal = Eigen::Isometry3d::Identity();
  m.T_output_internal.linear() =
      Eigen::AngleAxisd(std::numbers::pi / 2.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return m;
}

std::string hesai_angle_csv(const hs::AngleCorrection& angles) {
  std::string out = "Channel,Elevation,Azimuth\n";
  char line[96];
  for (std::size_t c = 0; c < angles.elevation_deg.size(); ++c) {
    const double az = c < angles.azimuth_offset_deg.size() ? angles.azimuth_offset_deg[c] : 0.0;
    std::snprintf(line, sizeof(line), "%zu,%.6f,%.6f\n", c + 1, angles.elevation_deg[c], az);
    out += line;
  }
  return out;
}

std::string hesai_firetime_csv(const hs::FiretimeCorrection& firetimes) {
  std::string out = "Channel,fire time(us)\n";
  char line[64];
  for (std::size_t c = 0; c < firetimes.firetime_us.size(); ++c) {
    std::snprintf(line, sizeof(line), "%zu,%.6f\n", c + 1, firetimes.firetime_us[c]);
    out += line;
  }
  return out;
}

std::expected<HesaiWireWriter, std::string> HesaiWireWriter::create(const sim::ScanSimulator& lidar,
                                                                    UdpSink sink) {
  const sim::LidarModel& m = lidar.config().model;
  const hs::PacketLayout& l = hs::layout(hs::Model::kPandarXT32);
  if (m.name != kXt32ModelName) {
    return std::unexpected("--wire hesai needs --lidar " + std::string(kXt32ModelName) + ", not " +
                           m.name);
  }
  if (m.beams.size() != kChannels || m.groups_per_sweep != 0 ||
      m.group_period_ns != l.column_period_ns) {
    return std::unexpected("--wire hesai: the simulated " + m.name +
                           " is not the XT32's 32 channels every 50 us");
  }
  if (lidar.config().first_sweep_ns < 0) {
    return std::unexpected(std::string("--wire hesai: negative LiDAR time"));
  }
  return HesaiWireWriter(lidar, xt32_calibration(), std::move(sink));
}

HesaiWireWriter::HesaiWireWriter(const sim::ScanSimulator& lidar, hs::Calibration calibration,
                                 UdpSink sink)
    : lidar_(&lidar),
      calibration_(std::move(calibration)),
      sink_(std::move(sink)),
      bytes_(hs::kXt32PacketSize, 0) {
  packet_data_.return_mode = hs::ReturnMode::kStrongest;
  packet_data_.distance_unit_mm = kDistanceUnitMm;
  packet_data_.motor_rpm =
      static_cast<std::uint16_t>(std::lround(60.0 * lidar.config().model.frame_rate_hz));
}

double HesaiWireWriter::distance_unit_m() const {
  return kDistanceUnitMm * kMetresPerMm;
}

StampNs HesaiWireWriter::column_time_ns(std::uint64_t column) const {
  const double rel_ns = static_cast<double>(column) * lidar_->config().model.group_period_ns;
  return lidar_->config().first_sweep_ns + static_cast<StampNs>(std::llround(rel_ns));
}

std::expected<void, std::string> HesaiWireWriter::emit_packet() {
  const sim::LidarModel& m = lidar_->config().model;
  const double rev_ns = 1e9 / m.frame_rate_hz;
  const std::uint64_t c0 = packet_ * kBlocks;
  for (std::size_t b = 0; b < kBlocks; ++b) {
    const double rel_ns = static_cast<double>(c0 + b) * m.group_period_ns;
    const long cdeg = std::lround(kFullCircleCdeg * std::fmod(rel_ns, rev_ns) / rev_ns);
    packet_data_.blocks[b].azimuth_cdeg =
        static_cast<std::uint16_t>((cdeg + kSweepStartAzimuthCdeg) % kFullCircleCdegInt);
  }
  // The packet stamp is the start of its last column (hesai::point_offset_ns).
  const StampNs stamp_ns = column_time_ns(c0 + kBlocks - 1);
  packet_data_.stamp_ns = stamp_ns;
  packet_data_.sequence = static_cast<std::uint32_t>(packet_);
  if (!hs::encode_xt32_packet(packet_data_, bytes_)) {
    return std::unexpected("--wire hesai: packet " + std::to_string(packet_) +
                           " cannot be encoded (stamp " + std::to_string(stamp_ns) +
                           " ns outside the years 2000 - 2099?)");
  }
  const double last_fire_us = *std::max_element(calibration_.firetimes.firetime_us.begin(),
                                                calibration_.firetimes.firetime_us.end());
  const StampNs last_firing_ns = stamp_ns + std::llround(last_fire_us * kNsPerUs);
  if (!drop_packet(packet_)) {
    if (auto r = sink_(last_firing_ns + kCaptureLatencyNs, kDataPort, kDataPort, bytes_); !r) {
      return r;
    }
    ++data_packets_;
  }
  for (hs::Xt32EncodeBlock& b : packet_data_.blocks) {
    b.range_m.fill(0.0F);
    b.intensity.fill(0);
  }
  packet_has_returns_ = false;
  ++packet_;
  return {};
}

std::expected<void, std::string> HesaiWireWriter::add_sweep(
    std::size_t k, const std::vector<sim::RayReturn>& rays) {
  const double unit_m = distance_unit_m();
  for (const sim::RayReturn& r : rays) {
    const std::uint64_t target = r.group / kBlocks;
    if (target < packet_) {
      return std::unexpected("sweep " + std::to_string(k) +
                             ": a return of an already written packet (sweeps out of order)");
    }
    while (packet_ < target) {
      if (auto e = emit_packet(); !e) return e;
    }
    if (r.beam >= kChannels) {
      return std::unexpected("sweep " + std::to_string(k) + ": beam " + std::to_string(r.beam) +
                             " beyond the XT32's 32 channels");
    }
    const long long raw = std::llround(r.range_m / unit_m);
    if (raw <= 0 || raw > kMaxRawDistance) {
      ++clamped_;
      continue;
    }
    hs::Xt32EncodeBlock& block = packet_data_.blocks[r.group % kBlocks];
    block.range_m[r.beam] = static_cast<float>(static_cast<double>(raw) * unit_m);
    block.intensity[r.beam] =
        static_cast<std::uint8_t>(std::clamp(std::lround(r.intensity), 0L, 255L));
    packet_has_returns_ = true;
  }
  // Every packet whose columns all belong to sweeps up to k is complete.
  const sim::LidarModel& m = lidar_->config().model;
  const double rel_end =
      static_cast<double>(lidar_->sweep_start_ns(k + 1) - lidar_->config().first_sweep_ns);
  const auto c_end = static_cast<std::uint64_t>(std::ceil(rel_end / m.group_period_ns));
  while ((packet_ + 1) * kBlocks <= c_end) {
    if (auto e = emit_packet(); !e) return e;
  }
  return {};
}

std::expected<void, std::string> HesaiWireWriter::finish() {
  if (packet_has_returns_) return emit_packet();
  return {};
}

}  // namespace liod::simwire
