/// @file decoder.cpp
/// Hesai data packets -> points (drivers/FORMATS.md §4.1 - §4.5). Tail field offsets per protocol
/// family, relative to the end of the body: XT (6.1) return mode +10, motor +11, date +13,
/// us +19, sequence +24; QT (3.1) motor +10, us +12, return mode +16, date +18, sequence +24;
/// Pandar64 / Pandar40P motor +8, us +10, return mode +14, date +16, sequence +22 (optional).

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "liod/drivers/hesai/hesai.hpp"
#include "time_fields.hpp"

namespace liod::drivers::hesai {
namespace {

constexpr std::uint8_t kSop0 = 0xEE;
constexpr std::uint8_t kSop1 = 0xFF;
constexpr std::uint8_t kBlockFlag0 = 0xFF;  // Pandar40P block start 0xFFEE (LE bytes FF EE)
constexpr std::uint8_t kBlockFlag1 = 0xEE;
constexpr std::uint8_t kXtProtocolMajor = 6;
constexpr std::uint8_t kQtProtocolMajor = 3;
constexpr std::uint8_t kHeaderFlagSequence = 0x01;
constexpr std::uint8_t kPandar40pDistanceUnitMm = 4;
constexpr int kFullCircleCdeg = 36000;
constexpr double kRadPerDeg = std::numbers::pi / 180.0;
constexpr double kMetersPerMm = 1.0e-3;

enum class Family : std::uint8_t { kXt, kQt, kPandar };

Family family_of(Model m) {
  switch (m) {
    case Model::kPandarXT32:
    case Model::kPandarXT16:
      return Family::kXt;
    case Model::kPandarQT64:
      return Family::kQt;
    case Model::kPandar64:
    case Model::kPandar40P:
      return Family::kPandar;
  }
  return Family::kXt;
}

struct TailOffsets {
  std::size_t mode, rpm, date, us, sequence;
};

TailOffsets tail_offsets(Family f) {
  switch (f) {
    case Family::kXt:
      return {10, 11, 13, 19, 24};
    case Family::kQt:
      return {16, 10, 18, 12, 24};
    case Family::kPandar:
      return {14, 8, 16, 10, 22};
  }
  return {10, 11, 13, 19, 24};
}

ReturnKind kind_of(std::uint8_t mode, int position, std::uint8_t refl_self, std::uint8_t refl_other,
                   bool xt) {
  const bool first = position == 0;
  const ReturnKind strongest_or_second =
      refl_self >= refl_other ? ReturnKind::kStrongest : ReturnKind::kSecondStrongest;
  switch (static_cast<ReturnMode>(mode)) {
    case ReturnMode::kFirst:
      return ReturnKind::kFirst;
    case ReturnMode::kSecond:
      return ReturnKind::kSecond;
    case ReturnMode::kStrongest:
      return ReturnKind::kStrongest;
    case ReturnMode::kLast:
      return ReturnKind::kLast;
    case ReturnMode::kLastStrongest:
      return first ? ReturnKind::kLast : strongest_or_second;
    case ReturnMode::kFirstSecond:
      return first ? ReturnKind::kFirst : ReturnKind::kSecond;
    case ReturnMode::kFirstLast:
      // The XT series sends the last return in the first block of the pair.
      if (xt) return first ? ReturnKind::kLast : ReturnKind::kFirst;
      return first ? ReturnKind::kFirst : ReturnKind::kLast;
    case ReturnMode::kFirstStrongest:
      return first ? ReturnKind::kFirst : strongest_or_second;
    case ReturnMode::kStrongestSecondStrongest:
      return first ? ReturnKind::kStrongest : ReturnKind::kSecondStrongest;
  }
  return ReturnKind::kStrongest;
}

/// Size, start of packet and header fields of `model` (everything before the body); the distance
/// unit [mm] in `dis_unit_mm`.
PacketStatus check_header(Model model, Bytes payload, std::uint8_t& dis_unit_mm) {
  const PacketLayout& l = layout(model);
  const Family family = family_of(model);
  const std::size_t size = payload.size();
  if (size != l.size_without_sequence && size != l.size_with_sequence) {
    return PacketStatus::kWrongSize;
  }
  const bool has_sequence = size == l.size_with_sequence;
  const std::uint8_t* p = payload.data();

  dis_unit_mm = kPandar40pDistanceUnitMm;
  if (model != Model::kPandar40P) {
    if (p[0] != kSop0 || p[1] != kSop1) return PacketStatus::kBadStartOfPacket;
    const auto channels = static_cast<std::uint8_t>(l.channels);
    const auto blocks = static_cast<std::uint8_t>(l.blocks);
    if (family == Family::kPandar) {
      if (p[2] != channels || p[3] != blocks) return PacketStatus::kBadHeader;
      dis_unit_mm = p[5];
    } else {
      const std::uint8_t major = family == Family::kXt ? kXtProtocolMajor : kQtProtocolMajor;
      if (p[2] != major || p[6] != channels || p[7] != blocks) return PacketStatus::kBadHeader;
      if (((p[11] & kHeaderFlagSequence) != 0) != has_sequence) return PacketStatus::kBadHeader;
      dis_unit_mm = p[9];
    }
    if (dis_unit_mm == 0) return PacketStatus::kBadHeader;
  }
  return PacketStatus::kOk;
}

}  // namespace

std::string_view to_string(PacketStatus status) {
  switch (status) {
    case PacketStatus::kOk:
      return "ok";
    case PacketStatus::kWrongSize:
      return "wrong size";
    case PacketStatus::kBadStartOfPacket:
      return "bad start of packet";
    case PacketStatus::kBadHeader:
      return "bad header";
    case PacketStatus::kBadBlockFlag:
      return "bad block flag";
    case PacketStatus::kBadAzimuth:
      return "bad azimuth";
    case PacketStatus::kUnknownReturnMode:
      return "unknown return mode";
    case PacketStatus::kBadTimestamp:
      return "bad timestamp";
    case PacketStatus::kCalibrationMismatch:
      return "calibration mismatch";
  }
  return "unknown";
}

bool packet_time_ns(const std::uint8_t* date6, std::uint32_t microseconds, StampNs& out) {
  constexpr std::uint32_t kUsPerSecond = 1'000'000;
  if (microseconds >= kUsPerSecond) return false;
  std::int64_t seconds = 0;
  if (date6[0] == 0) {
    for (int i = 1; i < 6; ++i) seconds = (seconds << 8) | date6[i];
  } else {
    constexpr int kCenturyPivot = 100;
    const int year = date6[0] < kCenturyPivot ? 2000 + date6[0] : 1900 + date6[0];
    if (!detail::utc_seconds(year, date6[1], date6[2], date6[3], date6[4], date6[5], seconds)) {
      return false;
    }
  }
  // 40-bit seconds can exceed what int64 nanoseconds hold (year 2262): not a valid stamp.
  constexpr std::int64_t kMaxSeconds = std::numeric_limits<StampNs>::max() / kNsPerSecond - 1;
  if (seconds < 0 || seconds > kMaxSeconds) return false;
  out = seconds * kNsPerSecond + static_cast<StampNs>(microseconds) * 1000;
  return true;
}

Decoder::Decoder(DecoderConfig config, Calibration calibration)
    : config_(config), calibration_(std::move(calibration)) {
  const PacketLayout& l = layout(config_.model);
  const auto n = static_cast<std::size_t>(l.channels);
  calibration_ok_ =
      calibration_.model == config_.model && calibration_.angles.elevation_deg.size() == n &&
      calibration_.angles.azimuth_offset_deg.size() == n &&
      calibration_.firetimes.firetime_us.size() == n && calibration_.rings.size() == n;
  min_range_m_ = static_cast<float>(std::max(config_.min_range_m, l.min_range_m));
  max_range_m_ = static_cast<float>(std::min(config_.max_range_m, l.max_range_m));
  if (calibration_ok_) {
    for (std::size_t c = 0; c < n; ++c) {
      const double el = calibration_.angles.elevation_deg[c] * kRadPerDeg;
      const double off = calibration_.angles.azimuth_offset_deg[c] * kRadPerDeg;
      cos_el_[c] = static_cast<float>(std::cos(el));
      sin_el_[c] = static_cast<float>(std::sin(el));
      cos_off_[c] = static_cast<float>(std::cos(off));
      sin_off_[c] = static_cast<float>(std::sin(off));
      offset_deg_[c] = calibration_.angles.azimuth_offset_deg[c];
    }
    for (int r = 1; r <= 2; ++r) {
      for (int b = 0; b < l.blocks; ++b) {
        for (int c = 0; c < l.channels; ++c) {
          offset_ns_[static_cast<std::size_t>(r - 1)][static_cast<std::size_t>(b)]
                    [static_cast<std::size_t>(c)] = point_offset_ns(calibration_, r, b, c);
        }
      }
    }
  }
  cos_az_.resize(kFullCircleCdeg);
  sin_az_.resize(kFullCircleCdeg);
  for (int a = 0; a < kFullCircleCdeg; ++a) {
    const double rad = a * 0.01 * kRadPerDeg;
    cos_az_[static_cast<std::size_t>(a)] = static_cast<float>(std::cos(rad));
    sin_az_[static_cast<std::size_t>(a)] = static_cast<float>(std::sin(rad));
  }
}

PacketStatus Decoder::decode(Bytes payload, std::vector<DecodedPoint>& out,
                             PacketInfo* info) const {
  if (!calibration_ok_) return PacketStatus::kCalibrationMismatch;
  const PacketLayout& l = layout(config_.model);
  const Family family = family_of(config_.model);
  std::uint8_t dis_unit_mm = 0;
  if (const PacketStatus header = check_header(config_.model, payload, dis_unit_mm);
      header != PacketStatus::kOk) {
    return header;
  }
  const bool has_sequence = payload.size() == l.size_with_sequence;
  const std::uint8_t* p = payload.data();

  const std::size_t tail = l.header_size + l.block_size * static_cast<std::size_t>(l.blocks);
  const TailOffsets t = tail_offsets(family);
  const std::uint8_t mode = p[tail + t.mode];
  const int returns = returns_of(mode);
  if (returns == 0 || l.blocks % returns != 0) return PacketStatus::kUnknownReturnMode;
  StampNs packet_ns = 0;
  if (!packet_time_ns(p + tail + t.date, load_le<std::uint32_t>(p + tail + t.us), packet_ns)) {
    return PacketStatus::kBadTimestamp;
  }

  const std::size_t prefix = l.block_size - l.unit_size * static_cast<std::size_t>(l.channels);
  std::array<std::uint16_t, kMaxBlocks> azimuth{};
  for (int b = 0; b < l.blocks; ++b) {
    const std::uint8_t* block = p + l.header_size + l.block_size * static_cast<std::size_t>(b);
    if (config_.model == Model::kPandar40P &&
        (block[0] != kBlockFlag0 || block[1] != kBlockFlag1)) {
      return PacketStatus::kBadBlockFlag;
    }
    azimuth[static_cast<std::size_t>(b)] = load_le<std::uint16_t>(block + prefix - 2);
    if (azimuth[static_cast<std::size_t>(b)] >= kFullCircleCdeg) return PacketStatus::kBadAzimuth;
  }

  if (info != nullptr) {
    info->stamp_ns = packet_ns;
    info->return_mode = mode;
    info->returns = returns;
    info->motor_rpm = load_le<std::uint16_t>(p + tail + t.rpm);
    info->has_sequence = has_sequence;
    info->sequence = has_sequence ? load_le<std::uint32_t>(p + tail + t.sequence) : 0;
    info->blocks = l.blocks;
    info->block_azimuth_cdeg = azimuth;
  }

  const double unit_m = dis_unit_mm * kMetersPerMm;
  const bool xt = family == Family::kXt;
  const auto& offsets = offset_ns_[static_cast<std::size_t>(returns - 1)];
  for (int g = 0; g < l.blocks; g += returns) {
    const std::uint16_t az = azimuth[static_cast<std::size_t>(g)];
    const float cos_a = cos_az_[az];
    const float sin_a = sin_az_[az];
    const double az_deg = az * 0.01;
    for (int c = 0; c < l.channels; ++c) {
      const auto cu = static_cast<std::size_t>(c);
      std::array<std::uint16_t, 2> raw{};
      std::array<std::uint8_t, 2> refl{};
      std::array<float, 2> dist{};
      for (int k = 0; k < returns; ++k) {
        const std::uint8_t* unit = p + l.header_size +
                                   l.block_size * static_cast<std::size_t>(g + k) + prefix +
                                   l.unit_size * cu;
        const auto ku = static_cast<std::size_t>(k);
        raw[ku] = load_le<std::uint16_t>(unit);
        refl[ku] = unit[2];
        dist[ku] = static_cast<float>(raw[ku] * unit_m);
      }
      for (int k = 0; k < returns; ++k) {
        const auto ku = static_cast<std::size_t>(k);
        if (raw[ku] == 0) continue;
        const float d = dist[ku];
        if (d < min_range_m_ || d > max_range_m_) continue;
        const std::size_t other = returns == 2 ? 1 - ku : ku;
        if (returns == 2 && k == 0) {
          const bool identical = raw[0] == raw[1] && refl[0] == refl[1];
          if (identical || std::fabs(dist[1] - d) < config_.dual_return_distance_threshold_m) {
            continue;
          }
        }
        DecodedPoint& q = out.emplace_back();
        const float cos_az = cos_a * cos_off_[cu] - sin_a * sin_off_[cu];
        const float sin_az = sin_a * cos_off_[cu] + cos_a * sin_off_[cu];
        const float xy = d * cos_el_[cu];
        q.x = xy * sin_az;
        q.y = xy * cos_az;
        q.z = d * sin_el_[cu];
        q.range_m = d;
        double spatial = std::fmod(az_deg + offset_deg_[cu], 360.0);
        if (spatial < 0.0) spatial += 360.0;
        q.azimuth_deg = static_cast<float>(spatial);
        q.intensity = refl[ku];
        q.channel = static_cast<std::uint8_t>(c);
        q.ring = calibration_.rings[cu];
        q.block = static_cast<std::uint8_t>(g + k);
        q.kind = kind_of(mode, k, refl[ku], refl[other], xt);
        q.block_azimuth_cdeg = az;
        q.packet_offset_ns = offsets[static_cast<std::size_t>(g + k)][cu];
        q.stamp_ns = packet_ns + q.packet_offset_ns;
      }
    }
  }
  return PacketStatus::kOk;
}

std::expected<Identification, std::string> identify_model(Bytes payload) {
  constexpr std::array<Model, 5> kAll = {Model::kPandarXT32, Model::kPandarXT16, Model::kPandar64,
                                         Model::kPandar40P, Model::kPandarQT64};
  for (const Model m : kAll) {
    std::uint8_t dis_unit_mm = 0;
    if (check_header(m, payload, dis_unit_mm) != PacketStatus::kOk) continue;
    const PacketLayout& l = layout(m);
    const std::string shape = std::to_string(payload.size()) + "-byte packet, " +
                              std::to_string(l.channels) + " channels x " +
                              std::to_string(l.blocks) + " blocks";
    if (m == Model::kPandar40P) {
      // No header: every block starts with the 0xFFEE flag.
      bool flags = true;
      for (int b = 0; b < l.blocks; ++b) {
        const std::uint8_t* block = payload.data() + l.block_size * static_cast<std::size_t>(b);
        flags = flags && block[0] == kBlockFlag0 && block[1] == kBlockFlag1;
      }
      if (flags) return Identification{m, shape + " with block flags 0xFFEE, no header"};
      continue;
    }
    const std::string header = family_of(m) == Family::kPandar
                                   ? "header 0xEEFF with lasers/blocks bytes"
                                   : "header 0xEEFF protocol " + std::to_string(payload[2]) + "." +
                                         std::to_string(payload[3]);
    return Identification{m, header + ", " + shape};
  }
  return std::unexpected("no Hesai packet layout fits a " + std::to_string(payload.size()) +
                         "-byte payload");
}

}  // namespace liod::drivers::hesai
