/// @file encoder.cpp
/// Points and IMU samples -> Livox SDK2 packets (for the simulator's pcap writer and tests).

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "liod/drivers/bytes.hpp"
#include "liod/drivers/livox/livox.hpp"

namespace liod::drivers::livox {
namespace {

constexpr std::size_t kImuPacketSize = kHeaderSize + kImuRecordSize;

struct HeaderFields {
  std::uint8_t version = 0;
  std::uint16_t length = 0;
  std::uint16_t time_interval = 0;
  std::uint16_t dot_num = 0;
  std::uint16_t udp_cnt = 0;
  std::uint8_t frame_cnt = 0;
  std::uint8_t data_type = 0;
  std::uint8_t time_type = 0;
  StampNs timestamp_ns = 0;
};

// Writes the header (reserved bytes zero) and, last, the crc32 over timestamp and data.
void write_header(std::uint8_t* p, const HeaderFields& f) {
  p[offset::kVersion] = f.version;
  store_le(p + offset::kLength, f.length);
  store_le(p + offset::kTimeInterval, f.time_interval);
  store_le(p + offset::kDotNum, f.dot_num);
  store_le(p + offset::kUdpCnt, f.udp_cnt);
  p[offset::kFrameCnt] = f.frame_cnt;
  p[offset::kDataType] = f.data_type;
  p[offset::kTimeType] = f.time_type;
  std::memset(p + offset::kReserved, 0, offset::kCrc32 - offset::kReserved);
  store_le(p + offset::kTimestamp, static_cast<std::uint64_t>(f.timestamp_ns));
  store_le(p + offset::kCrc32, packet_crc32(Bytes(p, f.length)));
}

// Floor division for a positive divisor.
std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  std::int64_t q = a / b;
  if (a % b < 0) --q;
  return q;
}

template <typename T>
T quantise(float value_m, double units_per_m, std::uint64_t& clamped) {
  const double v = std::round(static_cast<double>(value_m) * units_per_m);
  constexpr double kLo = static_cast<double>(std::numeric_limits<T>::min());
  constexpr double kHi = static_cast<double>(std::numeric_limits<T>::max());
  if (!(v >= kLo && v <= kHi)) {  // also catches NaN
    ++clamped;
    if (std::isnan(v)) return T{0};
    return v < kLo ? std::numeric_limits<T>::min() : std::numeric_limits<T>::max();
  }
  return static_cast<T>(v);
}

}  // namespace

std::size_t encode_imu_packet(const ImuSample& sample, std::uint16_t udp_cnt, TimeType time_type,
                              std::span<std::uint8_t> out) {
  if (out.size() < kImuPacketSize || sample.stamp_ns < 0) return 0;
  std::uint8_t* p = out.data();
  for (int axis = 0; axis < 3; ++axis) {
    const auto k = static_cast<std::size_t>(axis) * 4;
    store_le(p + offset::kData + k, static_cast<float>(sample.gyro_radps[axis]));
    store_le(p + offset::kData + 12 + k,
             static_cast<float>(sample.accel_mps2[axis] / kStandardGravityMps2));
  }
  HeaderFields f;
  f.length = static_cast<std::uint16_t>(kImuPacketSize);
  f.dot_num = 1;
  f.udp_cnt = udp_cnt;
  f.data_type = static_cast<std::uint8_t>(DataType::kImu);
  f.time_type = static_cast<std::uint8_t>(time_type);
  f.timestamp_ns = sample.stamp_ns;
  write_header(p, f);
  return kImuPacketSize;
}

std::expected<PointEncoder, std::string> PointEncoder::create(PointEncoderConfig config,
                                                              Sink sink) {
  if (config.data_type != DataType::kCartesianHigh && config.data_type != DataType::kCartesianLow) {
    return std::unexpected("livox encoder: data_type " +
                           std::to_string(static_cast<int>(config.data_type)) +
                           " not supported (1 cartesian high, 2 cartesian low)");
  }
  if (config.points_per_packet == 0) {
    return std::unexpected(std::string("livox encoder: points_per_packet must be > 0"));
  }
  const std::size_t length =
      kHeaderSize + record_size(static_cast<std::uint8_t>(config.data_type)) *
                        static_cast<std::size_t>(config.points_per_packet);
  if (length > std::numeric_limits<std::uint16_t>::max()) {
    return std::unexpected("livox encoder: points_per_packet " +
                           std::to_string(config.points_per_packet) +
                           " makes the packet longer than 65535 bytes");
  }
  const std::int64_t span_ns = config.point_period_ns * config.points_per_packet;
  if (config.point_period_ns <= 0 || span_ns % 100 != 0 ||
      span_ns / 100 > std::numeric_limits<std::uint16_t>::max()) {
    return std::unexpected("livox encoder: point_period_ns " +
                           std::to_string(config.point_period_ns) + " x points_per_packet " +
                           std::to_string(config.points_per_packet) +
                           " must be a positive multiple of 100 ns up to 6553500 ns");
  }
  if (config.frame_period_ns <= 0) {
    return std::unexpected("livox encoder: frame_period_ns " +
                           std::to_string(config.frame_period_ns) + " must be > 0");
  }
  return PointEncoder(config, std::move(sink));
}

