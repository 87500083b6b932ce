/// create_dds_domain and the host facts the plan needs (interfaces, environment); the plan
/// itself is in dds_network.cpp. The receive sockets are rebound through the bind() of
/// dds_bind.cpp, active on this thread during dds_create_domain only.
#include <arpa/inet.h>
#include <dds/dds.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "dds_bind.hpp"
#include "liod/publish/dds_network.hpp"

namespace liod::publish {

std::vector<NetworkInterfaceInfo> list_network_interfaces() {
  std::vector<NetworkInterfaceInfo> out;
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) != 0) return out;
  for (const ifaddrs* a = list; a != nullptr; a = a->ifa_next) {
    if (a->ifa_addr == nullptr || a->ifa_addr->sa_family != AF_INET) continue;
    char text[INET_ADDRSTRLEN] = {};
    const auto* sin = reinterpret_cast<const sockaddr_in*>(a->ifa_addr);
    if (::inet_ntop(AF_INET, &sin->sin_addr, text, sizeof text) == nullptr) continue;
    out.push_back({.name = a->ifa_name,
                   .ipv4 = text,
                   .up = (a->ifa_flags & IFF_UP) != 0,
                   .loopback = (a->ifa_flags & IFF_LOOPBACK) != 0,
                   .multicast = (a->ifa_flags & IFF_MULTICAST) != 0});
  }
  ::freeifaddrs(list);
  return out;
}

namespace {
std::optional<std::string> getenv_string(const char* name) {
  const char* v = std::getenv(name);
  if (v == nullptr) return std::nullopt;
  return std::string(v);
}

std::optional<std::string> read_text_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
}  // namespace

DdsEnvironment DdsEnvironment::from_process() {
  return {.ros_domain_id = getenv_string("ROS_DOMAIN_ID"),
          .cyclonedds_uri = getenv_string("CYCLONEDDS_URI"),
          .read_file = &read_text_file};
}

std::expected<std::int32_t, std::string> create_dds_domain(const DdsNetworkPlan& plan) {
  detail::BindRedirect redirect;
  std::optional<detail::ScopedBindRedirect> scope;
  if (plan.binds_interface() &&
      ::inet_pton(AF_INET, plan.interface_ipv4.c_str(), &redirect.unicast) == 1) {
    redirect.device = plan.interface_name;
    scope.emplace(redirect);
  }
  const dds_entity_t domain = dds_create_domain(plan.domain_id, plan.cyclone_config.c_str());
  scope.reset();
  if (domain == DDS_RETCODE_PRECONDITION_NOT_MET) return 0;  // exists in this process already
  if (domain < 0) {
    return std::unexpected("creating DDS domain " + std::to_string(plan.domain_id) +
                           " failed: " + dds_strretcode(domain) + " (Cyclone configuration '" +
                           plan.cyclone_config + "'; Cyclone's own message is on stderr)");
  }
  return domain;
}

}  // namespace liod::publish
