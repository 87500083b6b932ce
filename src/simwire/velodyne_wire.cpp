#include "liod/simwire/velodyne_wire.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace liod::simwire {
namespace {

namespace vel = drivers::velodyne;

constexpr double kFullCircleCdeg = 36000.0;
constexpr std::size_t kBlockStride = 100;
constexpr std::size_t kBlockDataOffset = 4;
constexpr std::size_t kSlotStride = 3;
constexpr std::size_t kTimestampOffset = 1200;
constexpr std::size_t kReturnModeOffset = 1204;
constexpr std::size_t kProductIdOffset = 1205;
constexpr std::uint16_t kBlockFlag = 0xEEFF;
constexpr std::uint64_t kUsPerHour = 3'600'000'000ULL;
constexpr std::uint32_t kVlp16LasersPerSequence = 16;
constexpr std::uint32_t kMaxRawDistance = 0xFFFF;
// Position packet (drivers/FORMATS.md §1.8).
constexpr std::size_t kTopTemperatureOffset = 187;
constexpr std::size_t kBottomTemperatureOffset = 188;
constexpr std::size_t kCalibrationTemperatureOffset = 189;
constexpr std::size_t kPositionTimestampOffset = 198;
constexpr std::size_t kPpsOffset = 202;
constexpr std::size_t kPowerUpTemperatureOffset = 205;
constexpr std::size_t kNmeaOffset = 206;
constexpr std::uint8_t kTopTemperatureC = 46;
constexpr std::uint8_t kBottomTemperatureC = 41;
constexpr std::uint8_t kCalibrationTemperatureC = 43;
constexpr std::uint8_t kPowerUpTemperatureC = 25;
/// Position packets leave this long after the last firing of the data packet they follow [ns].
constexpr StampNs kPositionDelayNs = 50'000;
constexpr double kCalibrationTolerance = 1e-9;

void store_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v & 0xFFU);
  p[1] = static_cast<std::uint8_t>(v >> 8U);
}

void store_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFU);
}

std::uint32_t us_past_hour(StampNs t_ns) {
  const auto us = static_cast<std::uint64_t>((t_ns + 500) / 1000);  // nearest microsecond
  return static_cast<std::uint32_t>(us % kUsPerHour);
}

/// "$GPRMC,...*CS\r\n" for the whole UTC second `utc_s` (a fixed position, at rest).
std::string gprmc_sentence(std::int64_t utc_s) {
  const std::chrono::sys_seconds t{std::chrono::seconds{utc_s}};
  const auto day = std::chrono::floor<std::chrono::days>(t);
  const std::chrono::year_month_day ymd{day};
  const std::chrono::hh_mm_ss hms{t - day};
  char body[96];
  std::snprintf(body, sizeof(body),
                "GPRMC,%02d%02d%02d.00,A,4807.0380,N,01131.0000,E,000.0,000.0,%02u%02u%02d,000.0,E",
                static_cast<int>(hms.hours().count()), static_cast<int>(hms.minutes().count()),
                static_cast<int>(hms.seconds().count()), static_cast<unsigned>(ymd.day()),
                static_cast<unsigned>(ymd.month()), static_cast<int>(ymd.year()) % 100);
  std::uint8_t x = 0;
  for (const char* c = body; *c != '\0'; ++c) x ^= static_cast<std::uint8_t>(*c);
  char out[112];
  std::snprintf(out, sizeof(out), "$%s*%02X\r\n", body, static_cast<unsigned>(x));
  return out;
}

}  // namespace

std::expected<vel::Model, std::string> velodyne_model_for(const sim::LidarModel& model) {
  if (model.name == "VLP-16") return vel::Model::kVlp16;
  if (model.name == "VLP-32C") return vel::Model::kVlp32c;
  if (model.name == "HDL-32E") return vel::Model::kHdl32e;
  return std::unexpected("--wire velodyne needs a Velodyne model (VLP-16, VLP-32C, HDL-32E), not " +
                         model.name);
}

vel::Calibration velodyne_calibration_for(const sim::LidarModel& model, vel::Model velodyne) {
  vel::Calibration c;
  c.distance_resolution_m = vel::default_calibration(velodyne).distance_resolution_m;
  c.lasers.resize(model.beams.size());
  for (std::size_t i = 0; i < model.beams.size(); ++i) {
    vel::LaserCalibration& l = c.lasers[i];
    l.laser_id = static_cast<int>(i);
    l.vert_correction_rad = model.beams[i].elevation_rad;
    // Simulator: theta = -head + azimuth_offset; decoder: alpha' = alpha - rot_correction with
    // alpha = head (clockwise) and theta = -alpha'.
    l.rot_correction_rad = model.beams[i].azimuth_offset_rad;
    l.ring = model.ring_of_beam[i];
  }
  return c;
}

