// plan_dds_network: the precedence of liod's keys, ROS_DOMAIN_ID and CYCLONEDDS_URI, the
// interface choice and the Cyclone configuration string; the shipped config/cyclonedds.xml with
// liod's keys, and accepted by Cyclone.
#include <dds/dds.h>
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "liod/publish/dds_network.hpp"

namespace {

using liod::publish::DdsEnvironment;
using liod::publish::DdsMulticast;
using liod::publish::DdsNetworkPlan;
using liod::publish::NetworkInterfaceInfo;
using liod::publish::plan_dds_network;
using liod::publish::PublisherConfig;

/// The files the fake environment's CYCLONEDDS_URI names.
std::map<std::string, std::string>& files() {
  static std::map<std::string, std::string> f;
  return f;
}
std::optional<std::string> read_fake(const std::string& path) {
  const auto it = files().find(path);
  if (it != files().end()) return it->second;
  std::ifstream in(path);  // real files (the shipped configuration)
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

const std::vector<NetworkInterfaceInfo> kRobot = {
    {.name = "lo", .ipv4 = "127.0.0.1", .up = true, .loopback = true, .multicast = false},
    {.name = "eth0", .ipv4 = "192.168.1.10", .up = true, .loopback = false, .multicast = true},
    {.name = "eth1", .ipv4 = "192.168.2.1", .up = true, .loopback = false, .multicast = true},
};
const std::vector<NetworkInterfaceInfo> kSingleNic = {kRobot[0], kRobot[1]};

DdsEnvironment env(std::optional<std::string> domain, std::optional<std::string> uri) {
  return {.ros_domain_id = std::move(domain),
          .cyclonedds_uri = std::move(uri),
          .read_file = &read_fake};
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

std::string warnings(const DdsNetworkPlan& p) {
  std::string w;
  for (const auto& x : p.warnings) w += x + "\n";
  return w;
}

TEST(DdsNetworkPlan, DefaultsOnASingleNicRobotUseItsInterfaceDomainZeroAndCycloneMulticast) {
  const auto p = plan_dds_network(PublisherConfig{}, env({}, {}), kSingleNic);
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->domain_id, 0U);
  EXPECT_EQ(p->domain_source, "default");
  EXPECT_EQ(p->interface_name, "eth0");
  EXPECT_EQ(p->interface_ipv4, "192.168.1.10");
  EXPECT_EQ(p->interface_source, "liod's choice");
  EXPECT_EQ(p->multicast, "default");
  EXPECT_TRUE(p->warnings.empty()) << warnings(*p);
  EXPECT_EQ(p->cyclone_config,
            "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface "
            "name=\"eth0\"/></Interfaces></General></Domain></CycloneDDS>");
  EXPECT_TRUE(contains(p->summary(),
                       "DDS domain 0 (default), interface eth0 192.168.1.10 "
                       "(liod's choice), multicast default (Cyclone default)"))
      << p->summary();
  EXPECT_TRUE(contains(p->summary(), "receive sockets bound to 192.168.1.10")) << p->summary();
}

TEST(DdsNetworkPlan, TwoCandidateInterfacesWarnAndTheFirstIsUsed) {
  const auto p = plan_dds_network(PublisherConfig{}, env({}, {}), kRobot);
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->interface_name, "eth0");
  ASSERT_EQ(p->warnings.size(), 1U) << warnings(*p);
  EXPECT_TRUE(contains(p->warnings[0], "eth0 192.168.1.10, eth1 192.168.2.1"));
  EXPECT_TRUE(contains(p->warnings[0], "publish.dds_interface"));
}

TEST(DdsNetworkPlan, OnlyLoopbackFallsBackToIt) {
  const auto p = plan_dds_network(PublisherConfig{}, env({}, {}), {kRobot.begin(), 1});
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->interface_name, "lo");
}

TEST(DdsNetworkPlan, DomainKeyBeatsRosDomainIdWhichBeatsTheDefault) {
  PublisherConfig c;
  auto p = plan_dds_network(c, env("7", {}), kSingleNic);
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->domain_id, 7U);
  EXPECT_EQ(p->domain_source, "ROS_DOMAIN_ID");
  EXPECT_TRUE(p->warnings.empty());
  c.domain_id = 5;
  p = plan_dds_network(c, env("7", {}), kSingleNic);
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->domain_id, 5U);
  EXPECT_EQ(p->domain_source, "publish.domain_id");
  ASSERT_EQ(p->warnings.size(), 1U);
  EXPECT_EQ(p->warnings[0], "publish.domain_id 5 overrides ROS_DOMAIN_ID=7 from the environment");
  p = plan_dds_network(c, env("5", {}), kSingleNic);  // agree: no warning
  ASSERT_TRUE(p) << p.error();
  EXPECT_TRUE(p->warnings.empty());
  p = plan_dds_network(PublisherConfig{}, env("", {}), kSingleNic);  // empty counts as unset
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->domain_source, "default");
}

