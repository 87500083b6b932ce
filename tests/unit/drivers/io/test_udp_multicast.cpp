// Multicast join of the UdpReceiver across a veth pair into a network namespace: the loopback
// device has no multicast here, so the receiver lives in a fresh namespace (entered by one thread
// with setns) and a sender in the test's own namespace sends to the group over the veth link.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sched.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "liod/drivers/io/udp_receiver.hpp"

namespace {

using liod::drivers::io::IpAddress;
using liod::drivers::io::UdpDatagram;
using liod::drivers::io::UdpReceiver;
using liod::drivers::io::UdpReceiverOptions;

constexpr const char* kGroup = "239.255.77.1";
constexpr std::uint16_t kPort = 7502;

/// The veth subnet 10.213.S.0/24, S from the process id, so that tests running in parallel (each
/// its own process) do not share a subnet.
std::uint8_t subnet_octet() {
  return static_cast<std::uint8_t>(getpid() % 250);
}
std::string host_address() {
  return "10.213." + std::to_string(subnet_octet()) + ".1";
}
std::string namespace_address() {
  return "10.213." + std::to_string(subnet_octet()) + ".2";
}

int shell(const std::string& command) {
  return std::system((command + " >/dev/null 2>&1").c_str());
}

/// A network namespace with one end of a veth pair; the other end stays in the caller's
/// namespace. Names carry the process id so parallel runs do not collide.
class VethNamespace {
 public:
  VethNamespace()
      : ns_("liodmc" + std::to_string(getpid())),
        host_if_("lmc" + std::to_string(getpid()) + "h"),
        ns_if_("lmc" + std::to_string(getpid()) + "n") {
    if (shell("ip netns add " + ns_) != 0) {
      reason_ = "'ip netns add' is not permitted here (needs root / CAP_SYS_ADMIN and iproute2)";
      return;
    }
    created_ = true;
    const std::string in_ns = "ip netns exec " + ns_ + " ";
    const std::vector<std::string> steps = {
        "ip link add " + host_if_ + " type veth peer name " + ns_if_,
        "ip link set " + ns_if_ + " netns " + ns_,
        "ip addr add " + host_address() + "/24 dev " + host_if_,
        "ip link set " + host_if_ + " up",
        in_ns + "ip addr add " + namespace_address() + "/24 dev " + ns_if_,
        in_ns + "ip link set " + ns_if_ + " up",
        in_ns + "ip link set lo up",
    };
    for (const std::string& step : steps) {
      if (shell(step) != 0) {
        reason_ = "setting up the veth pair failed at: " + step;
        return;
      }
    }
    ready_ = true;
  }
  VethNamespace(const VethNamespace&) = delete;
  VethNamespace& operator=(const VethNamespace&) = delete;
  ~VethNamespace() {
    shell("ip link del " + host_if_);
    if (created_) shell("ip netns del " + ns_);
  }

  [[nodiscard]] bool ready() const { return ready_; }
  [[nodiscard]] const std::string& reason() const { return reason_; }

  /// Opens a receiver inside the namespace (the socket stays there when used from any thread).
  std::expected<UdpReceiver, std::string> open_inside(const UdpReceiverOptions& options) const {
    std::optional<std::expected<UdpReceiver, std::string>> result;
    std::thread inside([&] {
      const int fd = ::open(("/var/run/netns/" + ns_).c_str(), O_RDONLY | O_CLOEXEC);
      if (fd < 0 || setns(fd, CLONE_NEWNET) != 0) {
        result = std::unexpected("setns into " + ns_ + ": " + std::strerror(errno));
        if (fd >= 0) ::close(fd);
        return;
      }
      ::close(fd);
      result = UdpReceiver::open(options);
    });
    inside.join();
    return std::move(*result);
  }

