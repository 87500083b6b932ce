#include "liod/publish/dds_network.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <string_view>

namespace liod::publish {

namespace {

constexpr std::int32_t kMaxDomainId = 232;  ///< largest id whose RTPS ports fit 16 bits
/// Participant indices probed with unicast discovery (Cyclone's MaxAutoParticipantIndex).
constexpr int kMaxAutoParticipantIndex = 32;

/// What a CYCLONEDDS_URI's sources set, as far as the plan needs it.
struct UriSettings {
  struct Interface {
    std::string name, address;
    bool automatic = false;
    bool required = true;
  };
  std::vector<Interface> interfaces;
  std::optional<std::string> allow_multicast;  ///< the last one
  bool participant_index = false;              ///< Discovery/ParticipantIndex set
  std::size_t peers = 0;
  std::vector<std::string> domain_ids;  ///< the Domain id attributes seen
};

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(b, e - b + 1));
}

std::string strip_comments(std::string_view xml) {
  std::string out;
  std::size_t pos = 0;
  for (;;) {
    const auto b = xml.find("<!--", pos);
    if (b == std::string_view::npos) break;
    out.append(xml.substr(pos, b - pos));
    const auto e = xml.find("-->", b + 4);
    if (e == std::string_view::npos) return out;
    pos = e + 3;
  }
  out.append(xml.substr(pos));
  return out;
}

/// The value of attribute `name` in the tag text `tag` ("<X a="1" b='2'/>").
std::optional<std::string> attribute(std::string_view tag, std::string_view name) {
  std::size_t pos = 0;
  while ((pos = tag.find(name, pos)) != std::string_view::npos) {
    const bool starts = pos > 0 && (tag[pos - 1] == ' ' || tag[pos - 1] == '\t' ||
                                    tag[pos - 1] == '\n' || tag[pos - 1] == '\r');
    std::size_t p = pos + name.size();
    while (p < tag.size() && tag[p] == ' ') ++p;
    if (starts && p < tag.size() && tag[p] == '=') {
      ++p;
      while (p < tag.size() && tag[p] == ' ') ++p;
      if (p < tag.size() && (tag[p] == '"' || tag[p] == '\'')) {
        const auto e = tag.find(tag[p], p + 1);
        if (e != std::string_view::npos) return std::string(tag.substr(p + 1, e - p - 1));
      }
    }
    pos += name.size();
  }
  return std::nullopt;
}

/// Calls f(tag_text, element_text) for every element named `element` (element_text empty for a
/// self-closing tag).
template <typename F>
void for_each_element(std::string_view xml, std::string_view element, F&& f) {
  const std::string open = "<" + std::string(element);
  std::size_t pos = 0;
  while ((pos = xml.find(open, pos)) != std::string_view::npos) {
    const std::size_t after = pos + open.size();
    if (after >= xml.size() || !(xml[after] == ' ' || xml[after] == '>' || xml[after] == '/' ||
                                 xml[after] == '\t' || xml[after] == '\n')) {
      pos = after;
      continue;
    }
    const auto end = xml.find('>', after);
    if (end == std::string_view::npos) return;
    const std::string_view tag = xml.substr(pos, end - pos + 1);
    std::string text;
    if (tag.size() >= 2 && tag[tag.size() - 2] != '/') {
      const auto close = xml.find("</" + std::string(element), end);
      if (close != std::string_view::npos) text = trim(xml.substr(end + 1, close - end - 1));
    }
    f(tag, text);
    pos = end;
  }
}

void scan_xml(std::string_view raw, UriSettings& out) {
  const std::string xml = strip_comments(raw);
  for_each_element(xml, "NetworkInterface", [&](std::string_view tag, const std::string&) {
    UriSettings::Interface i;
    i.name = attribute(tag, "name").value_or("");
    i.address = attribute(tag, "address").value_or("");
    i.automatic = attribute(tag, "autodetermine").value_or("false") == "true";
    i.required = attribute(tag, "presence_required").value_or("true") != "false";
    out.interfaces.push_back(std::move(i));
  });
  for_each_element(xml, "NetworkInterfaceAddress", [&](std::string_view, const std::string& t) {
    if (!t.empty() && t != "auto") out.interfaces.push_back({.name = t, .address = t});
  });
  for_each_element(xml, "AllowMulticast",
                   [&](std::string_view, const std::string& t) { out.allow_multicast = t; });
  for_each_element(xml, "ParticipantIndex",
                   [&](std::string_view, const std::string&) { out.participant_index = true; });
  for_each_element(xml, "Peer", [&](std::string_view, const std::string&) { ++out.peers; });
  for_each_element(xml, "Domain", [&](std::string_view tag, const std::string&) {
    out.domain_ids.push_back(attribute(tag, "id").value_or("any"));
  });
}

