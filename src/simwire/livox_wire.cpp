#include "liod/simwire/livox_wire.hpp"

#include <array>
#include <cmath>
#include <limits>

namespace liod::simwire {
namespace {

namespace lx = drivers::livox;

constexpr std::size_t kImuPacketBytes = lx::kHeaderSize + lx::kImuRecordSize;

}  // namespace

std::expected<std::unique_ptr<LivoxWireWriter>, std::string> LivoxWireWriter::create(
    const sim::ScanSimulator& lidar, std::vector<ImuSample> imu, UdpSink sink) {
  const sim::LidarModel& m = lidar.config().model;
  if (m.pattern != sim::LidarPattern::kLivox) {
    return std::unexpected("--wire livox needs the Mid-360, not " + m.name);
  }
  if (std::llround(1e9 / m.points_per_second) != lx::kMid360PointPeriodNs) {
    return std::unexpected("--wire livox: the simulated point rate " +
                           std::to_string(m.points_per_second) + "/s is not the Mid-360's");
  }
  if (lidar.config().first_sweep_ns < 0) {
    return std::unexpected(std::string("--wire livox: negative LiDAR time"));
  }
  std::unique_ptr<LivoxWireWriter> w(new LivoxWireWriter(std::move(imu), std::move(sink)));
  lx::PointEncoderConfig c;
  c.data_type = lx::DataType::kCartesianHigh;
  c.time_type = lx::TimeType::kPtp;
  c.has_grid_origin = true;
  c.grid_origin_ns = lidar.config().first_sweep_ns;
  w->grid_origin_ns_ = c.grid_origin_ns;
  c.frame_period_ns = std::llround(1e9 / m.frame_rate_hz);
  c.frame_phase_ns = lidar.config().first_sweep_ns;
  LivoxWireWriter* self = w.get();
  auto encoder = lx::PointEncoder::create(
      c, [self](drivers::Bytes packet, StampNs first) { self->on_packet(packet, first); });
  if (!encoder) return std::unexpected("livox point encoder: " + encoder.error());
  w->encoder_.emplace(std::move(*encoder));
  return w;
}

LivoxWireWriter::LivoxWireWriter(std::vector<ImuSample> imu, UdpSink sink)
    : imu_(std::move(imu)), sink_(std::move(sink)) {}

std::expected<void, std::string> LivoxWireWriter::emit_imu_until(StampNs t_ns) {
  std::array<std::uint8_t, kImuPacketBytes> bytes{};
  while (next_imu_ < imu_.size() && imu_[next_imu_].stamp_ns <= t_ns) {
    const ImuSample& s = imu_[next_imu_++];
    const std::size_t n = lx::encode_imu_packet(s, imu_udp_cnt_++, lx::TimeType::kPtp, bytes);
    if (n == 0) return std::unexpected(std::string("livox IMU packet encoding failed"));
    if (auto r = sink_(s.stamp_ns + kCaptureLatencyNs, lx::kLidarImuPort, lx::kHostImuPort,
                       std::span<const std::uint8_t>(bytes.data(), n));
        !r) {
      return r;
    }
    ++imu_packets_;
  }
  return {};
}

void LivoxWireWriter::on_packet(drivers::Bytes packet, StampNs first_record_ns) {
  if (!error_.empty()) return;
  const StampNs last_record_ns =
      first_record_ns + (lx::kMid360PointsPerPacket - 1) * lx::kMid360PointPeriodNs;
  if (auto r = emit_imu_until(last_record_ns); !r) {
    error_ = r.error();
    return;
  }
  constexpr StampNs kPacketNs = lx::kMid360PointsPerPacket * lx::kMid360PointPeriodNs;
  if (drop_packet(static_cast<std::uint64_t>((first_record_ns - grid_origin_ns_) / kPacketNs))) {
    return;
  }
  if (auto r = sink_(last_record_ns + kCaptureLatencyNs, lx::kLidarPointPort, lx::kHostPointPort,
                     packet);
      !r) {
    error_ = r.error();
    return;
  }
  ++point_packets_;
}

std::expected<void, std::string> LivoxWireWriter::add_sweep(const LidarScan& scan) {
  encoder_->push_scan(scan);
  if (!error_.empty()) return std::unexpected(error_);
  return {};
}

std::expected<void, std::string> LivoxWireWriter::finish() {
  encoder_->flush();
  if (!error_.empty()) return std::unexpected(error_);
  return emit_imu_until(std::numeric_limits<StampNs>::max());
}

}  // namespace liod::simwire