TEST(DdsNetworkPlan, BadDomainsAreErrorsNamingTheirSource) {
  for (const std::string bad : {"abc", "300", "-1", "7x"}) {
    const auto p = plan_dds_network(PublisherConfig{}, env(bad, {}), kSingleNic);
    ASSERT_FALSE(p) << bad;
    EXPECT_EQ(p.error(), "ROS_DOMAIN_ID='" + bad + "' (environment) is not an integer 0..232");
  }
  PublisherConfig c;
  c.domain_id = 233;
  const auto p = plan_dds_network(c, env({}, {}), kSingleNic);
  ASSERT_FALSE(p);
  EXPECT_TRUE(contains(p.error(), "domain_id 233 is out of range")) << p.error();
}

TEST(DdsNetworkPlan, InterfaceByNameOrAddressAndUnknownOnesAreErrors) {
  PublisherConfig c;
  c.dds_interface = "192.168.2.1";
  auto p = plan_dds_network(c, env({}, {}), kRobot);
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->interface_name, "eth1");
  EXPECT_EQ(p->interface_source, "publish.dds_interface");
  EXPECT_TRUE(p->warnings.empty()) << warnings(*p);  // chosen: no "several" warning
  EXPECT_TRUE(contains(p->cyclone_config, "<NetworkInterface name=\"eth1\"/>"));
  c.dds_interface = "wlan0";
  p = plan_dds_network(c, env({}, {}), kRobot);
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error(),
            "publish.dds_interface 'wlan0': no network interface of this host has that name or "
            "IPv4 address (interfaces: lo 127.0.0.1, eth0 192.168.1.10, eth1 192.168.2.1)");
}

TEST(DdsNetworkPlan, CycloneddsUriInterfaceIsUsedWhenTheKeyIsUnsetAndConflictsAreErrors) {
  files()["/etc/x/cdds.xml"] =
      "<CycloneDDS><Domain id=\"any\"><General><Interfaces>\n"
      "<!-- <NetworkInterface name=\"eth0\"/> -->\n"
      "<NetworkInterface name='eth1' priority=\"1\"/></Interfaces></General></Domain>"
      "</CycloneDDS>";
  auto p = plan_dds_network(PublisherConfig{}, env({}, "file:///etc/x/cdds.xml"), kRobot);
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->interface_name, "eth1");
  EXPECT_EQ(p->interface_ipv4, "192.168.2.1");
  EXPECT_EQ(p->interface_source, "CYCLONEDDS_URI");
  EXPECT_EQ(p->cyclone_config, "file:///etc/x/cdds.xml");  // nothing of liod's to add
  PublisherConfig c;
  c.dds_interface = "eth1";  // the same: fine, not named twice
  p = plan_dds_network(c, env({}, "file:///etc/x/cdds.xml"), kRobot);
  ASSERT_TRUE(p) << p.error();
  EXPECT_FALSE(contains(p->cyclone_config, "NetworkInterface name=\"eth1\""));
  c.dds_interface = "eth0";
  p = plan_dds_network(c, env({}, "file:///etc/x/cdds.xml"), kRobot);
  ASSERT_FALSE(p);
  EXPECT_TRUE(contains(p.error(),
                       "publish.dds_interface 'eth0' and CYCLONEDDS_URI's interface "
                       "'eth1' differ"))
      << p.error();
  files()["/etc/x/bad.xml"] =
      "<CycloneDDS><Domain><General><Interfaces><NetworkInterface name=\"eth7\"/>"
      "</Interfaces></General></Domain></CycloneDDS>";
  p = plan_dds_network(PublisherConfig{}, env({}, "/etc/x/bad.xml"), kRobot);
  ASSERT_FALSE(p);
  EXPECT_TRUE(contains(p.error(), "CYCLONEDDS_URI names the network interface 'eth7'"))
      << p.error();
  p = plan_dds_network(PublisherConfig{}, env({}, "file:///nonexistent.xml"), kRobot);
  ASSERT_FALSE(p);
  EXPECT_TRUE(contains(p.error(), "cannot read the file '/nonexistent.xml'")) << p.error();
}