/// Scans each source of a Cyclone configuration string: inline XML (starting with '<') or a
/// file (a path or file:// URI, up to the next comma).
std::expected<UriSettings, std::string> scan_uri(const std::string& uri,
                                                 const DdsEnvironment& env) {
  UriSettings out;
  std::size_t pos = 0;
  while (pos < uri.size()) {
    while (pos < uri.size() && (uri[pos] == ',' || uri[pos] == ' ' || uri[pos] == '\n')) ++pos;
    if (pos >= uri.size()) break;
    if (uri[pos] == '<') {
      // An inline fragment runs to the close of its first element (it may contain commas).
      const auto name_end = uri.find_first_of(" />", pos + 1);
      const std::string name = uri.substr(pos + 1, name_end - pos - 1);
      auto end = uri.find("</" + name, pos);
      end = end == std::string::npos ? uri.size() : uri.find('>', end);
      end = end == std::string::npos ? uri.size() : end + 1;
      scan_xml(std::string_view(uri).substr(pos, end - pos), out);
      pos = end;
      continue;
    }
    auto end = uri.find(',', pos);
    if (end == std::string::npos) end = uri.size();
    std::string path = trim(std::string_view(uri).substr(pos, end - pos));
    pos = end;
    if (path.starts_with("file://")) path = path.substr(7);
    const auto text = env.read_file ? env.read_file(path) : std::nullopt;
    if (!text) {
      return std::unexpected("CYCLONEDDS_URI='" + uri + "': cannot read the file '" + path + "'");
    }
    scan_xml(*text, out);
  }
  return out;
}

std::expected<std::int32_t, std::string> parse_domain(std::string_view text) {
  std::int32_t v = -1;
  const auto t = trim(text);
  const auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (ec != std::errc{} || p != t.data() + t.size() || v < 0 || v > kMaxDomainId) {
    return std::unexpected("is not an integer 0.." + std::to_string(kMaxDomainId));
  }
  return v;
}

std::expected<void, std::string> plan_domain(const PublisherConfig& c, const DdsEnvironment& env,
                                             const UriSettings& uri, DdsNetworkPlan& plan) {
  std::optional<std::int32_t> from_env;
  if (env.ros_domain_id && !trim(*env.ros_domain_id).empty()) {
    const auto d = parse_domain(*env.ros_domain_id);
    if (!d) {
      return std::unexpected("ROS_DOMAIN_ID='" + *env.ros_domain_id + "' (environment) " +
                             d.error());
    }
    from_env = *d;
  }
  if (c.domain_id > kMaxDomainId || c.domain_id < -1) {
    return std::unexpected("domain_id " + std::to_string(c.domain_id) +
                           " is out of range: allowed 0 to " + std::to_string(kMaxDomainId) +
                           ", or -1 for ROS_DOMAIN_ID");
  }
  if (c.domain_id >= 0) {
    plan.domain_id = static_cast<std::uint32_t>(c.domain_id);
    plan.domain_source = "publish.domain_id";
    if (from_env && *from_env != c.domain_id) {
      plan.warnings.push_back("publish.domain_id " + std::to_string(c.domain_id) +
                              " overrides ROS_DOMAIN_ID=" + std::to_string(*from_env) +
                              " from the environment");
    }
  } else if (from_env) {
    plan.domain_id = static_cast<std::uint32_t>(*from_env);
    plan.domain_source = "ROS_DOMAIN_ID";
  } else {
    plan.domain_id = 0;
    plan.domain_source = "default";
  }
  for (const auto& id : uri.domain_ids) {
    if (id != "any" && id != std::to_string(plan.domain_id)) {
      plan.warnings.push_back("CYCLONEDDS_URI has a <Domain id=\"" + id +
                              "\"> section: Cyclone ignores it in domain " +
                              std::to_string(plan.domain_id) + " (use id=\"any\")");
    }
  }
  return {};
}

std::string interface_list(std::span<const NetworkInterfaceInfo> interfaces) {
  std::string s;
  for (const auto& i : interfaces) s += (s.empty() ? "" : ", ") + i.name + " " + i.ipv4;
  return s.empty() ? "none with an IPv4 address" : s;
}

/// The interface with this name or IPv4 address.
const NetworkInterfaceInfo* find_interface(std::span<const NetworkInterfaceInfo> interfaces,
                                           const std::string& name_or_address) {
  for (const auto& i : interfaces) {
    if (i.name == name_or_address || i.ipv4 == name_or_address) return &i;
  }
  return nullptr;
}

