#include "liod/drivers/can/candump.hpp"

#include <linux/can.h>

#include <array>
#include <charconv>
#include <limits>

#include "text.hpp"

namespace liod::drivers::can {

namespace {

constexpr std::size_t kStandardIdDigits = 3;
constexpr std::size_t kExtendedIdDigits = 8;
constexpr std::size_t kMaxFractionDigits = 9;
constexpr std::size_t kMaxSecondsDigits = 12;
constexpr std::size_t kMicrosecondDigits = 6;
constexpr std::uint32_t kIdFlagBits = CAN_EFF_FLAG | CAN_RTR_FLAG;
constexpr char kHexDigits[] = "0123456789ABCDEF";

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n';
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string_view next_token(std::string_view& rest) {
  std::size_t b = 0;
  while (b < rest.size() && is_space(rest[b])) ++b;
  std::size_t e = b;
  while (e < rest.size() && !is_space(rest[e])) ++e;
  const std::string_view token = rest.substr(b, e - b);
  rest.remove_prefix(e);
  return token;
}

std::expected<StampNs, std::string> parse_stamp(std::string_view token) {
  if (token.size() < 3 || token.front() != '(' || token.back() != ')') {
    return std::unexpected(
        text::fmt("expected a time stamp '(<seconds>.<fraction>)', got '{}'", token));
  }
  const std::string_view body = token.substr(1, token.size() - 2);
  const std::size_t dot = body.find('.');
  const std::string_view sec = body.substr(0, dot);
  const std::string_view frac =
      dot == std::string_view::npos ? std::string_view{} : body.substr(dot + 1);
  if (sec.empty() || sec.size() > kMaxSecondsDigits || frac.size() > kMaxFractionDigits ||
      (dot != std::string_view::npos && frac.empty())) {
    return std::unexpected(text::fmt("bad time stamp '{}'", token));
  }
  StampNs s = 0;
  // Seconds beyond what int64 nanoseconds hold (year 2262) are not a time stamp.
  constexpr StampNs kMaxSeconds = std::numeric_limits<StampNs>::max() / kNsPerSecond - 1;
  for (char c : sec) {
    if (c < '0' || c > '9') return std::unexpected(text::fmt("bad time stamp '{}'", token));
    s = s * 10 + (c - '0');
    if (s > kMaxSeconds)
      return std::unexpected(text::fmt("bad time stamp '{}' (out of range)", token));
  }
  StampNs f = 0;
  for (char c : frac) {
    if (c < '0' || c > '9') return std::unexpected(text::fmt("bad time stamp '{}'", token));
    f = f * 10 + (c - '0');
  }
  for (std::size_t i = frac.size(); i < kMaxFractionDigits; ++i) f *= 10;
  return s * kNsPerSecond + f;
}

void append_hex(std::uint32_t v, std::size_t digits, std::string& out) {
  for (std::size_t i = digits; i-- > 0;) out.push_back(kHexDigits[(v >> (4 * i)) & 0xF]);
}

}  // namespace

std::expected<void, std::string> parse_candump_line(std::string_view line, CanFrame& frame,
                                                    std::string_view& interface) {
  std::string_view rest = line;
  const std::string_view stamp_token = next_token(rest);
  const auto stamp = parse_stamp(stamp_token);
  if (!stamp) return std::unexpected(stamp.error());
  const std::string_view iface = next_token(rest);
  const std::string_view body = next_token(rest);
  if (iface.empty() || body.empty()) {
    return std::unexpected(std::string("expected '(<stamp>) <interface> <id>#<data>'"));
  }
  const std::string_view extra = next_token(rest);
  // can-utils since 2023 may append the direction ('R' received, 'T' transmitted).
  if (!(extra.empty() || extra == "R" || extra == "T") || !next_token(rest).empty()) {
    return std::unexpected(text::fmt("unexpected text after the frame '{}'", body));
  }
  const std::size_t hash = body.find('#');
  if (hash == std::string_view::npos) {
    return std::unexpected(text::fmt("frame '{}' has no '#'", body));
  }
  const std::string_view id_text = body.substr(0, hash);
  std::string_view data_text = body.substr(hash + 1);
  if (id_text.size() != kStandardIdDigits && id_text.size() != kExtendedIdDigits) {
    return std::unexpected(
        text::fmt("identifier '{}' must have 3 (standard) or 8 (extended) hex digits", id_text));
  }
  std::uint32_t id_value = 0;
  for (char c : id_text) {
    const int v = hex_value(c);
    if (v < 0) return std::unexpected(text::fmt("identifier '{}' is not hex", id_text));
    id_value = (id_value << 4) | static_cast<std::uint32_t>(v);
  }
  CanFrame f;
  f.stamp_ns = *stamp;
  if (id_text.size() == kStandardIdDigits) {
    if (id_value > kStandardIdMask) {
      return std::unexpected(text::fmt("standard identifier 0x{} exceeds 0x7FF", id_text));
    }
    f.id = id_value;
  } else {
    if ((id_value & kIdFlagBits) != 0) {
      return std::unexpected(text::fmt("identifier '{}' has flag bits above bit 29", id_text));
    }
    f.error = (id_value & CAN_ERR_FLAG) != 0;
    f.extended = !f.error;
    f.id = id_value & kExtendedIdMask;
  }
  if (!data_text.empty() && data_text.front() == '#') {
    return std::unexpected(text::fmt("CAN FD frame '{}' is not supported", body));
  }
  if (!data_text.empty() && (data_text.front() == 'R' || data_text.front() == 'r')) {
    f.remote = true;
    data_text.remove_prefix(1);
    if (data_text.size() == 1 && data_text[0] >= '0' && data_text[0] <= '8') {
      f.dlc = static_cast<std::uint8_t>(data_text[0] - '0');
    } else if (!data_text.empty()) {
      return std::unexpected(text::fmt("remote frame '{}' has a bad length", body));
    }
  } else {
    // An optional "_<hex>" suffix carries a raw DLC 9..15 of an 8-byte frame; it is dropped.
    const std::size_t underscore = data_text.find('_');
    if (underscore != std::string_view::npos) {
      const std::string_view raw_dlc = data_text.substr(underscore + 1);
      if (raw_dlc.size() != 1 || hex_value(raw_dlc[0]) < 9) {
        return std::unexpected(text::fmt("frame '{}' has a bad raw DLC suffix", body));
      }
      data_text = data_text.substr(0, underscore);
    }
    std::size_t n = 0;
    std::size_t i = 0;
    while (i < data_text.size()) {
      if (data_text[i] == '.') {
        ++i;
        continue;
      }
      if (i + 1 >= data_text.size()) {
        return std::unexpected(text::fmt("frame '{}' has an odd number of data digits", body));
      }
      const int hi = hex_value(data_text[i]);
      const int lo = hex_value(data_text[i + 1]);
      if (hi < 0 || lo < 0) {
        return std::unexpected(text::fmt("frame '{}' has non-hex data", body));
      }
      if (n == kMaxDataLength) {
        return std::unexpected(text::fmt("frame '{}' has more than 8 data bytes", body));
      }
      f.data[n++] = static_cast<std::uint8_t>((hi << 4) | lo);
      i += 2;
    }
    f.dlc = static_cast<std::uint8_t>(n);
  }
  frame = f;
  interface = iface;
  return {};
}

void append_candump_line(const CanFrame& frame, std::string_view interface, std::string& out) {
  const StampNs stamp = frame.stamp_ns < 0 ? 0 : frame.stamp_ns;
  const StampNs seconds = stamp / kNsPerSecond;
  const StampNs micros = (stamp % kNsPerSecond) / 1000;
  std::array<char, 32> buf{};
  out.push_back('(');
  auto r = std::to_chars(buf.data(), buf.data() + buf.size(), seconds);
  out.append(buf.data(), r.ptr);
  out.push_back('.');
  r = std::to_chars(buf.data(), buf.data() + buf.size(), micros);
  const auto width = static_cast<std::size_t>(r.ptr - buf.data());
  out.append(kMicrosecondDigits - width, '0');
  out.append(buf.data(), r.ptr);
  out.append(") ");
  out.append(interface);
  out.push_back(' ');
  if (frame.error) {
    append_hex((frame.id & CAN_ERR_MASK) | CAN_ERR_FLAG, kExtendedIdDigits, out);
  } else if (frame.extended) {
    append_hex(frame.id & kExtendedIdMask, kExtendedIdDigits, out);
  } else {
    append_hex(frame.id & kStandardIdMask, kStandardIdDigits, out);
  }
  out.push_back('#');
  const std::uint8_t dlc = frame.dlc > kMaxDataLength ? kMaxDataLength : frame.dlc;
  if (frame.remote) {
    out.push_back('R');
    if (dlc > 0) out.push_back(kHexDigits[dlc]);
    return;
  }
  for (std::size_t i = 0; i < dlc; ++i) append_hex(frame.data[i], 2, out);
}

std::expected<CandumpReader, std::string> CandumpReader::open(const std::string& path) {
  auto in = std::make_unique<std::ifstream>(path);
  if (!*in) return std::unexpected(text::fmt("{}: cannot open candump log", path));
  return CandumpReader(path, std::move(in));
}

std::expected<bool, std::string> CandumpReader::next(CandumpRecord& out) {
  while (std::getline(*in_, line_)) {
    ++counters_.lines;
    std::string_view view = line_;
    while (!view.empty() && is_space(view.back())) view.remove_suffix(1);
    std::size_t b = 0;
    while (b < view.size() && is_space(view[b])) ++b;
    if (b == view.size()) continue;
    const auto parsed = parse_candump_line(view, out.frame, out.interface);
    if (!parsed) {
      ++counters_.bad_lines;
      return std::unexpected(text::fmt("{}:{}: {}", path_, counters_.lines, parsed.error()));
    }
    out.line = counters_.lines;
    ++counters_.frames;
    return true;
  }
  if (in_->bad()) return std::unexpected(text::fmt("{}: read error", path_));
  return false;
}

std::expected<CandumpWriter, std::string> CandumpWriter::create(const std::string& path) {
  auto out = std::make_unique<std::ofstream>(path, std::ios::out | std::ios::trunc);
  if (!*out) return std::unexpected(text::fmt("{}: cannot create candump log", path));
  return CandumpWriter(path, std::move(out));
}

std::expected<void, std::string> CandumpWriter::write(const CanFrame& frame,
                                                      std::string_view interface) {
  line_.clear();
  append_candump_line(frame, interface, line_);
  line_.push_back('\n');
  out_->write(line_.data(), static_cast<std::streamsize>(line_.size()));
  if (!*out_) return std::unexpected(text::fmt("{}: write failed", path_));
  return {};
}

std::expected<void, std::string> CandumpWriter::close() {
  out_->flush();
  const bool ok = static_cast<bool>(*out_);
  out_->close();
  if (!ok || out_->fail()) return std::unexpected(text::fmt("{}: write failed", path_));
  return {};
}

}  // namespace liod::drivers::can