TEST(DdsNetworkPlan, MulticastKeyOverridesTheUriAndUnicastOnlyGetsFixedPortsAndPeers) {
  const std::string uri =
      "<CycloneDDS><Domain id=\"any\"><General><AllowMulticast>spdp,asm</AllowMulticast>"
      "</General></Domain></CycloneDDS>";
  auto p = plan_dds_network(PublisherConfig{}, env({}, uri), kSingleNic);
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->multicast, "spdp,asm");
  EXPECT_EQ(p->multicast_source, "CYCLONEDDS_URI");
  PublisherConfig c;
  c.dds_multicast = DdsMulticast::kDisabled;
  c.dds_peers = " 192.168.1.20, robot-2 ,";
  p = plan_dds_network(c, env({}, uri), kSingleNic);
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->multicast, "false");
  EXPECT_EQ(p->peers, (std::vector<std::string>{"192.168.1.20", "robot-2"}));
  ASSERT_EQ(p->warnings.size(), 1U) << warnings(*p);
  EXPECT_EQ(p->warnings[0],
            "publish.dds_multicast (AllowMulticast false) overrides CYCLONEDDS_URI's "
            "AllowMulticast spdp,asm");
  // liod's fragment comes after the URI's (later sources override earlier ones).
  const auto frag = p->cyclone_config.find(",<CycloneDDS>");
  ASSERT_NE(frag, std::string::npos) << p->cyclone_config;
  EXPECT_EQ(p->cyclone_config.substr(0, frag), uri);
  EXPECT_TRUE(contains(p->cyclone_config, "<AllowMulticast>false</AllowMulticast>"));
  EXPECT_TRUE(contains(p->cyclone_config, "<ParticipantIndex>auto</ParticipantIndex>"));
  EXPECT_TRUE(contains(p->cyclone_config,
                       "<Peers><Peer address=\"192.168.1.20\"/><Peer "
                       "address=\"robot-2\"/></Peers>"));
  c.dds_peers = "";
  p = plan_dds_network(c, env({}, {}), kSingleNic);
  ASSERT_TRUE(p) << p.error();
  ASSERT_EQ(p->warnings.size(), 1U) << warnings(*p);
  EXPECT_TRUE(contains(p->warnings[0], "no peers")) << p->warnings[0];
  c.dds_peers = "10.0.0.1, not a host";
  p = plan_dds_network(c, env({}, {}), kSingleNic);
  ASSERT_FALSE(p);
  EXPECT_TRUE(contains(p.error(), "publish.dds_peers")) << p.error();
}

TEST(DdsNetworkPlan, UriSectionForAnotherDomainIsReported) {
  const std::string uri = "<CycloneDDS><Domain id=\"3\"><General/></Domain></CycloneDDS>";
  const auto p = plan_dds_network(PublisherConfig{}, env("4", uri), kSingleNic);
  ASSERT_TRUE(p) << p.error();
  ASSERT_EQ(p->warnings.size(), 1U) << warnings(*p);
  EXPECT_TRUE(contains(p->warnings[0], "<Domain id=\"3\"> section: Cyclone ignores it in domain 4"))
      << p->warnings[0];
}

constexpr const char* kShipped = "file://" LIOD_SOURCE_DIR "/config/cyclonedds.xml";

TEST(DdsNetworkPlan, ShippedCycloneConfigWithLiodsKeys) {
  // As installed: the file leaves the interface to publish.dds_interface (or liod's choice).
  PublisherConfig c;
  auto p = plan_dds_network(c, env({}, kShipped), kRobot);
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->interface_source, "liod's choice");
  EXPECT_EQ(p->multicast_source, "CYCLONEDDS_URI");
  EXPECT_EQ(p->multicast, "default");
  c.dds_interface = "eth1";
  c.dds_multicast = DdsMulticast::kDisabled;
  c.dds_peers = "192.168.2.7";
  c.domain_id = 9;
  p = plan_dds_network(c, env("3", kShipped), kRobot);
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->domain_id, 9U);
  EXPECT_EQ(p->interface_name, "eth1");
  EXPECT_EQ(p->multicast, "false");
  // The file's ParticipantIndex auto stays: liod does not add its own.
  EXPECT_FALSE(contains(p->cyclone_config, "<ParticipantIndex>")) << p->cyclone_config;
  EXPECT_EQ(p->warnings.size(), 1U) << warnings(*p);  // only: domain key overrides ROS_DOMAIN_ID
}

TEST(DdsNetworkPlan, CycloneAcceptsTheShippedFileWithLiodsFragment) {
  PublisherConfig c;
  c.dds_interface = "lo";
  c.dds_multicast = DdsMulticast::kDisabled;
  c.dds_peers = "127.0.0.1";
  c.domain_id = 201;
  const auto p = plan_dds_network(c, env({}, kShipped), kRobot);
  ASSERT_TRUE(p) << p.error();
  const dds_entity_t domain = dds_create_domain(p->domain_id, p->cyclone_config.c_str());
  ASSERT_GT(domain, 0) << dds_strretcode(domain) << " for " << p->cyclone_config;
  EXPECT_EQ(dds_delete(domain), DDS_RETCODE_OK);
}

}  // namespace