/// liod's choice when nothing names an interface.
const NetworkInterfaceInfo* pick_interface(std::span<const NetworkInterfaceInfo> interfaces,
                                           DdsNetworkPlan& plan) {
  std::vector<const NetworkInterfaceInfo*> best;
  for (const auto& i : interfaces) {
    if (i.up && !i.loopback && i.multicast) best.push_back(&i);
  }
  if (best.size() > 1) {
    std::string names;
    for (const auto* i : best) names += (names.empty() ? "" : ", ") + i->name + " " + i->ipv4;
    plan.warnings.push_back("several network interfaces could carry DDS (" + names + "): using " +
                            best.front()->name +
                            "; set publish.dds_interface to choose (the LiDAR's port should "
                            "not carry the pose)");
  }
  if (!best.empty()) return best.front();
  for (const auto& i : interfaces) {
    if (i.up && !i.loopback) return &i;
  }
  for (const auto& i : interfaces) {
    if (i.loopback) return &i;
  }
  return nullptr;
}

std::expected<bool, std::string> plan_interface(const PublisherConfig& c, const UriSettings& uri,
                                                std::span<const NetworkInterfaceInfo> interfaces,
                                                DdsNetworkPlan& plan) {
  if (!c.dds_interface.empty()) {
    const auto* i = find_interface(interfaces, c.dds_interface);
    if (i == nullptr) {
      return std::unexpected("publish.dds_interface '" + c.dds_interface +
                             "': no network interface of this host has that name or IPv4 "
                             "address (interfaces: " +
                             interface_list(interfaces) + ")");
    }
    for (const auto& u : uri.interfaces) {
      const bool same = !u.automatic && (u.name.empty() || u.name == i->name) &&
                        (u.address.empty() || u.address == i->ipv4);
      if (!same) {
        return std::unexpected(
            "publish.dds_interface '" + c.dds_interface + "' and CYCLONEDDS_URI's interface '" +
            (u.automatic ? std::string("autodetermine") : u.name + u.address) +
            "' differ: Cyclone would use both; set the interface in one place only");
      }
    }
    if (!i->up) plan.warnings.push_back("publish.dds_interface " + i->name + " is down");
    plan.interface_name = i->name;
    plan.interface_ipv4 = i->ipv4;
    plan.interface_source = "publish.dds_interface";
    return uri.interfaces.empty();  // liod's fragment names it unless the URI already does
  }
  if (!uri.interfaces.empty()) {
    plan.interface_source = "CYCLONEDDS_URI";
    for (const auto& u : uri.interfaces) {
      if (u.automatic || !u.required) continue;
      const std::string what = u.name.empty() ? u.address : u.name;
      if (find_interface(interfaces, what) == nullptr) {
        return std::unexpected(
            "CYCLONEDDS_URI names the network interface '" + what +
            "', which this host does not have (interfaces: " + interface_list(interfaces) + ")");
      }
    }
    const auto& u = uri.interfaces.front();
    if (uri.interfaces.size() == 1 && !u.automatic) {
      const auto* i = find_interface(interfaces, u.name.empty() ? u.address : u.name);
      if (i != nullptr) {
        plan.interface_name = i->name;
        plan.interface_ipv4 = i->ipv4;
      }
    }
    return false;
  }
  const auto* i = pick_interface(interfaces, plan);
  if (i == nullptr) {
    return std::unexpected(
        "no network interface with an IPv4 address (not even loopback) for "
        "DDS; set publish.dds_interface");
  }
  plan.interface_name = i->name;
  plan.interface_ipv4 = i->ipv4;
  plan.interface_source = "liod's choice";
  return true;
}

std::string_view multicast_value(DdsMulticast m) {
  switch (m) {
    case DdsMulticast::kEnabled:
      return "true";
    case DdsMulticast::kDiscovery:
      return "spdp";
    case DdsMulticast::kDisabled:
      return "false";
    case DdsMulticast::kAuto:
      break;
  }
  return "default";
}

std::expected<std::vector<std::string>, std::string> split_peers(const std::string& list) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos <= list.size()) {
    auto end = list.find(',', pos);
    if (end == std::string::npos) end = list.size();
    const std::string p = trim(std::string_view(list).substr(pos, end - pos));
    if (!p.empty()) {
      const bool ok = std::all_of(p.begin(), p.end(), [](char ch) {
        return std::isalnum(static_cast<unsigned char>(ch)) != 0 || ch == '.' || ch == '-' ||
               ch == ':' || ch == '_';
      });
      if (!ok) {
        return std::unexpected("publish.dds_peers '" + list + "': '" + p +
                               "' is not an address or host name");
      }
      out.push_back(p);
    }
    pos = end + 1;
  }
  return out;
}

