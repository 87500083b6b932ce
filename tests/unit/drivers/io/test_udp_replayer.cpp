#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <thread>
#include <vector>

#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/io/udp_replayer.hpp"

namespace {

using liod::drivers::io::PcapReader;
using liod::drivers::io::ReadStatus;
using liod::drivers::io::replay_udp;
using liod::drivers::io::ReplayOptions;
using liod::drivers::io::UdpDatagram;
using ByteVec = std::vector<std::uint8_t>;

const std::string kPcap =
    std::string(LIOD_REAL_DATA_DIR) + "/ouster-sdk/tests/pcaps/OS-0-128-U1_v2.3.0_1024x10.pcap";

/// A loopback UDP receiver on an ephemeral port.
class Receiver {
 public:
  Receiver() : fd_(::socket(AF_INET, SOCK_DGRAM, 0)) {
    constexpr int kBufferBytes = 8 << 20;  // best effort: the kernel caps it at rmem_max
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &kBufferBytes, sizeof(kBufferBytes));
    timeval timeout{};
    timeout.tv_sec = 5;  // a safety net against a hang, not a synchronisation
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = 0;
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    socklen_t len = sizeof(addr);
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
  }
  Receiver(const Receiver&) = delete;
  Receiver& operator=(const Receiver&) = delete;
  ~Receiver() { ::close(fd_); }
  [[nodiscard]] std::uint16_t port() const { return port_; }
  /// Up to `count` datagrams (fewer if one does not arrive within the timeout).
  std::vector<ByteVec> receive(std::size_t count) {
    std::vector<ByteVec> out;
    ByteVec buf(65536);
    while (out.size() < count) {
      const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
      if (n < 0) break;
      out.emplace_back(buf.begin(), buf.begin() + n);
    }
    return out;
  }

 private:
  int fd_;
  std::uint16_t port_ = 0;
};

std::vector<ByteVec> recorded_payloads() {
  std::vector<ByteVec> out;
  auto reader = PcapReader::open(kPcap);
  UdpDatagram d;
  while (reader && reader->next(d) == ReadStatus::kDatagram) {
    out.emplace_back(d.payload.begin(), d.payload.end());
  }
  return out;
}

TEST(UdpReplayer, SendsEveryDatagramAtTheRecordedPace) {
  if (!std::filesystem::exists(kPcap)) GTEST_SKIP() << kPcap;
  const std::vector<ByteVec> expected = recorded_payloads();
  ASSERT_EQ(expected.size(), 74u);
  for (const double speed : {1.0, 2.0}) {
    Receiver receiver;
    std::vector<ByteVec> received;
    std::thread rx([&] { received = receiver.receive(expected.size()); });
    auto reader = PcapReader::open(kPcap);
    ASSERT_TRUE(reader.has_value());
    ReplayOptions options;
    options.port = receiver.port();
    options.speed = speed;
    const auto stats = replay_udp(*reader, options);
    rx.join();
    ASSERT_TRUE(stats.has_value()) << stats.error();
    EXPECT_EQ(stats->datagrams_sent, 74u);
    EXPECT_EQ(stats->send_errors, 0u);
    EXPECT_FALSE(stats->stopped);
    EXPECT_GT(stats->recorded_span_ns, 0);
    // Paced: the replay cannot be faster than the recording divided by the speed.
    EXPECT_GE(static_cast<double>(stats->wall_ns),
              static_cast<double>(stats->recorded_span_ns) / speed);
    EXPECT_EQ(received, expected) << "speed " << speed;
  }
}

TEST(UdpReplayer, BadAddressAndStopFlag) {
  if (!std::filesystem::exists(kPcap)) GTEST_SKIP() << kPcap;
  auto reader = PcapReader::open(kPcap);
  ASSERT_TRUE(reader.has_value());
  ReplayOptions bad;
  bad.address = "not.an.address";
  const auto err = replay_udp(*reader, bad);
  ASSERT_FALSE(err.has_value());
  EXPECT_NE(err.error().find("not.an.address"), std::string::npos);
  const std::atomic<bool> stop{true};
  ReplayOptions options;
  options.port = 9;  // discard; nothing is sent anyway
  const auto stopped = replay_udp(*reader, options, &stop);
  ASSERT_TRUE(stopped.has_value());
  EXPECT_TRUE(stopped->stopped);
  EXPECT_EQ(stopped->datagrams_sent, 0u);
}

}  // namespace
