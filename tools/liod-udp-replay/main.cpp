// liod-udp-replay: sends a recording's UDP datagrams to live ports at their recorded pace, e.g. a
// sensor capture to a running liod (its lidar.port / lidar.imu_port), for trying a
// configuration without the sensor or for measuring the daemon's latency.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/io/udp_replayer.hpp"
#include "liod/setup/cli.hpp"

namespace {

constexpr const char* kHelp =
    R"(liod-udp-replay: send a pcap recording's UDP datagrams to live ports at the recorded pace

Usage: liod-udp-replay --input REC.pcap --port RECORDED[:TO] [--port ...] [--to ADDRESS]
                       [--speed FACTOR]

  --input   pcap / pcapng file (IPv4 fragments are reassembled)
  --port    a recorded destination port to send, optionally to another port (repeatable;
            e.g. --port 7502:17502 --port 7503:17503). Each port is sent by its own thread,
            on one time base (the ports keep their recorded phase).
  --to      IPv4 destination address                                     [127.0.0.1]
  --speed   pace factor (2 = twice as fast, 0 = as fast as possible)     [1]

Prints one line per port: datagrams sent, send errors, recorded span and wall time.
Exit status: 0 when everything was sent, 1 on file or send errors, 2 on bad usage.
)";

struct Mapping {
  std::uint16_t recorded = 0;
  std::uint16_t to = 0;
};

std::uint16_t parse_port(const std::string& text, const std::string& what) {
  std::size_t used = 0;
  unsigned long v = 0;
  try {
    v = std::stoul(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || v == 0 || v > 65535) {
    throw liod::setup::CliError("--port " + what + ": '" + text + "' is not a port 1-65535");
  }
  return static_cast<std::uint16_t>(v);
}

Mapping parse_mapping(const std::string& arg) {
  const auto colon = arg.find(':');
  Mapping m;
  m.recorded = parse_port(arg.substr(0, colon), arg);
  m.to = colon == std::string::npos ? m.recorded : parse_port(arg.substr(colon + 1), arg);
  return m;
}

int run(int argc, char** argv) {
  const liod::setup::Cli cli(argc, argv, {"input", "port", "to", "speed"}, {"help"});
  if (cli.flag("help")) {
    std::fputs(kHelp, stdout);
    return 0;
  }
  const std::string input = cli.required("input");
  std::vector<Mapping> mappings;
  for (const std::string& p : cli.all("port")) mappings.push_back(parse_mapping(p));
  if (mappings.empty()) throw liod::setup::CliError("--port is required (see --help)");
  const double speed = cli.real("speed", 1.0, 0.0, 1000.0);
  const std::string to = cli.str("to", "127.0.0.1");

  std::vector<liod::drivers::io::PcapReader> readers;
  for (const Mapping& m : mappings) {
    liod::drivers::io::PcapFilter f;
    f.destination_ports = {m.recorded};
    auto r = liod::drivers::io::PcapReader::open(input, f);
    if (!r) {
      std::fprintf(stderr, "liod-udp-replay: %s\n", r.error().c_str());
      return 1;
    }
    readers.push_back(std::move(*r));
  }
  // One time base for every port: the earliest first capture, sent at one wall time, so that
  // the streams keep their recorded phase (each thread on its own first datagram would shift a
  // port that starts later earlier by the difference).
  std::optional<liod::StampNs> origin_ns;
  for (const Mapping& m : mappings) {
    liod::drivers::io::PcapFilter f;
    f.destination_ports = {m.recorded};
    auto r = liod::drivers::io::PcapReader::open(input, f);
    liod::drivers::io::UdpDatagram first;
    if (r && r->next(first) == liod::drivers::io::ReadStatus::kDatagram) {
      origin_ns = std::min(origin_ns.value_or(first.capture_ns), first.capture_ns);
    }
  }
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::expected<liod::drivers::io::ReplayStats, std::string>> results(
      mappings.size(), std::unexpected(std::string("not run")));
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < mappings.size(); ++i) {
    threads.emplace_back([&, i] {
      liod::drivers::io::ReplayOptions o;
      o.address = to;
      o.port = mappings[i].to;
      o.speed = speed;
      o.origin_ns = origin_ns;
      o.start = start;
      results[i] = liod::drivers::io::replay_udp(readers[i], o);
    });
  }
  for (std::thread& t : threads) t.join();
  int status = 0;
  for (std::size_t i = 0; i < mappings.size(); ++i) {
    if (!results[i]) {
      std::fprintf(stderr, "liod-udp-replay: port %u: %s\n", mappings[i].recorded,
                   results[i].error().c_str());
      status = 1;
      continue;
    }
    const liod::drivers::io::ReplayStats& s = *results[i];
    std::printf(
        "port %u -> %s:%u: %llu datagrams sent, %llu send errors, recorded %.3f s, "
        "wall %.3f s\n",
        mappings[i].recorded, to.c_str(), mappings[i].to,
        static_cast<unsigned long long>(s.datagrams_sent),
        static_cast<unsigned long long>(s.send_errors),
        static_cast<double>(s.recorded_span_ns) * 1e-9, static_cast<double>(s.wall_ns) * 1e-9);
    if (s.send_errors > 0 || s.datagrams_sent == 0) status = 1;
  }
  return status;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const liod::setup::CliError& e) {
    std::fprintf(stderr, "liod-udp-replay: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "liod-udp-replay: %s\n", e.what());
    return 1;
  }
}