std::string xml_fragment(const DdsNetworkPlan& plan, bool name_interface, bool set_multicast,
                         bool set_participant_index) {
  std::string general, discovery;
  if (name_interface) {
    general += "<Interfaces><NetworkInterface name=\"" + plan.interface_name + "\"/></Interfaces>";
  }
  if (set_multicast) general += "<AllowMulticast>" + plan.multicast + "</AllowMulticast>";
  if (set_participant_index) {
    discovery += "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>" +
                 std::to_string(kMaxAutoParticipantIndex) + "</MaxAutoParticipantIndex>";
  }
  if (!plan.peers.empty()) {
    discovery += "<Peers>";
    for (const auto& p : plan.peers) discovery += "<Peer address=\"" + p + "\"/>";
    discovery += "</Peers>";
  }
  if (general.empty() && discovery.empty()) return {};
  std::string xml = "<CycloneDDS><Domain id=\"any\">";
  if (!general.empty()) xml += "<General>" + general + "</General>";
  if (!discovery.empty()) xml += "<Discovery>" + discovery + "</Discovery>";
  return xml + "</Domain></CycloneDDS>";
}

}  // namespace

std::expected<DdsNetworkPlan, std::string> plan_dds_network(
    const PublisherConfig& config, const DdsEnvironment& env,
    std::span<const NetworkInterfaceInfo> interfaces) {
  DdsNetworkPlan plan;
  const std::string uri = env.cyclonedds_uri ? trim(*env.cyclonedds_uri) : std::string();
  UriSettings from_uri;
  if (!uri.empty()) {
    auto s = scan_uri(uri, env);
    if (!s) return std::unexpected(s.error());
    from_uri = std::move(*s);
  }
  if (auto r = plan_domain(config, env, from_uri, plan); !r) return std::unexpected(r.error());
  const auto name_interface = plan_interface(config, from_uri, interfaces, plan);
  if (!name_interface) return std::unexpected(name_interface.error());

  const bool set_multicast = config.dds_multicast != DdsMulticast::kAuto;
  if (set_multicast) {
    plan.multicast = multicast_value(config.dds_multicast);
    plan.multicast_source = "publish.dds_multicast";
    if (from_uri.allow_multicast && *from_uri.allow_multicast != plan.multicast &&
        *from_uri.allow_multicast != "default") {
      plan.warnings.push_back("publish.dds_multicast (AllowMulticast " + plan.multicast +
                              ") overrides CYCLONEDDS_URI's AllowMulticast " +
                              *from_uri.allow_multicast);
    }
  } else if (from_uri.allow_multicast) {
    plan.multicast = *from_uri.allow_multicast;
    plan.multicast_source = "CYCLONEDDS_URI";
  } else {
    plan.multicast = "default";
    plan.multicast_source = "Cyclone default";
  }
  auto peers = split_peers(config.dds_peers);
  if (!peers) return std::unexpected(peers.error());
  plan.peers = std::move(*peers);
  const bool unicast_only = plan.multicast == "false";
  const bool set_index = unicast_only && !from_uri.participant_index;
  if (unicast_only && plan.peers.empty() && from_uri.peers == 0) {
    plan.warnings.push_back(
        "multicast is disabled and there are no peers (publish.dds_peers, "
        "CYCLONEDDS_URI Discovery/Peers): only participants on this host "
        "are discovered");
  }
  const std::string fragment = xml_fragment(plan, *name_interface, set_multicast, set_index);
  plan.cyclone_config = uri;
  if (!fragment.empty()) plan.cyclone_config += (uri.empty() ? "" : ",") + fragment;
  return plan;
}

std::string DdsNetworkPlan::summary() const {
  std::string s = "DDS domain " + std::to_string(domain_id) + " (" + domain_source + "), ";
  if (interface_name.empty()) {
    s += "interface chosen by Cyclone (" + interface_source + ")";
  } else {
    s += "interface " + interface_name + " " + interface_ipv4 + " (" + interface_source + ")";
  }
  s += ", multicast " + multicast + " (" + multicast_source + ")";
  if (!peers.empty()) {
    s += ", peers";
    for (const auto& p : peers) s += " " + p;
  }
  if (binds_interface()) {
    s += ", receive sockets bound to " + interface_ipv4;
    if (multicast != "false") s += " (multicast receive: 0.0.0.0 on " + interface_name + " only)";
  } else {
    s += ", receive sockets bound to 0.0.0.0 (Cyclone's default)";
  }
  return s;
}

}  // namespace liod::publish
