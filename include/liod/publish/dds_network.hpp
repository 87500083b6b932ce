#pragma once
/// @file dds_network.hpp
/// Where liod's DDS traffic goes: the domain, the network interface, multicast and unicast peers,
/// decided from liod's keys (PublisherConfig), the environment (ROS_DOMAIN_ID, CYCLONEDDS_URI) and
/// the host's interfaces, and the Cyclone DDS configuration string that carries the decision to
/// dds_create_domain. DdsPublisher::create calls plan_dds_network and create_dds_domain; the plan
/// is pure (no environment or socket access: its inputs are passed in) so that it is tested alone.
///
/// Precedence (each setting on its own; the plan names the source of each in summary()):
///   domain      publish.domain_id when set (0..232) > ROS_DOMAIN_ID (0..232; empty counts as
///               unset) > 0. Both set and different: a warning, the key wins. An unparseable or
///               out-of-range ROS_DOMAIN_ID is an error naming it. A `<Domain id="N">` section of
///               CYCLONEDDS_URI for another domain is ignored by Cyclone: a warning says so.
///   interface   publish.dds_interface (a name or an IPv4 address of this host) > the interface(s)
///               CYCLONEDDS_URI selects (General/Interfaces/NetworkInterface or the deprecated
///               General/NetworkInterfaceAddress) > liod's choice: the first interface (in the
///               kernel's order) that is up, not loopback, multicast-capable, with an IPv4 address
///               (a warning when there are several), else the first up non-loopback one, else
///               loopback. Cyclone adds rather than replaces interfaces across configuration
///               sources, so the key and a CYCLONEDDS_URI naming another interface is an error;
///               naming the same one is fine. An unknown name or address is an error naming the
///               source and the host's interfaces.
///   multicast   publish.dds_multicast other than auto > CYCLONEDDS_URI's General/AllowMulticast >
///               Cyclone's default ("default": true on wired, spdp on WiFi). Key and URI both set
///               and different: a warning, the key wins (liod's fragment comes last).
///   peers       publish.dds_peers are added to CYCLONEDDS_URI's Discovery/Peers (both apply).
///               Multicast disabled needs unicast discovery: liod then sets ParticipantIndex auto
///               (unless CYCLONEDDS_URI sets it) so that peers find each other's ports, and warns
///               when there are no peers at all (then only this host's participants are found).
/// Cyclone's configuration string is CYCLONEDDS_URI (as given) followed by liod's XML fragment;
/// Cyclone reads the sources in order, a later single-valued setting overriding an earlier one.
///
/// Sockets: Cyclone 0.10 binds its unicast receive sockets (discovery and data) to 0.0.0.0 and
/// its transmit sockets to the interface address. When the interface is known (one interface,
/// IPv4), create_dds_domain rebinds: the unicast receive sockets bind the interface address, and
/// the multicast receive sockets (which must bind 0.0.0.0 for Linux to deliver group traffic to
/// them) are restricted to the interface with SO_BINDTODEVICE and IP_MULTICAST_ALL off. With
/// multicast disabled no socket binds 0.0.0.0. See src/publish/DDS_NETWORK.md.
///
/// Thread-safety: plan_dds_network and list_network_interfaces are reentrant; create_dds_domain
/// redirects binds of the calling thread only, during the call.

#include <cstdint>
#include <expected>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "liod/publish/publisher_config.hpp"

namespace liod::publish {

/// One IPv4 address of a network interface of this host.
struct NetworkInterfaceInfo {
  std::string name;  ///< "eth0"
  std::string ipv4;  ///< "10.0.0.2"
  bool up = false;
  bool loopback = false;
  bool multicast = false;
};

/// The host's interfaces with an IPv4 address (getifaddrs order), one entry per address.
std::vector<NetworkInterfaceInfo> list_network_interfaces();

/// The environment variables the plan reads (nullopt: unset).
struct DdsEnvironment {
  std::optional<std::string> ros_domain_id;
  std::optional<std::string> cyclonedds_uri;
  /// The text of a file named by CYCLONEDDS_URI (path without "file://"), nullopt if unreadable;
  /// nullptr: no file can be read (a CYCLONEDDS_URI naming one is an error). from_process() sets
  /// one that reads the file.
  std::optional<std::string> (*read_file)(const std::string& path) = nullptr;
  static DdsEnvironment from_process();  ///< getenv, and a read_file that reads the file
};

/// The decided network settings of one participant.
struct DdsNetworkPlan {
  std::uint32_t domain_id = 0;
  std::string domain_source;       ///< "publish.domain_id", "ROS_DOMAIN_ID" or "default"
  std::string interface_name;      ///< empty when Cyclone decides (several, or autodetermine)
  std::string interface_ipv4;      ///< empty likewise
  std::string interface_source;    ///< "publish.dds_interface", "CYCLONEDDS_URI", "liod's choice"
  std::string multicast;           ///< Cyclone's AllowMulticast value in effect, e.g. "false"
  std::string multicast_source;    ///< "publish.dds_multicast", "CYCLONEDDS_URI", "Cyclone default"
  std::vector<std::string> peers;  ///< liod's peers (CYCLONEDDS_URI's are not listed)
  std::string cyclone_config;      ///< the string passed to dds_create_domain
  std::vector<std::string> warnings;
  /// True when the receive sockets are rebound to interface_ipv4 / interface_name.
  [[nodiscard]] bool binds_interface() const { return !interface_ipv4.empty(); }
  /// One line for the startup log: domain, interface (name, address), multicast, peers, sockets,
  /// each with its source.
  [[nodiscard]] std::string summary() const;
};

/// Decides the settings from the keys, the environment and the interfaces (see the file comment).
/// Errors name the key or variable and the value.
std::expected<DdsNetworkPlan, std::string> plan_dds_network(
    const PublisherConfig& config, const DdsEnvironment& env,
    std::span<const NetworkInterfaceInfo> interfaces);

/// Creates the Cyclone domain of the plan (dds_create_domain with plan.cyclone_config), binding
/// the receive sockets as the file comment says. Returns the domain entity, or 0 when the domain
/// already existed in this process (created by another participant: its configuration stays and
/// the plan's settings do not apply; the caller warns), or the error.
std::expected<std::int32_t, std::string> create_dds_domain(const DdsNetworkPlan& plan);

}  // namespace liod::publish
