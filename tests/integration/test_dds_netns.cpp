// DDS on a robot computer with two network cards: a "robot" network namespace with two veth
// links (r0: the robot network, r1: the LiDAR's port), their peers in a "peer" namespace. A
// DdsPublisher configured for r0 is created by a thread that entered the robot namespace (its
// sockets and Cyclone's threads live there); liod-echo in the peer namespace, on p0, must receive
// the odometry, and `ss` in the robot namespace must show no socket of this process bound to
// 0.0.0.0 (but for the multicast receive sockets, which must be and are restricted to r0 with
// SO_BINDTODEVICE) nor to r1's address. Needs root (ip netns, veth); skips loudly otherwise.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "liod/publish/dds_publisher.hpp"
#include "process_helpers.hpp"

namespace {

using liod::publish::DdsEnvironment;
using liod::publish::DdsMulticast;
using liod::publish::DdsPublisher;
using liod::publish::PublisherConfig;
using liod::publish::Stream;
namespace ts = liod::test_support;

int shell(const std::string& command) {
  return std::system(("timeout 10 " + command + " >/dev/null 2>&1").c_str());
}

std::string capture(const std::string& command) {
  std::string out;
  if (FILE* p = ::popen(("timeout 10 " + command + " 2>&1").c_str(), "r")) {
    char buf[512];
    while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
    ::pclose(p);
  }
  return out;
}

/// Subnets 10.214.S.0/24 (robot network) and 10.215.S.0/24 (LiDAR port), S from the pid.
std::string subnet(int net) {
  return "10." + std::to_string(214 + net) + "." + std::to_string(getpid() % 250) + ".";
}

class TwoNicNamespaces {
 public:
  TwoNicNamespaces() {
    const std::string id = std::to_string(getpid());
    robot_ = "liodr" + id;
    peer_ = "liodp" + id;
    for (int i = 0; i < 2; ++i) {
      robot_if_[i] = "lr" + id + "n" + std::to_string(i);
      peer_if_[i] = "lp" + id + "n" + std::to_string(i);
    }
    if (shell("ip netns add " + robot_) != 0) {
      reason_ = "'ip netns add' is not permitted here (needs root / CAP_SYS_ADMIN and iproute2)";
      return;
    }
    created_robot_ = true;
    if (shell("ip netns add " + peer_) != 0) {
      reason_ = "'ip netns add' of a second namespace failed";
      return;
    }
    created_peer_ = true;
    const std::string in_robot = "ip netns exec " + robot_ + " ";
    const std::string in_peer = "ip netns exec " + peer_ + " ";
    std::vector<std::string> steps = {in_robot + "ip link set lo up",
                                      in_peer + "ip link set lo up"};
    for (int i = 0; i < 2; ++i) {
      steps.push_back(in_robot + "ip link add " + robot_if_[i] + " type veth peer name " +
                      peer_if_[i]);
      steps.push_back(in_robot + "ip link set " + peer_if_[i] + " netns " + peer_);
      steps.push_back(in_robot + "ip addr add " + subnet(i) + "1/24 dev " + robot_if_[i]);
      steps.push_back(in_robot + "ip link set " + robot_if_[i] + " up");
      steps.push_back(in_peer + "ip addr add " + subnet(i) + "2/24 dev " + peer_if_[i]);
      steps.push_back(in_peer + "ip link set " + peer_if_[i] + " up");
    }
    for (const std::string& step : steps) {
      if (shell(step) != 0) {
        reason_ = "setting up the namespaces failed at: " + step;
        return;
      }
    }
    ready_ = true;
  }
  TwoNicNamespaces(const TwoNicNamespaces&) = delete;
  TwoNicNamespaces& operator=(const TwoNicNamespaces&) = delete;
  ~TwoNicNamespaces() {
    if (created_peer_) shell("ip netns del " + peer_);
    if (created_robot_) shell("ip netns del " + robot_);
  }

