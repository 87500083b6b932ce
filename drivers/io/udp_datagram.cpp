#include "liod/drivers/io/udp_datagram.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>

namespace liod::drivers::io {

IpAddress IpAddress::v4(std::uint8_t a, std::uint8_t b, std::uint8_t c, std::uint8_t d) {
  IpAddress ip;
  ip.octets[0] = a;
  ip.octets[1] = b;
  ip.octets[2] = c;
  ip.octets[3] = d;
  return ip;
}

std::expected<IpAddress, std::string> IpAddress::parse(std::string_view text) {
  const auto fail = [&] {
    return std::unexpected("not an IP address: '" + std::string(text) + "'");
  };
  IpAddress ip;
  if (text.find(':') == std::string_view::npos) {
    std::size_t at = 0;
    for (int part = 0; part < 4; ++part) {
      if (part > 0) {
        if (at >= text.size() || text[at] != '.') return fail();
        ++at;
      }
      unsigned value = 0;
      const auto [ptr, ec] = std::from_chars(text.data() + at, text.data() + text.size(), value);
      constexpr unsigned kMaxOctet = 255;
      if (ec != std::errc{} || value > kMaxOctet || ptr == text.data() + at) return fail();
      ip.octets[static_cast<std::size_t>(part)] = static_cast<std::uint8_t>(value);
      at = static_cast<std::size_t>(ptr - text.data());
    }
    if (at != text.size()) return fail();
    return ip;
  }
  // IPv6: up to 8 hex groups, at most one "::".
  ip.family = Family::kV6;
  std::array<std::uint16_t, 8> head{};
  std::array<std::uint16_t, 8> tail{};
  std::size_t n_head = 0;
  std::size_t n_tail = 0;
  bool gap = false;
  std::size_t at = 0;
  if (text.starts_with("::")) {
    gap = true;
    at = 2;
  }
  while (at < text.size()) {
    unsigned value = 0;
    constexpr int kHex = 16;
    const auto [ptr, ec] =
        std::from_chars(text.data() + at, text.data() + text.size(), value, kHex);
    constexpr unsigned kMaxGroup = 0xFFFF;
    if (ec != std::errc{} || value > kMaxGroup || n_head + n_tail >= 8) return fail();
    (gap ? tail[n_tail++] : head[n_head++]) = static_cast<std::uint16_t>(value);
    at = static_cast<std::size_t>(ptr - text.data());
    if (at == text.size()) break;
    if (text[at] != ':') return fail();
    ++at;
    if (at < text.size() && text[at] == ':') {
      if (gap) return fail();
      gap = true;
      ++at;
    } else if (at == text.size()) {
      return fail();
    }
  }
  if ((!gap && n_head != 8) || (gap && n_head + n_tail > 7)) return fail();
  std::array<std::uint16_t, 8> groups{};
  std::copy_n(head.begin(), n_head, groups.begin());
  std::copy_n(tail.begin(), n_tail, groups.end() - static_cast<std::ptrdiff_t>(n_tail));
  for (std::size_t g = 0; g < groups.size(); ++g) {
    ip.octets[2 * g] = static_cast<std::uint8_t>(groups[g] >> 8);
    ip.octets[2 * g + 1] = static_cast<std::uint8_t>(groups[g] & 0xFF);
  }
  return ip;
}

std::string IpAddress::to_string() const {
  std::string s;
  if (family == Family::kV4) {
    for (std::size_t i = 0; i < 4; ++i) {
      if (i > 0) s += '.';
      s += std::to_string(octets[i]);
    }
    return s;
  }
  std::array<unsigned, 8> groups{};
  for (std::size_t g = 0; g < groups.size(); ++g) {
    groups[g] = (static_cast<unsigned>(octets[2 * g]) << 8) | octets[2 * g + 1];
  }
  // The longest run (>= 2) of zero groups becomes "::" (RFC 5952 section 4.2).
  std::size_t best_start = groups.size();
  std::size_t best_len = 1;
  for (std::size_t g = 0; g < groups.size();) {
    if (groups[g] != 0) {
      ++g;
      continue;
    }
    std::size_t e = g;
    while (e < groups.size() && groups[e] == 0) ++e;
    if (e - g > best_len) {
      best_start = g;
      best_len = e - g;
    }
    g = e;
  }
  char buf[8];
  for (std::size_t g = 0; g < groups.size(); ++g) {
    if (g == best_start) {
      s += "::";
      g += best_len - 1;
      continue;
    }
    if (!s.empty() && s.back() != ':') s += ':';
    std::snprintf(buf, sizeof(buf), "%x", groups[g]);
    s += buf;
  }
  return s;
}

}  // namespace liod::drivers::io
