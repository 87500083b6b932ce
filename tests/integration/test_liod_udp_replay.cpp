// liod-udp-replay as a process: a real VLP-16 capture (data on 2368, position on 8308) sent to two
// other ports, received by liod's UdpReceiver, byte for byte; bad usage is refused.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "integration/process_helpers.hpp"
#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/io/udp_receiver.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using liod::test_support::sh;
using liod::test_support::slurp;
using liod::test_support::spawn;
using liod::test_support::wait_child;

const std::string kPcap = std::string(LIOD_REAL_DATA_DIR) +
                          "/mrpt/modules/mrpt_data/tests/sample_velodyne_vlp16_gps.pcap";

/// The recording's payloads per destination port, in order.
std::map<std::uint16_t, std::vector<std::vector<std::uint8_t>>> recorded_payloads() {
  std::map<std::uint16_t, std::vector<std::vector<std::uint8_t>>> out;
  auto r = liod::drivers::io::PcapReader::open(kPcap, {});
  if (!r) return out;
  liod::drivers::io::UdpDatagram d;
  while (r->next(d) == liod::drivers::io::ReadStatus::kDatagram) {
    out[d.destination_port].emplace_back(d.payload.begin(), d.payload.end());
  }
  return out;
}

TEST(LiodUdpReplay, SendsEachPortsDatagramsToItsNewPortInOrder) {
  if (!fs::exists(kPcap)) GTEST_SKIP() << "no real capture at " << kPcap;
  const auto recorded = recorded_payloads();
  ASSERT_TRUE(recorded.contains(2368) && recorded.contains(8308));

  std::map<std::uint16_t, std::uint16_t> to;  // recorded -> live port
  std::vector<liod::drivers::io::UdpReceiver> receivers;
  for (const std::uint16_t port : {std::uint16_t{2368}, std::uint16_t{8308}}) {
    liod::drivers::io::UdpReceiverOptions o;
    o.bind_address = "127.0.0.1";
    o.port = 0;
    o.receive_buffer_bytes = 16 << 20;
    auto rx = liod::drivers::io::UdpReceiver::open(o);
    ASSERT_TRUE(rx) << rx.error();
    to[port] = rx->bound_port();
    receivers.push_back(std::move(*rx));
  }
  std::map<std::uint16_t, std::vector<std::vector<std::uint8_t>>> received = {{2368, {}},
                                                                              {8308, {}}};
  // After the tool exited (`sent`), a receiver stops at its first quiet 50 ms: loopback has
  // delivered everything by then.
  std::atomic<bool> sent{false};
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < receivers.size(); ++i) {
    const std::uint16_t port = i == 0 ? 2368 : 8308;
    threads.emplace_back([&, i, port] {
      auto& list = received.at(port);
      while (list.size() < recorded.at(port).size()) {
        const bool last = sent.load();
        auto batch = receivers[i].receive(50);
        if (!batch) return;
        for (const auto& d : *batch) list.emplace_back(d.payload.begin(), d.payload.end());
        if (last && batch->empty()) return;
      }
    });
  }
  const fs::path log =
      fs::temp_directory_path() / ("liod_udp_replay_" + std::to_string(::getpid()));
  const pid_t pid =
      spawn({LIOD_UDP_REPLAY_BIN, "--input", kPcap, "--port", "2368:" + std::to_string(to[2368]),
             "--port", "8308:" + std::to_string(to[8308]), "--speed", "4"},
            log, {});
  ASSERT_GT(pid, 0);
  const int status = wait_child(pid, 120s);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << slurp(log);
  sent = true;
  for (auto& t : threads) t.join();
  for (const std::uint16_t port : {std::uint16_t{2368}, std::uint16_t{8308}}) {
    ASSERT_EQ(received[port].size(), recorded.at(port).size()) << "port " << port;
    EXPECT_TRUE(received[port] == recorded.at(port)) << "port " << port << ": payloads differ";
  }
  const std::string out = slurp(log);
  EXPECT_NE(out.find(std::to_string(recorded.at(2368).size()) + " datagrams sent, 0 send errors"),
            std::string::npos)
      << out;
  fs::remove(log);
}

TEST(LiodUdpReplay, BadUsageIsRefusedWithAReason) {
  const fs::path log =
      fs::temp_directory_path() / ("liod_udp_replay_bad_" + std::to_string(::getpid()));
  EXPECT_EQ(WEXITSTATUS(sh(std::string(LIOD_UDP_REPLAY_BIN) + " --input x.pcap", log)), 2);
  EXPECT_NE(slurp(log).find("--port is required"), std::string::npos) << slurp(log);
  EXPECT_EQ(WEXITSTATUS(sh(std::string(LIOD_UDP_REPLAY_BIN) + " --input x.pcap --port 70000", log)),
            2);
  EXPECT_NE(slurp(log).find("is not a port"), std::string::npos) << slurp(log);
  EXPECT_EQ(WEXITSTATUS(sh(
                std::string(LIOD_UDP_REPLAY_BIN) + " --input /nonexistent.pcap --port 2368", log)),
            1);
  EXPECT_NE(slurp(log).find("/nonexistent.pcap"), std::string::npos) << slurp(log);
  fs::remove(log);
}

}  // namespace
