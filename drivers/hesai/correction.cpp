/// @file correction.cpp
/// Vendor angle / firetime correction CSVs (HesaiLidar_SDK_2.0 `correction/`, nebula
/// `calibration/*.csv`): optional UTF-8 BOM, CRLF or LF, one header line, numeric rows.

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "liod/drivers/hesai/hesai.hpp"

namespace liod::drivers::hesai {
namespace {

constexpr std::size_t kMaxChannelsInFile = 256;
constexpr double kMaxAbsAngleDeg = 360.0;
constexpr double kMaxAbsFiretimeUs = 1.0e6;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

/// Splits a line into comma-separated trimmed fields (at most `max` + 1 collected).
std::size_t split(std::string_view line, std::span<std::string_view> fields) {
  std::size_t n = 0;
  while (true) {
    const std::size_t comma = line.find(',');
    if (n < fields.size()) fields[n] = trim(line.substr(0, comma));
    ++n;
    if (comma == std::string_view::npos) break;
    line.remove_prefix(comma + 1);
  }
  return n;
}

bool to_double(std::string_view s, double& out) {
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && ptr == s.data() + s.size() && std::isfinite(out);
}

bool to_channel(std::string_view s, std::size_t& out) {
  unsigned value = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec != std::errc() || ptr != s.data() + s.size() || s.empty()) return false;
  out = value;
  return true;
}

std::string at(std::string_view source, std::size_t line) {
  return std::string(source) + ":" + std::to_string(line) + ": ";
}

/// Iterates the data lines of a CSV: strips a BOM, skips blank lines and one header line (a first
/// non-blank line whose first field is not a number). Calls row(line_no, fields, count).
template <typename RowFn>
std::expected<void, std::string> for_each_row(std::string_view text, RowFn&& row) {
  constexpr std::string_view kBom = "\xEF\xBB\xBF";
  if (text.starts_with(kBom)) text.remove_prefix(kBom.size());
  std::size_t line_no = 0;
  bool first = true;
  while (!text.empty()) {
    const std::size_t nl = text.find('\n');
    const std::string_view line = trim(text.substr(0, nl));
    text.remove_prefix(nl == std::string_view::npos ? text.size() : nl + 1);
    ++line_no;
    if (line.empty()) continue;
    std::array<std::string_view, 4> fields{};
    const std::size_t count = split(line, fields);
    if (first) {
      first = false;
      std::size_t channel = 0;
      if (!to_channel(fields[0], channel)) continue;  // header line
    }
    auto r = row(line_no, fields, count);
    if (!r) return r;
  }
  return {};
}

std::expected<std::string, std::string> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::unexpected(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

std::expected<AngleCorrection, std::string> parse_angle_csv(std::string_view text,
                                                            std::string_view source) {
  AngleCorrection out;
  auto r = for_each_row(text,
                        [&](std::size_t line, const std::array<std::string_view, 4>& f,
                            std::size_t count) -> std::expected<void, std::string> {
                          if (count != 3) {
                            return std::unexpected(at(source, line) +
                                                   "expected 3 fields (channel, elevation, "
                                                   "azimuth), got " +
                                                   std::to_string(count));
                          }
                          std::size_t channel = 0;
                          if (!to_channel(f[0], channel)) {
                            return std::unexpected(at(source, line) +
                                                   "field 'channel' is not an integer: '" +
                                                   std::string(f[0]) + "'");
                          }
                          if (channel != out.elevation_deg.size() + 1) {
                            return std::unexpected(at(source, line) + "field 'channel' is " +
                                                   std::to_string(channel) + ", expected " +
                                                   std::to_string(out.elevation_deg.size() + 1));
                          }
                          if (channel > kMaxChannelsInFile) {
                            return std::unexpected(at(source, line) + "too many channels");
                          }
                          double elevation = 0.0, azimuth = 0.0;
                          if (!to_double(f[1], elevation) || std::fabs(elevation) > 90.0) {
                            return std::unexpected(at(source, line) +
                                                   "field 'elevation' is not an angle in "
                                                   "[-90, 90] deg: '" +
                                                   std::string(f[1]) + "'");
                          }
                          if (!to_double(f[2], azimuth) || std::fabs(azimuth) > kMaxAbsAngleDeg) {
                            return std::unexpected(at(source, line) +
                                                   "field 'azimuth' is not an angle in "
                                                   "[-360, 360] deg: '" +
                                                   std::string(f[2]) + "'");
                          }
                          out.elevation_deg.push_back(elevation);
                          out.azimuth_offset_deg.push_back(azimuth);
                          return {};
                        });
  if (!r) return std::unexpected(r.error());
  if (out.elevation_deg.empty()) {
    return std::unexpected(std::string(source) + ": no channel rows");
  }
  return out;
}

std::expected<FiretimeCorrection, std::string> parse_firetime_csv(std::string_view text,
                                                                  std::string_view source) {
  std::vector<double> by_channel;
  std::vector<bool> seen;
  auto r = for_each_row(
      text,
      [&](std::size_t line, const std::array<std::string_view, 4>& f,
          std::size_t count) -> std::expected<void, std::string> {
        if (count != 2) {
          return std::unexpected(at(source, line) +
                                 "expected 2 fields (channel, firetime_us), "
                                 "got " +
                                 std::to_string(count));
        }
        std::size_t channel = 0;
        if (!to_channel(f[0], channel) || channel == 0 || channel > kMaxChannelsInFile) {
          return std::unexpected(at(source, line) + "field 'channel' is not in 1.." +
                                 std::to_string(kMaxChannelsInFile) + ": '" + std::string(f[0]) +
                                 "'");
        }
        double t = 0.0;
        if (!to_double(f[1], t) || std::fabs(t) > kMaxAbsFiretimeUs) {
          return std::unexpected(at(source, line) + "field 'firetime' is not a time in us: '" +
                                 std::string(f[1]) + "'");
        }
        if (channel > by_channel.size()) {
          by_channel.resize(channel, 0.0);
          seen.resize(channel, false);
        }
        if (seen[channel - 1]) {
          return std::unexpected(at(source, line) + "field 'channel' " + std::to_string(channel) +
                                 " appears twice");
        }
        seen[channel - 1] = true;
        by_channel[channel - 1] = t;
        return {};
      });
  if (!r) return std::unexpected(r.error());
  if (by_channel.empty()) return std::unexpected(std::string(source) + ": no channel rows");
  for (std::size_t c = 0; c < seen.size(); ++c) {
    if (!seen[c]) {
      return std::unexpected(std::string(source) + ": channel " + std::to_string(c + 1) +
                             " is missing");
    }
  }
  return FiretimeCorrection{std::move(by_channel)};
}

std::expected<AngleCorrection, std::string> load_angle_csv(const std::string& path) {
  auto text = read_file(path);
  if (!text) return std::unexpected(text.error());
  return parse_angle_csv(*text, path);
}

std::expected<FiretimeCorrection, std::string> load_firetime_csv(const std::string& path) {
  auto text = read_file(path);
  if (!text) return std::unexpected(text.error());
  return parse_firetime_csv(*text, path);
}

}  // namespace liod::drivers::hesai