bool calibration_differs(const vel::Calibration& a, const vel::Calibration& b) {
  if (a.lasers.size() != b.lasers.size() ||
      std::abs(a.distance_resolution_m - b.distance_resolution_m) > kCalibrationTolerance) {
    return true;
  }
  for (std::size_t i = 0; i < a.lasers.size(); ++i) {
    const vel::LaserCalibration& x = a.lasers[i];
    const vel::LaserCalibration& y = b.lasers[i];
    for (const double d :
         {x.rot_correction_rad - y.rot_correction_rad,
          x.vert_correction_rad - y.vert_correction_rad, x.dist_correction_m - y.dist_correction_m,
          x.vert_offset_m - y.vert_offset_m, x.horiz_offset_m - y.horiz_offset_m}) {
      if (std::abs(d) > kCalibrationTolerance) return true;
    }
  }
  return false;
}

std::string velodyne_calibration_yaml(const vel::Calibration& calibration) {
  std::string out =
      "# Written by liod-sim: the calibration of the simulated unit (ros-drivers "
      "format; angles in rad, lengths in m).\nlasers:\n";
  char line[512];
  for (const vel::LaserCalibration& l : calibration.lasers) {
    std::snprintf(line, sizeof(line),
                  "  - {dist_correction: %.17g, dist_correction_x: 0.0, dist_correction_y: 0.0, "
                  "focal_distance: 0.0, focal_slope: 0.0, horiz_offset_correction: %.17g, "
                  "laser_id: %d, rot_correction: %.17g, vert_correction: %.17g, "
                  "vert_offset_correction: %.17g}\n",
                  l.dist_correction_m, l.horiz_offset_m, l.laser_id, l.rot_correction_rad,
                  l.vert_correction_rad, l.vert_offset_m);
    out += line;
  }
  std::snprintf(line, sizeof(line), "num_lasers: %zu\ndistance_resolution: %.17g\n",
                calibration.lasers.size(), calibration.distance_resolution_m);
  out += line;
  return out;
}

std::expected<VelodyneWireWriter, std::string> VelodyneWireWriter::create(
    const sim::ScanSimulator& lidar, UdpSink sink) {
  const sim::LidarModel& m = lidar.config().model;
  auto model = velodyne_model_for(m);
  if (!model) return std::unexpected(model.error());
  const std::size_t slots_needed =
      *model == vel::Model::kVlp16 ? kVlp16LasersPerSequence : vel::kSlotsPerBlock;
  if (m.beams.size() != slots_needed || m.groups_per_sweep != 0 || m.group_period_ns <= 0.0) {
    return std::unexpected("--wire velodyne: the simulator's " + m.name + " has " +
                           std::to_string(m.beams.size()) + " beams, the packet " +
                           std::to_string(slots_needed) + " lasers per firing sequence");
  }
  return VelodyneWireWriter(lidar, *model, velodyne_calibration_for(m, *model), std::move(sink));
}

VelodyneWireWriter::VelodyneWireWriter(const sim::ScanSimulator& lidar, vel::Model model,
                                       vel::Calibration calibration, UdpSink sink)
    : lidar_(&lidar),
      model_(model),
      calibration_(std::move(calibration)),
      sink_(std::move(sink)),
      bytes_(vel::kDataPacketSize, 0),
      position_bytes_(vel::kPositionPacketSize, 0) {
  groups_per_block_ = model_ == vel::Model::kVlp16 ? 2 : 1;
  groups_per_packet_ = groups_per_block_ * static_cast<std::uint64_t>(vel::kBlocksPerPacket);
}

StampNs VelodyneWireWriter::group_time_ns(std::uint64_t group) const {
  const double rel_ns = static_cast<double>(group) * lidar_->config().model.group_period_ns;
  return lidar_->config().first_sweep_ns + static_cast<StampNs>(std::llround(rel_ns));
}