 private:
  std::string ns_;
  std::string host_if_;
  std::string ns_if_;
  std::string reason_;
  bool created_ = false;
  bool ready_ = false;
};

/// Sends `count` numbered datagrams to the group out of the host end of the veth pair.
void send_to_group(int count, std::uint16_t port) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(fd, 0);
  in_addr iface{};
  inet_pton(AF_INET, host_address().c_str(), &iface);
  ASSERT_EQ(setsockopt(fd, IPPROTO_IP, IP_MULTICAST_IF, &iface, sizeof(iface)), 0)
      << std::strerror(errno);
  sockaddr_in target{};
  target.sin_family = AF_INET;
  target.sin_port = htons(port);
  inet_pton(AF_INET, kGroup, &target.sin_addr);
  for (int i = 0; i < count; ++i) {
    std::vector<std::uint8_t> payload(1206, static_cast<std::uint8_t>(i));
    EXPECT_EQ(sendto(fd, payload.data(), payload.size(), 0, reinterpret_cast<sockaddr*>(&target),
                     sizeof(target)),
              static_cast<ssize_t>(payload.size()))
        << std::strerror(errno);
  }
  close(fd);
}

/// Receives until `count` datagrams arrived or a 2 s wait passed without any.
std::vector<UdpDatagram> collect(UdpReceiver& receiver, std::size_t count,
                                 std::vector<std::vector<std::uint8_t>>& payloads) {
  std::vector<UdpDatagram> got;
  while (got.size() < count) {
    auto batch = receiver.receive(2000);
    EXPECT_TRUE(batch.has_value());
    if (!batch || batch->empty()) break;
    for (const UdpDatagram& d : *batch) {
      got.push_back(d);
      payloads.emplace_back(d.payload.begin(), d.payload.end());
    }
  }
  return got;
}

TEST(UdpReceiverMulticast, JoinsTheGroupOnTheConfiguredInterface) {
  const VethNamespace veth;
  if (!veth.ready()) GTEST_SKIP() << veth.reason();

  UdpReceiverOptions options;
  options.bind_address = "0.0.0.0";
  options.port = kPort;
  options.multicast_group = kGroup;
  options.multicast_interface = namespace_address();
  options.source = IpAddress::v4(10, 213, subnet_octet(), 1);
  auto receiver = veth.open_inside(options);
  ASSERT_TRUE(receiver.has_value()) << receiver.error();

  constexpr int kCount = 20;
  send_to_group(kCount, kPort);
  std::vector<std::vector<std::uint8_t>> payloads;
  const std::vector<UdpDatagram> got = collect(*receiver, kCount, payloads);
  ASSERT_EQ(got.size(), static_cast<std::size_t>(kCount));
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].destination, IpAddress::v4(239, 255, 77, 1));
    EXPECT_EQ(got[i].source, IpAddress::v4(10, 213, subnet_octet(), 1));
    ASSERT_EQ(payloads[i].size(), 1206u);
    EXPECT_EQ(payloads[i][0], static_cast<std::uint8_t>(i));
    EXPECT_GT(got[i].capture_ns, 0);
  }
  EXPECT_EQ(receiver->counters().accepted, static_cast<std::uint64_t>(kCount));
  EXPECT_EQ(receiver->counters().missing_timestamps, 0u);
}

TEST(UdpReceiverMulticast, WithoutTheJoinNothingArrives) {
  const VethNamespace veth;
  if (!veth.ready()) GTEST_SKIP() << veth.reason();

  // Same namespace and port, but no membership: the group's traffic is not delivered.
  UdpReceiverOptions options;
  options.bind_address = "0.0.0.0";
  options.port = kPort;
  auto receiver = veth.open_inside(options);
  ASSERT_TRUE(receiver.has_value()) << receiver.error();
  send_to_group(5, kPort);
  // A unicast datagram sent after the group's ones marks the end of what could arrive.
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in target{};
  target.sin_family = AF_INET;
  target.sin_port = htons(kPort);
  inet_pton(AF_INET, namespace_address().c_str(), &target.sin_addr);
  const std::uint8_t marker[4] = {0xEE, 0xEE, 0xEE, 0xEE};
  sendto(fd, marker, sizeof(marker), 0, reinterpret_cast<sockaddr*>(&target), sizeof(target));
  close(fd);
  std::vector<std::vector<std::uint8_t>> payloads;
  const std::vector<UdpDatagram> got = collect(*receiver, 1, payloads);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(payloads[0].size(), sizeof(marker));
  EXPECT_EQ(got[0].destination, IpAddress::v4(10, 213, subnet_octet(), 2));
  auto more = receiver->receive(0);
  ASSERT_TRUE(more.has_value());
  EXPECT_TRUE(more->empty());
  EXPECT_EQ(receiver->counters().received, 1u);
}

}  // namespace
