#include "liod-replay/external_imu.hpp"

#include <charconv>
#include <fstream>
#include <iterator>
#include <optional>
#include <string_view>

#include "liod/core/clock_mapper.hpp"
#include "liod/drivers/can/candump.hpp"
#include "liod/drivers/can/imu_assembler.hpp"
#include "liod/drivers/xsens/mtdata2.hpp"
#include "liod/drivers/xsens/sample_stream.hpp"
#include "liod/drivers/xsens/xbus.hpp"
#include "liod/setup/sensor_setup.hpp"

namespace liod::tools {
namespace {

/// The mapper for a 10 kHz device clock wrapping at 2^32 (Xsens SampleTimeFine / CAN SampleTime).
/// The log's rate need not be imu.rate_hz (what a live device is asked for), so gap detection is
/// off.
std::expected<ClockMapper, std::string> xsens_clock() {
  ClockMapperConfig c;
  c.tick_ns = static_cast<double>(drivers::xsens::kNsPerTick);
  c.wrap_ticks = 1ULL << 32U;
  auto m = ClockMapper::create(c);
  if (!m) return std::unexpected("clock mapper: " + m.error());
  return m;
}

nlohmann::json clock_stats(const ClockMapper& m) {
  const ClockMapperCounters& c = m.counters();
  return {{"samples", c.samples},
          {"placed", c.placed},
          {"warming_up", c.warming_up},
          {"duplicates", c.duplicates},
          {"non_monotonic", c.non_monotonic},
          {"suspect", c.suspect},
          {"gaps", c.gaps},
          {"clock_jumps", c.clock_jumps},
          {"wraps", c.wraps}};
}

/// Appends a sample unless it would go back in time (the estimator needs increasing stamps).
void append(std::vector<ImuSample>& out, const ImuSample& s, std::uint64_t& out_of_order) {
  if (!out.empty() && s.stamp_ns <= out.back().stamp_ns) {
    ++out_of_order;
    return;
  }
  out.push_back(s);
}

std::expected<ExternalImu, std::string> read_candump(const std::filesystem::path& path,
                                                     const config::LiodConfig& cfg) {
  const drivers::can::CanImuAssemblerConfig ac = setup::can_imu_assembler_config(cfg.imu);
  const std::string protocol{config::to_string(cfg.imu.can_protocol)};
  auto reader = drivers::can::CandumpReader::open(path.string());
  if (!reader) return std::unexpected(reader.error());
  auto clock = xsens_clock();
  if (!clock) return std::unexpected(clock.error());
  drivers::can::CanImuAssembler assembler(ac);
  ExternalImu out;
  std::uint64_t bad_lines = 0;
  std::uint64_t unplaced = 0;
  std::uint64_t out_of_order = 0;
  std::string first_bad;
  drivers::can::CandumpRecord rec;
  while (true) {
    auto r = reader->next(rec);
    if (!r) {
      if (first_bad.empty()) first_bad = r.error();
      ++bad_lines;
      continue;
    }
    if (!*r) break;
    auto s = assembler.push(rec.frame);
    if (!s) continue;
    ImuSample imu = s->imu;
    if (s->device_ticks_10khz) {
      const ClockMapResult m = clock->map(*s->device_ticks_10khz, imu.stamp_ns);
      if (!m.placed()) {
        ++unplaced;
        continue;
      }
      imu.stamp_ns = m.host_ns;
    }
    append(out.samples, imu, out_of_order);
  }
  assembler.flush();
  const drivers::can::CanImuCounters& c = assembler.counters();
  out.stats = {{"kind", "candump"},
               {"path", path.string()},
               {"protocol", protocol},
               {"lines", reader->counters().lines},
               {"frames", reader->counters().frames},
               {"bad_lines", bad_lines},
               {"ignored", c.ignored},
               {"malformed", c.malformed},
               {"invalid_value", c.invalid_value},
               {"unstamped", c.unstamped},
               {"non_monotonic", c.non_monotonic},
               {"unpaired_rate", c.unpaired_rate},
               {"unpaired_accel", c.unpaired_accel},
               {"samples", c.samples},
               {"unplaced", unplaced},
               {"out_of_order", out_of_order},
               {"used", out.samples.size()}};
  if (ac.protocol == drivers::can::CanImuProtocol::kXsens) out.stats["clock"] = clock_stats(*clock);
  if (!first_bad.empty()) out.stats["first_bad_line"] = first_bad;
  if (out.samples.empty()) {
    return std::unexpected(path.string() + ": no IMU sample for imu.can_protocol " + protocol +
                           " (source address " + std::to_string(cfg.imu.can_source_address) +
                           ") in " + std::to_string(reader->counters().frames) + " frames" +
                           (first_bad.empty() ? std::string() : "; " + first_bad));
  }
  return out;
}

/// A receive stamp: integer nanoseconds, or seconds with a fraction.
std::optional<StampNs> parse_stamp(std::string_view field) {
  while (!field.empty() && (field.front() == ' ' || field.front() == '\t')) field.remove_prefix(1);
  while (!field.empty() && (field.back() == ' ' || field.back() == '\r' || field.back() == '\t')) {
    field.remove_suffix(1);
  }
  if (field.empty()) return std::nullopt;
  if (field.find('.') == std::string_view::npos) {
    StampNs v = 0;
    const auto [p, ec] = std::from_chars(field.data(), field.data() + field.size(), v);
    if (ec != std::errc{} || p != field.data() + field.size()) return std::nullopt;
    return v;
  }
  double s = 0.0;
  const auto [p, ec] = std::from_chars(field.data(), field.data() + field.size(), s);
  if (ec != std::errc{} || p != field.data() + field.size()) return std::nullopt;
  return from_seconds(s);
}

/// One receive time per MTData2 message, in log order: the last column of each row (a header
/// row and '#' comments are skipped).
std::expected<std::vector<StampNs>, std::string> read_xbus_times(
    const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return std::unexpected(path.string() + ": cannot open (the Xbus log's receive times)");
  std::vector<StampNs> out;
  std::string line;
  std::uint64_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#' || line == "\r") continue;
    const std::size_t comma = line.rfind(',');
    const std::string_view last = comma == std::string::npos
                                      ? std::string_view(line)
                                      : std::string_view(line).substr(comma + 1);
    auto t = parse_stamp(last);
    if (!t) {
      if (out.empty() && n == 1) continue;  // header
      return std::unexpected(path.string() + ":" + std::to_string(n) + ": '" + line +
                             "' is not a receive time (ns, or s with a fraction)");
    }
    out.push_back(*t);
  }
  return out;
}

std::expected<ExternalImu, std::string> read_xbus(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::unexpected(path.string() + ": cannot open (Xbus byte log)");
  const std::vector<std::uint8_t> bytes{std::istreambuf_iterator<char>(in),
                                        std::istreambuf_iterator<char>()};
  const std::filesystem::path times_path = xbus_times_path(path);
  auto times = read_xbus_times(times_path);
  if (!times) return std::unexpected(times.error());
  // The rate is unknown (see xsens_clock): only the forward-jump limit checks the device time.
  auto clock = xsens_clock();
  if (!clock) return std::unexpected(clock.error());

  drivers::xsens::SampleStreamOptions so;
  so.nominal_rate_hz = 0.0;
  drivers::xsens::SampleStream stream(so);
  drivers::xsens::XbusParser parser;
  drivers::xsens::MtData2 packet;
  drivers::xsens::XsensImuSample sample;
  ExternalImu out;
  std::size_t message = 0;
  std::uint64_t undecodable = 0;
  std::uint64_t rejected = 0;
  std::uint64_t unplaced = 0;
  std::uint64_t out_of_order = 0;
  std::uint64_t without_time = 0;
  parser.parse(drivers::Bytes{bytes.data(), bytes.size()}, [&](const drivers::xsens::Frame& f) {
    if (f.message_id != static_cast<std::uint8_t>(drivers::xsens::MessageId::kMtData2)) return;
    const std::size_t index = message++;
    if (index >= times->size()) {
      ++without_time;
      return;
    }
    const StampNs receive_ns = (*times)[index];
    if (drivers::xsens::decode_mtdata2(f.payload, packet) != drivers::xsens::MtData2Status::kOk) {
      ++undecodable;
      return;
    }
    if (stream.push(packet, receive_ns, sample) != drivers::xsens::SampleVerdict::kAccepted) {
      ++rejected;
      return;
    }
    const ClockMapResult m =
        clock->map(static_cast<std::uint64_t>(*packet.sample_time_fine), receive_ns);
    if (!m.placed()) {
      ++unplaced;
      return;
    }
    ImuSample imu = sample.imu;
    imu.stamp_ns = m.host_ns;
    append(out.samples, imu, out_of_order);
  });
  const drivers::xsens::ParserCounters& pc = parser.counters();
  out.stats = {{"kind", "xbus"},
               {"path", path.string()},
               {"times", times_path.string()},
               {"bytes", bytes.size()},
               {"mtdata2", message},
               {"receive_times", times->size()},
               {"without_receive_time", without_time},
               {"bad_checksums", pc.bad_checksums},
               {"garbage_bytes", pc.garbage_bytes},
               {"undecodable", undecodable},
               {"rejected_by_stream", rejected},
               {"lost_packets", stream.counters().lost_packets},
               {"unplaced", unplaced},
               {"out_of_order", out_of_order},
               {"used", out.samples.size()},
               {"clock", clock_stats(*clock)}};
  if (message != times->size()) {
    return std::unexpected(path.string() + ": " + std::to_string(message) +
                           " MTData2 messages but " + std::to_string(times->size()) +
                           " receive times in " + times_path.string());
  }
  if (out.samples.empty()) {
    return std::unexpected(path.string() + ": no IMU sample could be placed in time (" +
                           std::to_string(message) + " MTData2 messages, " +
                           std::to_string(undecodable) + " undecodable, " +
                           std::to_string(rejected) + " rejected by the sample stream, " +
                           std::to_string(unplaced) + " not placed by the clock mapper)");
  }
  return out;
}

}  // namespace

std::filesystem::path xbus_times_path(const std::filesystem::path& xbus_log) {
  return xbus_log.parent_path() / (xbus_log.stem().string() + "_xbus_times.csv");
}

std::expected<ExternalImu, std::string> read_external_imu(const std::filesystem::path& path,
                                                          const config::LiodConfig& cfg) {
  switch (cfg.imu.source) {
    case config::ImuSource::kCan:
      return read_candump(path, cfg);
    case config::ImuSource::kXsensSerial:
    case config::ImuSource::kXsensUsb:
      return read_xbus(path);
    case config::ImuSource::kLidar:
      break;
  }
  return std::unexpected("--imu-input " + path.string() + " needs imu.source can (a candump log) " +
                         "or xsens_serial / xsens_usb (an Xbus log); imu.source is '" +
                         std::string(config::to_string(cfg.imu.source)) + "'");
}

}  // namespace liod::tools