  [[nodiscard]] bool ready() const { return ready_; }
  [[nodiscard]] const std::string& reason() const { return reason_; }
  [[nodiscard]] const std::string& robot() const { return robot_; }
  [[nodiscard]] const std::string& peer() const { return peer_; }
  [[nodiscard]] const std::string& robot_if(int i) const { return robot_if_[i]; }
  [[nodiscard]] const std::string& peer_if(int i) const { return peer_if_[i]; }

  /// Runs f() on a thread inside the robot namespace.
  template <typename F>
  void in_robot(F&& f) const {
    std::thread inside([&] {
      const int fd = ::open(("/var/run/netns/" + robot_).c_str(), O_RDONLY | O_CLOEXEC);
      const bool entered = fd >= 0 && ::setns(fd, CLONE_NEWNET) == 0;
      if (fd >= 0) ::close(fd);
      if (entered) f();
    });
    inside.join();
  }

 private:
  std::string robot_, peer_;
  std::string robot_if_[2], peer_if_[2];
  std::string reason_;
  bool created_robot_ = false, created_peer_ = false, ready_ = false;
};

/// The local addresses ("10.214.5.1:7410", "0.0.0.0%lr12n0:7400") of this process's UDP sockets
/// in the robot namespace.
std::vector<std::string> bound_addresses(const TwoNicNamespaces& ns, std::string& listing) {
  listing = capture("ip netns exec " + ns.robot() + " ss -uanp");
  std::vector<std::string> out;
  std::istringstream lines(listing);
  std::string line;
  const std::string me = "pid=" + std::to_string(getpid()) + ",";
  while (std::getline(lines, line)) {
    if (line.find(me) == std::string::npos) continue;
    std::istringstream fields(line);
    std::string state, recv_q, send_q, local;
    fields >> state >> recv_q >> send_q >> local;
    out.push_back(local);
  }
  return out;
}

/// The peer's Cyclone configuration (liod-echo's CYCLONEDDS_URI) on p0.
std::string peer_config(const TwoNicNamespaces& ns, bool multicast) {
  std::string xml =
      "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"" +
      ns.peer_if(0) + "\"/></Interfaces><AllowMulticast>" + (multicast ? "true" : "false") +
      "</AllowMulticast></General>";
  if (!multicast) {
    xml += "<Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer address=\"" +
           subnet(0) + "1\"/></Peers></Discovery>";
  }
  return xml + "</Domain></CycloneDDS>";
}

class DdsNetnsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!ns_.ready()) GTEST_SKIP() << "SKIPPED: two-NIC network namespaces: " << ns_.reason();
  }

  /// Creates the publisher in the robot namespace, checks its sockets with `check`, and has
  /// liod-echo on the peer side receive 3 poses.
  void run(PublisherConfig config, bool peer_multicast, bool expect_device_bound_any) {
    config.publish_tf = false;
    config.publish_imu_rate = false;
    config.publish_diagnostics = false;
    std::optional<std::expected<DdsPublisher, std::string>> made;
    ns_.in_robot([&] {
      made =
          DdsPublisher::create(config, DdsEnvironment{}, liod::publish::list_network_interfaces());
    });
    ASSERT_TRUE(made.has_value()) << "could not enter the robot namespace";
    ASSERT_TRUE(made->has_value()) << made->error();
    DdsPublisher& pub = **made;
    const auto& net = pub.network();
    EXPECT_EQ(net.interface_name, ns_.robot_if(0)) << net.summary();
    EXPECT_EQ(net.interface_ipv4, subnet(0) + "1") << net.summary();
    EXPECT_TRUE(net.binds_interface()) << net.summary();

    std::string listing;
    const auto bound = bound_addresses(ns_, listing);
    std::printf("%s\nUDP sockets of this process in the robot namespace:\n", net.summary().c_str());
    for (const std::string& local : bound) std::printf("  %s\n", local.c_str());
    ASSERT_FALSE(bound.empty()) << "no UDP socket of this process in the robot namespace:\n"
                                << listing;
    int on_address = 0, on_device = 0;
    for (const std::string& local : bound) {
      if (local.starts_with(subnet(0) + "1:")) {
        ++on_address;
      } else if (local.starts_with("0.0.0.0%" + ns_.robot_if(0) + ":")) {
        ++on_device;
      } else {
        ADD_FAILURE() << "socket bound to " << local << " (not " << subnet(0) << "1 nor 0.0.0.0 on "
                      << ns_.robot_if(0) << "):\n"
                      << listing;
      }
    }
    EXPECT_GE(on_address, 2) << listing;  // unicast receive (discovery, data) and transmit
    if (expect_device_bound_any) {
      EXPECT_GE(on_device, 1) << "no multicast receive socket on " << ns_.robot_if(0) << ":\n"
                              << listing;
    } else {
      EXPECT_EQ(on_device, 0) << listing;
    }

    const auto log = std::filesystem::temp_directory_path() /
                     ("liod_dds_netns_echo_" + std::to_string(getpid()) + ".log");
    const pid_t echo =
        ts::spawn({"/usr/sbin/ip", "netns", "exec", ns_.peer(), LIOD_ECHO_BIN, "--domain",
                   std::to_string(config.domain_id), "--count", "3", "--timeout", "20", "--quiet"},
                  log, {"CYCLONEDDS_URI=" + peer_config(ns_, peer_multicast)});
    ASSERT_GT(echo, 0);
    const bool matched = pub.wait_for_subscribers(Stream::kOdometry, 1, std::chrono::seconds(20));
    EXPECT_TRUE(matched) << "liod-echo on " << ns_.peer_if(0) << " never matched";
    liod::publish::OdometryMessage msg;
    for (int i = 0; i < 5 && matched; ++i) {
      msg.stamp_ns = 1'000'000'000LL + i * 100'000'000LL;
      msg.p_odom_base_m = {0.1 * i, 0.0, 0.0};
      ASSERT_TRUE(pub.publish_odometry(msg).has_value());
    }
    EXPECT_TRUE(pub.flush(std::chrono::seconds(5)));
    int status = ts::wait_child(echo, std::chrono::seconds(30));
    if (status == -1) {
      ::kill(echo, SIGKILL);
      ::waitpid(echo, &status, 0);
      ADD_FAILURE() << "liod-echo did not finish";
    }
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
        << "liod-echo status " << status << ":\n"
        << ts::slurp(log);
    std::filesystem::remove(log);
  }

  TwoNicNamespaces ns_;
};

