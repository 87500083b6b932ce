/// @file position.cpp
/// Velodyne position (telemetry) packets (drivers/FORMATS.md §1.8) and GPRMC time.

#include <charconv>
#include <chrono>

#include "liod/drivers/velodyne/velodyne.hpp"

namespace liod::drivers::velodyne {
namespace {

constexpr std::size_t kTimestampOffset = 198;
constexpr std::size_t kPpsOffset = 202;
constexpr std::size_t kNmeaOffset = 206;
constexpr std::uint8_t kMaxPps = 3;
constexpr int kCenturyPivot = 80;  ///< yy >= 80 -> 19yy, else 20yy

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

bool parse_int(std::string_view s, int& out) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc{} && r.ptr == s.data() + s.size();
}

}  // namespace

PositionStatus parse_position_packet(Bytes payload, PositionPacket& out) {
  if (payload.size() != kPositionPacketSize) return PositionStatus::kWrongSize;
  const std::uint8_t pps = payload[kPpsOffset];
  if (pps > kMaxPps) return PositionStatus::kBadPps;
  out.us_past_hour = load_le<std::uint32_t>(payload.data() + kTimestampOffset);
  out.pps = static_cast<PpsStatus>(pps);
  out.nmea.clear();
  for (std::size_t i = kNmeaOffset; i < payload.size(); ++i) {
    const auto c = static_cast<char>(payload[i]);
    if (c == '\0' || c == '\r' || c == '\n') break;
    if (payload[i] < 0x20 || payload[i] > 0x7E) {
      out.nmea.clear();  // not text: no sentence
      break;
    }
    out.nmea.push_back(c);
  }
  if (!out.nmea.empty() && out.nmea.front() != '$') out.nmea.clear();
  out.checksum_ok = false;
  const std::size_t star = out.nmea.find('*');
  if (star != std::string::npos && star + 3 <= out.nmea.size()) {
    const int hi = hex_digit(out.nmea[star + 1]);
    const int lo = hex_digit(out.nmea[star + 2]);
    std::uint8_t x = 0;
    for (std::size_t i = 1; i < star; ++i) x ^= static_cast<std::uint8_t>(out.nmea[i]);
    out.checksum_ok = hi >= 0 && lo >= 0 && x == hi * 16 + lo;
  }
  out.is_gprmc = out.nmea.size() > 6 && out.nmea.compare(3, 4, "RMC,") == 0;
  return PositionStatus::kOk;
}

std::expected<StampNs, std::string> gprmc_time_ns(std::string_view sentence) {
  std::array<std::string_view, 10> fields{};
  std::size_t field = 0;
  std::size_t begin = 0;
  for (std::size_t i = 0; i <= sentence.size() && field < fields.size(); ++i) {
    if (i == sentence.size() || sentence[i] == ',' || sentence[i] == '*') {
      fields[field++] = sentence.substr(begin, i - begin);
      begin = i + 1;
    }
  }
  if (field < fields.size() || fields[0].size() < 6 || fields[0].substr(3) != "RMC") {
    return std::unexpected("GPRMC: not an RMC sentence with 10 fields: '" + std::string(sentence) +
                           "'");
  }
  const std::string_view hms = fields[1];
  const std::string_view dmy = fields[9];
  int hh = 0, mm = 0, ss = 0, day = 0, month = 0, yy = 0;
  if (hms.size() < 6 || !parse_int(hms.substr(0, 2), hh) || !parse_int(hms.substr(2, 2), mm) ||
      !parse_int(hms.substr(4, 2), ss) || hh > 23 || mm > 59 || ss > 60) {
    return std::unexpected("GPRMC: bad time field '" + std::string(hms) + "'");
  }
  StampNs frac_ns = 0;
  if (hms.size() > 7 && hms[6] == '.') {
    StampNs scale = kNsPerSecond;
    for (std::size_t i = 7; i < hms.size(); ++i) {
      if (hms[i] < '0' || hms[i] > '9') {
        return std::unexpected("GPRMC: bad time field '" + std::string(hms) + "'");
      }
      scale /= 10;
      frac_ns += (hms[i] - '0') * scale;
    }
  }
  if (dmy.size() != 6 || !parse_int(dmy.substr(0, 2), day) || !parse_int(dmy.substr(2, 2), month) ||
      !parse_int(dmy.substr(4, 2), yy)) {
    return std::unexpected("GPRMC: bad date field '" + std::string(dmy) + "'");
  }
  const int year = yy >= kCenturyPivot ? 1900 + yy : 2000 + yy;  // NMEA two-digit year
  const std::chrono::year_month_day date{std::chrono::year{year},
                                         std::chrono::month{static_cast<unsigned>(month)},
                                         std::chrono::day{static_cast<unsigned>(day)}};
  if (!date.ok()) return std::unexpected("GPRMC: bad date field '" + std::string(dmy) + "'");
  const auto days = std::chrono::sys_days{date}.time_since_epoch().count();
  const StampNs seconds = static_cast<StampNs>(days) * 86400 + hh * 3600 + mm * 60 + ss;
  return seconds * kNsPerSecond + frac_ns;
}

}  // namespace liod::drivers::velodyne
