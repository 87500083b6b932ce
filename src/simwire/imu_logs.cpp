#include "liod/simwire/imu_logs.hpp"

#include <array>
#include <cstdio>
#include <fstream>
#include <vector>

#include "liod/drivers/can/candump.hpp"
#include "liod/drivers/can/imu_encoder.hpp"
#include "liod/drivers/xsens/sample_stream.hpp"
#include "liod/drivers/xsens/xbus_log.hpp"

namespace liod::simwire {
namespace {

/// Host delays are either absent or one per sample.
std::expected<void, std::string> check_delays(const std::filesystem::path& path,
                                              std::span<const StampNs> delays, std::size_t n) {
  if (delays.empty() || delays.size() == n) return {};
  return std::unexpected(path.string() + ": host delays for " + std::to_string(delays.size()) +
                         " of " + std::to_string(n) + " samples");
}

}  // namespace

std::expected<CandumpLogSummary, std::string> write_imu_candump(const std::filesystem::path& path,
                                                                std::span<const ImuSample> samples,
                                                                StampNs clock_offset_ns,
                                                                const CandumpLogOptions& options) {
  if (auto r = check_delays(path, options.host_delay_ns, samples.size()); !r)
    return std::unexpected(r.error());
  auto writer = drivers::can::CandumpWriter::create(path.string());
  if (!writer) return std::unexpected(writer.error());
  CandumpLogSummary summary;
  std::array<drivers::can::CanFrame, 2> frames;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const ImuSample& s = samples[k];
    summary.clamped_axes += static_cast<std::size_t>(drivers::can::encode_j1939_sample(
        s, options.source_address, drivers::can::J1939AxisOrder::kPayloadSlots, frames));
    const StampNs receive_ns = s.stamp_ns - clock_offset_ns + options.latency_ns +
                               (options.host_delay_ns.empty() ? 0 : options.host_delay_ns[k]);
    for (std::size_t i = 0; i < frames.size(); ++i) {
      frames[i].stamp_ns = receive_ns + static_cast<StampNs>(i) * options.frame_spacing_ns;
      if (auto r = writer->write(frames[i], options.interface); !r)
        return std::unexpected(r.error());
      ++summary.frames;
    }
  }
  if (auto r = writer->close(); !r) return std::unexpected(r.error());
  return summary;
}

std::expected<XbusLogSummary, std::string> write_imu_xbus(const std::filesystem::path& xbus_path,
                                                          const std::filesystem::path& times_path,
                                                          std::span<const ImuSample> samples,
                                                          StampNs start_ns, StampNs clock_offset_ns,
                                                          const XbusLogFileOptions& options) {
  if (auto r = check_delays(times_path, options.host_delay_ns, samples.size()); !r)
    return std::unexpected(r.error());
  std::ofstream bin(xbus_path, std::ios::binary | std::ios::trunc);
  if (!bin) return std::unexpected(xbus_path.string() + ": cannot create");
  std::FILE* times = std::fopen(times_path.c_str(), "w");
  if (times == nullptr) return std::unexpected(times_path.string() + ": cannot create");
  std::fputs("message,packet_counter,sample_time_fine,host_receive_ns\n", times);
  drivers::xsens::XbusLogWriter writer;
  std::vector<std::uint8_t> buffer(drivers::xsens::XbusLogWriter::max_message_bytes());
  XbusLogSummary summary;
  std::uint16_t counter = 0;
  bool ok = true;
  for (const ImuSample& s : samples) {
    ImuSample device = s;
    device.stamp_ns = s.stamp_ns - start_ns + options.device_uptime_at_start_ns;
    const std::size_t n = writer.write(device, buffer);
    if (n == 0 || device.stamp_ns < 0) {
      ok = false;
      break;
    }
    bin.write(reinterpret_cast<const char*>(buffer.data()), static_cast<std::streamsize>(n));
    const auto ticks = static_cast<std::uint32_t>(
        static_cast<std::uint64_t>(device.stamp_ns / drivers::xsens::kNsPerTick) & 0xFFFFFFFFU);
    std::fprintf(
        times, "%zu,%u,%u,%lld\n", summary.messages, static_cast<unsigned>(counter),
        static_cast<unsigned>(ticks),
        static_cast<long long>(
            s.stamp_ns - clock_offset_ns + options.latency_ns +
            (options.host_delay_ns.empty() ? 0 : options.host_delay_ns[summary.messages])));
    ++counter;
    ++summary.messages;
    summary.bytes += n;
  }
  const bool times_ok = std::fclose(times) == 0;
  bin.close();
  if (!ok) return std::unexpected(xbus_path.string() + ": a sample could not be encoded");
  if (!bin) return std::unexpected(xbus_path.string() + ": write failed");
  if (!times_ok) return std::unexpected(times_path.string() + ": write failed");
  return summary;
}

}  // namespace liod::simwire