TEST_F(DdsNetnsTest, UnicastOnlyBindsNothingButTheInterfaceAddress) {
  PublisherConfig c;
  c.domain_id = 11;
  c.dds_interface = ns_.robot_if(0);  // by name
  c.dds_multicast = DdsMulticast::kDisabled;
  c.dds_peers = subnet(0) + "2";
  run(c, false, false);
}

TEST_F(DdsNetnsTest, MulticastReceiveIsBoundToTheInterfaceDevice) {
  PublisherConfig c;
  c.domain_id = 12;
  c.dds_interface = subnet(0) + "1";  // by address
  c.dds_multicast = DdsMulticast::kEnabled;
  run(c, true, true);
}

TEST_F(DdsNetnsTest, AnUnknownInterfaceIsAnErrorListingTheHostsInterfaces) {
  PublisherConfig c;
  c.dds_interface = "nosuch0";
  std::optional<std::expected<DdsPublisher, std::string>> made;
  ns_.in_robot([&] {
    made = DdsPublisher::create(c, DdsEnvironment{}, liod::publish::list_network_interfaces());
  });
  ASSERT_TRUE(made.has_value());
  ASSERT_FALSE(made->has_value());
  EXPECT_NE(made->error().find("publish.dds_interface 'nosuch0'"), std::string::npos)
      << made->error();
  EXPECT_NE(made->error().find(ns_.robot_if(1)), std::string::npos) << made->error();
}

}  // namespace
