/// @file xbus_log.cpp
/// ImuSample -> MTData2 Xbus messages.

#include "liod/drivers/xsens/xbus_log.hpp"

#include <Eigen/Geometry>

#include "liod/drivers/xsens/sample_stream.hpp"

namespace liod::drivers::xsens {

XbusLogWriter::XbusLogWriter(XbusLogOptions options)
    : options_(options), counter_(options.first_packet_counter) {}

std::size_t XbusLogWriter::write(const ImuSample& sample, std::span<std::uint8_t> out) {
  MtData2 d;
  d.packet_counter = counter_;
  const StampNs ticks = sample.stamp_ns >= 0 ? sample.stamp_ns / kNsPerTick
                                             : (sample.stamp_ns - kNsPerTick + 1) / kNsPerTick;
  d.sample_time_fine = static_cast<std::uint32_t>(static_cast<std::uint64_t>(ticks) & 0xFFFFFFFFU);
  d.acceleration_mps2.present = true;
  d.acceleration_mps2.format.precision = options_.precision;
  d.acceleration_mps2.value = sample.accel_mps2;
  d.rate_of_turn_radps.present = true;
  d.rate_of_turn_radps.format.precision = options_.precision;
  d.rate_of_turn_radps.value = sample.gyro_radps;
  if (options_.with_increments) {
    const double dt = options_.increment_interval_s;
    d.delta_v_mps.present = true;
    d.delta_v_mps.format.precision = options_.precision;
    d.delta_v_mps.value = sample.accel_mps2 * dt;
    const Eigen::Vector3d rotation = sample.gyro_radps * dt;
    const double angle = rotation.norm();
    const Eigen::Quaterniond dq =
        angle > 0.0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, rotation / angle))
                    : Eigen::Quaterniond::Identity();
    d.delta_q.present = true;
    d.delta_q.format.precision = options_.precision;
    d.delta_q.value = Eigen::Vector4d(dq.w(), dq.x(), dq.y(), dq.z());
  }
  if (options_.with_status_word) {
    d.status_word = sample.saturated ? (status::kInertialClipMask | status::kClipping) : 0U;
  }
  const std::size_t n = encode_mtdata2_message(d, out);
  if (n > 0) ++counter_;
  return n;
}

std::vector<std::uint8_t> encode_xbus_log(std::span<const ImuSample> samples,
                                          const XbusLogOptions& options) {
  XbusLogWriter writer(options);
  std::vector<std::uint8_t> log(samples.size() * XbusLogWriter::max_message_bytes());
  std::size_t n = 0;
  for (const ImuSample& s : samples) {
    n += writer.write(s, std::span<std::uint8_t>{log}.subspan(n));
  }
  log.resize(n);
  return log;
}

}  // namespace liod::drivers::xsens