PointEncoder::PointEncoder(PointEncoderConfig config, Sink sink)
    : config_(config), sink_(std::move(sink)) {
  record_size_ = record_size(static_cast<std::uint8_t>(config_.data_type));
  time_interval_0p1us_ =
      static_cast<std::uint16_t>(config_.point_period_ns * config_.points_per_packet / 100);
  buffer_.assign(kHeaderSize + record_size_ * config_.points_per_packet, 0);
}

void PointEncoder::begin_packet(std::int64_t packet_index) {
  packet_index_ = packet_index;
  points_in_packet_ = 0;
  std::fill(buffer_.begin() + static_cast<std::ptrdiff_t>(kHeaderSize), buffer_.end(),
            std::uint8_t{0});
  has_packet_ = true;
}

void PointEncoder::finish_packet() {
  if (!has_packet_) return;
  const std::int64_t ppp = config_.points_per_packet;
  const StampNs t0 = origin_ns_ + packet_index_ * ppp * config_.point_period_ns;
  HeaderFields f;
  f.version = config_.version;
  f.length = static_cast<std::uint16_t>(buffer_.size());
  f.time_interval = time_interval_0p1us_;
  f.dot_num = config_.points_per_packet;
  f.udp_cnt = udp_cnt_++;
  const std::int64_t frame = floor_div(t0 - config_.frame_phase_ns, config_.frame_period_ns);
  f.frame_cnt = static_cast<std::uint8_t>(frame & 0xFF);
  f.data_type = static_cast<std::uint8_t>(config_.data_type);
  f.time_type = static_cast<std::uint8_t>(config_.time_type);
  f.timestamp_ns = t0;
  write_header(buffer_.data(), f);
  ++stats_.packets;
  stats_.zero_records += static_cast<std::uint64_t>(ppp) - points_in_packet_;
  has_packet_ = false;
  next_packet_ = packet_index_ + 1;
  next_slot_ = std::max(next_slot_, next_packet_ * ppp);
  if (sink_) sink_(Bytes(buffer_.data(), buffer_.size()), t0);
}

void PointEncoder::push(const LidarPoint& point, StampNs stamp_ns, std::uint8_t tag) {
  const std::int64_t period = config_.point_period_ns;
  const std::int64_t ppp = config_.points_per_packet;
  if (has_any_ && stamp_ns - last_point_ns_ > config_.max_fill_ns) {
    flush();
    has_any_ = false;
    ++stats_.grid_restarts;
  }
  if (!has_any_) {
    const bool configured = config_.has_grid_origin && stats_.grid_restarts == 0;
    origin_ns_ = configured ? config_.grid_origin_ns : stamp_ns;
    next_slot_ = floor_div(stamp_ns - origin_ns_ + period / 2, period);
    next_packet_ = floor_div(next_slot_, ppp);
    has_any_ = true;
  }
  last_point_ns_ = std::max(last_point_ns_, stamp_ns);

  std::int64_t n = floor_div(stamp_ns - origin_ns_ + period / 2, period);
  if (n < next_slot_) n = next_slot_;
  const std::int64_t k = floor_div(n, ppp);
  if (has_packet_ && k != packet_index_) finish_packet();
  if (!has_packet_) {
    for (std::int64_t e = next_packet_; e < k; ++e) {  // whole packets without a point
      begin_packet(e);
      finish_packet();
    }
    begin_packet(k);
  }
  const std::int64_t slot = n - k * ppp;
  const std::int64_t error = std::abs(origin_ns_ + n * period - stamp_ns);
  if (2 * error > period) ++stats_.retimed;
  stats_.max_retime_ns = std::max(stats_.max_retime_ns, error);

  std::uint8_t* r = buffer_.data() + kHeaderSize + static_cast<std::size_t>(slot) * record_size_;
  const float intensity = std::isfinite(point.intensity) ? point.intensity : 0.0F;
  const auto reflectivity =
      static_cast<std::uint8_t>(std::lround(std::clamp(intensity, 0.0F, 255.0F)));
  if (config_.data_type == DataType::kCartesianHigh) {
    store_le(r, quantise<std::int32_t>(point.x, 1000.0, stats_.clamped));
    store_le(r + 4, quantise<std::int32_t>(point.y, 1000.0, stats_.clamped));
    store_le(r + 8, quantise<std::int32_t>(point.z, 1000.0, stats_.clamped));
    r[12] = reflectivity;
    r[13] = tag;
  } else {
    store_le(r, quantise<std::int16_t>(point.x, 100.0, stats_.clamped));
    store_le(r + 2, quantise<std::int16_t>(point.y, 100.0, stats_.clamped));
    store_le(r + 4, quantise<std::int16_t>(point.z, 100.0, stats_.clamped));
    r[6] = reflectivity;
    r[7] = tag;
  }
  ++points_in_packet_;
  ++stats_.points;
  next_slot_ = n + 1;
  if (slot == ppp - 1) finish_packet();
}

void PointEncoder::push_scan(const LidarScan& scan) {
  for (const LidarPoint& p : scan.points) push(p, scan.start_ns + p.offset_ns);
}

void PointEncoder::flush() {
  finish_packet();
}

}  // namespace liod::drivers::livox