std::expected<void, std::string> VelodyneWireWriter::emit_packet() {
  const sim::LidarModel& m = lidar_->config().model;
  const double rev_ns = 1e9 / m.frame_rate_hz;
  const std::uint64_t g0 = packet_ * groups_per_packet_;
  const StampNs t0 = group_time_ns(g0);
  if (t0 < 0) return std::unexpected(std::string("--wire velodyne: negative LiDAR time"));
  for (int b = 0; b < vel::kBlocksPerPacket; ++b) {
    // The head angle (clockwise from +x) when the block's first firing fires.
    const double rel_ns =
        static_cast<double>(g0 + static_cast<std::uint64_t>(b) * groups_per_block_) *
        m.group_period_ns;
    const double cdeg = kFullCircleCdeg * std::fmod(rel_ns, rev_ns) / rev_ns;
    const auto az = static_cast<std::uint16_t>(std::lround(cdeg) % 36000L);
    std::uint8_t* block = bytes_.data() + kBlockStride * static_cast<std::size_t>(b);
    store_u16(block, kBlockFlag);
    store_u16(block + 2, az);
  }
  store_u32(bytes_.data() + kTimestampOffset, us_past_hour(t0));
  bytes_[kReturnModeOffset] = static_cast<std::uint8_t>(vel::ReturnMode::kStrongest);
  bytes_[kProductIdOffset] = vel::product_id(model_);
  const StampNs last_firing_ns =
      t0 + vel::firing_offset_ns(model_, false, vel::kBlocksPerPacket - 1, vel::kSlotsPerBlock - 1);
  if (!drop_packet(packet_)) {
    if (auto r = sink_(last_firing_ns + kCaptureLatencyNs, kDataPort, kDataPort, bytes_); !r) {
      return r;
    }
    ++data_packets_;
  }
  std::fill(bytes_.begin(), bytes_.end(), std::uint8_t{0});
  ++packet_;
  if (packet_ % kDataPacketsPerPosition == 0) {
    return emit_position(last_firing_ns + kPositionDelayNs);
  }
  return {};
}

std::expected<void, std::string> VelodyneWireWriter::emit_position(StampNs t_ns) {
  std::fill(position_bytes_.begin(), position_bytes_.end(), std::uint8_t{0});
  position_bytes_[kTopTemperatureOffset] = kTopTemperatureC;
  position_bytes_[kBottomTemperatureOffset] = kBottomTemperatureC;
  position_bytes_[kCalibrationTemperatureOffset] = kCalibrationTemperatureC;
  position_bytes_[kPowerUpTemperatureOffset] = kPowerUpTemperatureC;
  store_u32(position_bytes_.data() + kPositionTimestampOffset, us_past_hour(t_ns));
  position_bytes_[kPpsOffset] = static_cast<std::uint8_t>(vel::PpsStatus::kLocked);
  // The sentence of the last PPS pulse (the GPS sends it once per second).
  const std::string nmea = gprmc_sentence(t_ns / kNsPerSecond);
  std::copy(nmea.begin(), nmea.end(),
            position_bytes_.begin() + static_cast<std::ptrdiff_t>(kNmeaOffset));
  if (auto r = sink_(t_ns + kCaptureLatencyNs, kPositionPort, kPositionPort, position_bytes_); !r) {
    return r;
  }
  ++position_packets_;
  return {};
}

std::expected<void, std::string> VelodyneWireWriter::add_sweep(
    std::size_t k, const std::vector<sim::RayReturn>& rays) {
  const double resolution = calibration_.distance_resolution_m;
  for (const sim::RayReturn& r : rays) {
    const std::uint64_t target = r.group / groups_per_packet_;
    if (target < packet_) {
      return std::unexpected("sweep " + std::to_string(k) +
                             ": a return of an already written packet (sweeps out of order)");
    }
    while (packet_ < target) {
      if (auto e = emit_packet(); !e) return e;
    }
    if (r.beam >= calibration_.lasers.size()) {
      return std::unexpected("sweep " + std::to_string(k) + ": beam " + std::to_string(r.beam) +
                             " beyond the calibration");
    }
    const std::uint64_t local = r.group - packet_ * groups_per_packet_;
    const std::uint64_t block = local / groups_per_block_;
    const std::uint64_t slot =
        (local % groups_per_block_) * kVlp16LasersPerSequence + static_cast<std::uint64_t>(r.beam);
    std::uint8_t* p = bytes_.data() + kBlockStride * block + kBlockDataOffset + kSlotStride * slot;
    const long long raw = std::llround(r.range_m / resolution);
    if (raw <= 0 || raw > kMaxRawDistance) {
      ++clamped_;
      continue;
    }
    store_u16(p, static_cast<std::uint16_t>(raw));
    p[2] = static_cast<std::uint8_t>(std::clamp(std::lround(r.intensity), 0L, 255L));
  }
  // Every packet whose firings all belong to sweeps up to k is complete.
  const sim::LidarModel& m = lidar_->config().model;
  const double rel_end =
      static_cast<double>(lidar_->sweep_start_ns(k + 1) - lidar_->config().first_sweep_ns);
  const auto g_end = static_cast<std::uint64_t>(std::ceil(rel_end / m.group_period_ns));
  while ((packet_ + 1) * groups_per_packet_ <= g_end) {
    if (auto e = emit_packet(); !e) return e;
  }
  return {};
}

std::expected<void, std::string> VelodyneWireWriter::finish() {
  const bool partial =
      std::any_of(bytes_.begin(), bytes_.end(), [](std::uint8_t b) { return b != 0; });
  if (partial) return emit_packet();
  return {};
}

}  // namespace liod::simwire
