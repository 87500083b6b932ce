// liod-decode: decodes a LiDAR's pcap recording into one PCD per sweep and a summary, so users can
// look at what their sensor sends.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>
#include <vector>

#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/pcd.hpp"
#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "liod/setup/cli.hpp"

namespace {

using liod::setup::Cli;
using liod::setup::CliError;
using liod::setup::ToolFailure;
using nlohmann::json;
namespace io = liod::drivers::io;
namespace sensor = liod::drivers::sensor;

constexpr const char* kHelp =
    R"(liod-decode: decode a LiDAR recording (pcap / pcapng) into PCD sweeps

Usage: liod-decode --input REC.pcap [--sensor MODEL] [--metadata META.json | --calibration CAL]
                   --out DIR [--firetime FT.csv] [--port N] [--imu-port N] [--source IP]
                   [--complete-only] [--quiet]

  --input FILE        the recording (tcpdump / ouster-cli / Wireshark pcap or pcapng)
  --sensor MODEL      the model as the vendor writes it (see the list below), or "auto" (the
                      default): an Ouster from --metadata, a Velodyne / Hesai / Livox from its
                      packets; the evidence is printed and kept in summary.json "detection".
                      An explicit model is decoded as given: packets that name another model
                      are decoded anyway (warned once, counted, e.g. velodyne.product_mismatch)
  --metadata FILE     Ouster: the sensor's metadata JSON
  --calibration FILE  Velodyne: ros-drivers calibration YAML (default: the built-in table);
                      Hesai: the unit's angle correction CSV (built-in for PandarXT32 / XT16)
  --firetime FILE     Hesai: firetime correction CSV (default: the built-in firetimes)
  --out DIR           output folder (created): sweep_NNNNNN.pcd (binary, fields x y z intensity t
                      ring; t = float64 seconds since the sweep's start; sensor frame, metres),
                      imu.csv when the sensor has an IMU, summary.json
  --port N            lidar destination port (default: the metadata's or the vendor's)
  --imu-port N        IMU destination port (Ouster: default the metadata's; Livox: 56401)
  --source IP         only datagrams from this address (several sensors in one recording)
  --complete-only     write only complete sweeps (the first and last of a recording are usually
                      partial revolutions)
  --quiet             no progress output

Stamps are the sensor's own clock (summary.json: start_ns / end_ns per sweep). Every datagram
the stream did not use has a reason in summary.json "drops" (reason -> count).
Exit status: 0 decoded, 1 failed (file, metadata, recording), 2 bad command line, 3 no sweep
decoded (the message names the dominant drop reason, or the missing lidar packets).
)";

/// Writes sweeps as PCD files and keeps what summary.json reports.
class DecodeSink final : public sensor::Sink {
 public:
  DecodeSink(std::filesystem::path dir, bool complete_only)
      : dir_(std::move(dir)), complete_only_(complete_only) {}

  void on_scan(const liod::LidarScan& scan, const sensor::SweepInfo& info) override {
    if (!error_.empty()) return;
    if (complete_only_ && !info.complete) {
      ++skipped_partial_;
      return;
    }
    char name[32];
    std::snprintf(name, sizeof(name), "sweep_%06zu.pcd", sweeps_.size());
    const auto written = liod::dataset::write_pcd(dir_ / name, scan);
    if (!written) {
      error_ = written.error();
      return;
    }
    json s = {{"file", name},
              {"index", info.index},
              {"complete", info.complete},
              {"points", scan.points.size()},
              {"start_ns", scan.start_ns},
              {"end_ns", scan.end_ns}};
    if (info.frame_id) s["frame_id"] = *info.frame_id;
    sweeps_.push_back(std::move(s));
    points_.push_back(scan.points.size());
    if (info.complete) ++complete_;
  }

  void on_imu(const liod::ImuSample& sample) override { imu_.push_back(sample); }

  void on_notice(std::string_view message) override {
    std::fprintf(stderr, "liod-decode: %.*s\n", static_cast<int>(message.size()), message.data());
  }

  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] const json& sweeps() const { return sweeps_; }
  [[nodiscard]] const std::vector<std::size_t>& points() const { return points_; }
  [[nodiscard]] std::size_t complete() const { return complete_; }
  [[nodiscard]] std::size_t skipped_partial() const { return skipped_partial_; }
  [[nodiscard]] const std::vector<liod::ImuSample>& imu() const { return imu_; }

 private:
  std::filesystem::path dir_;
  bool complete_only_;
  std::string error_;
  json sweeps_ = json::array();
  std::vector<std::size_t> points_;
  std::size_t complete_ = 0;
  std::size_t skipped_partial_ = 0;
  std::vector<liod::ImuSample> imu_;
};

/// The sensor --sensor, --metadata, --calibration, --firetime, --port and --imu-port describe.
sensor::SensorSpec parse_spec(const Cli& cli, const std::string& model) {
  if (cli.has("metadata") && cli.has("calibration")) {
    throw CliError("give --metadata (Ouster) or --calibration (Velodyne), not both");
  }
  sensor::SensorSpec spec;
  spec.model = model;
  spec.metadata_path = cli.str("metadata", "");
  spec.calibration_path = cli.str("calibration", "");
  spec.firetime_path = cli.str("firetime", "");
  if (cli.has("port"))
    spec.lidar_port = static_cast<std::uint16_t>(cli.integer("port", 0, 1, 65535));
  if (cli.has("imu-port")) {
    spec.imu_port = static_cast<std::uint16_t>(cli.integer("imu-port", 0, 1, 65535));
  }
  return spec;
}

/// Which vendor: the file options must fit it, so a wrong pairing is named, not guessed at. With
/// "auto" the vendor is known only once detected; make_lidar_stream checks the files then.
void check_model_and_files(const Cli& cli, const std::string& model) {
  if (model == sensor::kAutoModel) return;
  const sensor::KnownModel* known = sensor::find_model(model);
  if (known == nullptr) {
    throw ToolFailure(
        2, "unknown sensor model '" + model + "'; known models: " + sensor::known_model_list());
  }
  if (known->vendor == sensor::Vendor::kOuster && cli.has("calibration")) {
    throw CliError(
        "--calibration is not used by Ouster sensors; give "
        "--metadata META.json");
  }
  if (known->vendor != sensor::Vendor::kOuster && cli.has("metadata")) {
    throw CliError(
        "--metadata is for Ouster sensors; " + model +
        (known->vendor == sensor::Vendor::kLivox ? " takes no file" : " takes --calibration"));
  }
  if (known->vendor == sensor::Vendor::kLivox && cli.has("calibration")) {
    throw CliError("--calibration is not used by " + model);
  }
  if (known->vendor != sensor::Vendor::kHesai && cli.has("firetime")) {
    throw CliError("--firetime is for Hesai sensors");
  }
}

/// What the read loop saw besides the stream's own counters.
struct ReadResult {
  std::map<std::uint16_t, std::uint64_t> other_ports;  ///< datagrams per unused port
  std::string input_error;                             ///< why reading stopped early, if it did
};

/// Pushes every datagram of `reader` through `stream` into `sink` (until the sink fails), then
/// flushes the stream.
ReadResult decode(io::PcapReader& reader, sensor::LidarStream& stream, DecodeSink& sink) {
  ReadResult result;
  io::UdpDatagram datagram;
  while (sink.error().empty()) {
    const io::ReadStatus status = reader.next(datagram);
    if (status == io::ReadStatus::kEnd) break;
    if (status == io::ReadStatus::kError) {
      result.input_error = reader.error();
      break;
    }
    if (stream.push(datagram, sink) == sensor::PushResult::kOtherPort) {
      ++result.other_ports[datagram.destination_port];
    }
  }
  if (sink.error().empty()) stream.flush(sink);
  return result;
}

/// The pcap reader's counters as summary.json's "pcap".
json pcap_json(const io::PcapCounters& pc) {
  return {{"packets_read", pc.packets_read},
          {"datagrams", pc.datagrams_returned},
          {"non_udp", pc.non_udp},
          {"filtered_out", pc.filtered_out},
          {"malformed", pc.malformed},
          {"ipv4_length_quirks", pc.ipv4_length_quirks},
          {"fragments", pc.fragments_received},
          {"reassembled", pc.datagrams_reassembled},
          {"incomplete_reassemblies", pc.incomplete_reassemblies}};
}

/// summary.json.
json summary_json(const std::string& input, const sensor::SensorSpec& spec,
                  const sensor::LidarStream& stream, const io::PcapCounters& pc,
                  const DecodeSink& sink, const ReadResult& read) {
  const sensor::CommonCounters& c = stream.counters();
  const sensor::StreamPorts& ports = stream.ports();
  json counters = json::object();
  for (const sensor::Counter& k : stream.stats()) counters[k.name] = k.value;
  json other = json::object();
  for (const auto& [port, n] : read.other_ports) other[std::to_string(port)] = n;
  json drops = json::object();
  for (std::size_t i = 0; i < sensor::kDropReasonCount; ++i) {
    const auto reason = static_cast<sensor::DropReason>(i);
    drops[std::string(sensor::to_string(reason))] = c.drops[reason];
  }
  json port_json = {{"lidar", ports.lidar}};
  if (ports.imu) port_json["imu"] = *ports.imu;
  if (ports.position) port_json["position"] = *ports.position;
  return {
      {"input", input},
      {"sensor", stream.model().name},
      {"vendor", sensor::to_string(stream.model().vendor)},
      {"detection", stream.detection()},
      {"metadata", spec.metadata_path},
      {"calibration", spec.calibration_path},
      {"ports", port_json},
      {"sweeps", sink.points().size()},
      {"complete_sweeps", sink.complete()},
      {"partial_sweeps_skipped", sink.skipped_partial()},
      {"points_per_sweep", sink.points()},
      {"packets_used", c.lidar_packets + c.imu_packets + c.auxiliary_packets},
      {"lidar_packets", c.lidar_packets},
      {"imu_packets", c.imu_packets},
      {"imu_samples", c.imu_samples},
      {"dropped", c.dropped},
      {"malformed", c.malformed + pc.malformed},
      {"drops", drops},
      {"other_port", c.other_port},
      {"other_ports", other},
      {"pcap", pcap_json(pc)},
      {"stream", counters},
      {"sweep_list", sink.sweeps()},
      {"input_error", read.input_error},
  };
}

/// The summary line and the warning of a recording without lidar packets (not with --quiet).
void print_summary(const sensor::LidarStream& stream, const io::PcapCounters& pc,
                   const DecodeSink& sink, const std::filesystem::path& out_dir) {
  const sensor::CommonCounters& c = stream.counters();
  std::printf(
      "%s: %zu sweeps (%zu complete), %llu lidar packets, %llu IMU "
      "samples, %llu "
      "malformed, %llu dropped -> %s\n",
      stream.model().name.data(), sink.points().size(), sink.complete(),
      static_cast<unsigned long long>(c.lidar_packets),
      static_cast<unsigned long long>(c.imu_samples),
      static_cast<unsigned long long>(c.malformed + pc.malformed),
      static_cast<unsigned long long>(c.dropped), out_dir.c_str());
  if (c.lidar_packets == 0) {
    std::fprintf(stderr,
                 "liod-decode: warning: no lidar packets on port %u; check "
                 "--port / --sensor "
                 "(summary.json lists the other ports seen)\n",
                 static_cast<unsigned>(stream.ports().lidar));
  }
}

/// The exit status: 1 when reading failed part way, 3 when no sweep was decoded (naming the
/// dominant drop reason), else 0.
int exit_status(const sensor::LidarStream& stream, const ReadResult& read) {
  const sensor::CommonCounters& c = stream.counters();
  if (!read.input_error.empty()) {
    std::fprintf(stderr, "liod-decode: %s (the sweeps before it were written)\n",
                 read.input_error.c_str());
    return 1;
  }
  if (c.sweeps != 0) return 0;
  const std::optional<sensor::DropReason> dominant = c.drops.dominant();
  if (dominant) {
    std::fprintf(stderr,
                 "liod-decode: no sweep decoded: %llu of %llu datagrams "
                 "dropped, most for %s "
                 "(%llu; summary.json \"drops\" has every reason)\n",
                 static_cast<unsigned long long>(c.drops.total()),
                 static_cast<unsigned long long>(c.datagrams), sensor::to_string(*dominant).data(),
                 static_cast<unsigned long long>(c.drops[*dominant]));
  } else {
    std::fprintf(stderr, "liod-decode: no sweep decoded: no lidar packets on port %u\n",
                 static_cast<unsigned>(stream.ports().lidar));
  }
  return 3;
}

int run(int argc, char** argv) {
  const Cli cli(argc, argv,
                {"input", "sensor", "metadata", "calibration", "firetime", "out", "port",
                 "imu-port", "source"},
                {"help", "complete-only", "quiet"});
  if (cli.flag("help")) {
    std::fputs(kHelp, stdout);
    std::printf("\nKnown models: %s\n", sensor::known_model_list().c_str());
    return 0;
  }
  const std::string input = cli.required("input");
  const std::string model = cli.str("sensor", std::string(sensor::kAutoModel));
  const std::filesystem::path out_dir = cli.required("out");
  const bool quiet = cli.flag("quiet");
  const sensor::SensorSpec spec = parse_spec(cli, model);
  io::PcapFilter filter;
  if (cli.has("source")) {
    auto source = io::IpAddress::parse(cli.str("source", ""));
    if (!source) throw CliError("--source: " + source.error());
    filter.source = *source;
  }
  check_model_and_files(cli, model);

  std::error_code ec;
  if (!std::filesystem::is_regular_file(input, ec)) {
    throw ToolFailure(1, "input '" + input + "' does not exist or is not a file");
  }
  auto stream = sensor::make_lidar_stream(spec);
  if (!stream) throw ToolFailure(1, stream.error());
  auto reader = io::PcapReader::open(input, filter);
  if (!reader) throw ToolFailure(1, reader.error());
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    throw ToolFailure(1, "cannot create output folder '" + out_dir.string() + "': " + ec.message());
  }

  DecodeSink sink(out_dir, cli.flag("complete-only"));
  const ReadResult read = decode(*reader, **stream, sink);
  if (!sink.error().empty()) throw ToolFailure(1, sink.error());
  if (!sink.imu().empty()) {
    const auto written = liod::dataset::write_imu_csv(out_dir / "imu.csv", sink.imu());
    if (!written) throw ToolFailure(1, written.error());
  }
  const json summary = summary_json(input, spec, **stream, reader->counters(), sink, read);
  std::ofstream out(out_dir / "summary.json");
  out << summary.dump(2) << "\n";
  if (!out) throw ToolFailure(1, "cannot write '" + (out_dir / "summary.json").string() + "'");
  if (!quiet) print_summary(**stream, reader->counters(), sink, out_dir);
  return exit_status(**stream, read);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const ToolFailure& e) {
    std::fprintf(stderr, "liod-decode: %s\n", e.what());
    return e.status;
  } catch (const CliError& e) {
    std::fprintf(stderr, "liod-decode: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "liod-decode: %s\n", e.what());
    return 1;
  }
}
