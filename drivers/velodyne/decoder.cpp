/// @file decoder.cpp
/// Velodyne data packet decoding (drivers/FORMATS.md §1.2 layout, §1.4 timing, §1.5 azimuth
/// interpolation, §1.6 dual return, §1.7 XYZ).

#include <cmath>
#include <numbers>

#include "liod/drivers/velodyne/velodyne.hpp"
#include "packet_layout.hpp"

namespace liod::drivers::velodyne {
namespace {

using namespace layout;  // NOLINT(google-build-using-namespace): this file's own layout
constexpr std::size_t kSlotStride = 3;
constexpr std::size_t kBlockDataOffset = 4;
constexpr std::int32_t kFullCircleCdeg = 36000;
constexpr StampNs kNsPerHour = 3'600LL * kNsPerSecond;
constexpr StampNs kNsHalfHour = kNsPerHour / 2;
constexpr int kVlp16LasersPerSequence = 16;

// Firing constants [ns] (drivers/FORMATS.md §1.4).
constexpr std::uint32_t kVlpSequenceNs = 55'296;
constexpr std::uint32_t kVlpFiringNs = 2'304;
constexpr std::uint32_t kHdlSequenceNs = 46'080;
constexpr std::uint32_t kHdlFiringNs = 1'152;

// Float constants of the firing table [us], as used in the interpolation.
constexpr float kVlpSequenceUs = 55.296F;
constexpr float kVlpFiringUs = 2.304F;
constexpr float kVlp16BlockUs = 110.592F;

/// Nanoseconds a block spans in single-return mode (the azimuth step between blocks).
std::uint32_t block_duration_ns(Model model) {
  switch (model) {
    case Model::kVlp16:
      return 2 * kVlpSequenceNs;
    case Model::kVlp32c:
      return kVlpSequenceNs;
    case Model::kHdl32e:
      return kHdlSequenceNs;
  }
  return kVlpSequenceNs;
}

bool product_matches(Model model, std::uint8_t id) {
  if (id == 0) return true;  // factory bytes not populated (old firmware)
  if (model == Model::kVlp16) return id == 0x22 || id == 0x24;  // VLP-16 / Puck LITE, Hi-Res
  return id == product_id(model);
}

/// Checks a data packet's block flags, azimuths, timestamp and return mode, and reads them.
PacketStatus read_header(const std::uint8_t* p, std::array<std::uint16_t, kBlocksPerPacket>& raw_az,
                         std::uint32_t& us, ReturnMode& mode) {
  for (int b = 0; b < kBlocksPerPacket; ++b) {
    const std::uint8_t* block = p + kBlockStride * static_cast<std::size_t>(b);
    if (load_le<std::uint16_t>(block) != kBlockFlag) return PacketStatus::kBadBlockFlag;
    raw_az[b] = load_le<std::uint16_t>(block + 2);
    if (raw_az[b] >= kFullCircleCdeg) return PacketStatus::kBadAzimuth;
  }
  us = load_le<std::uint32_t>(p + kTimestampOffset);
  if (us >= kUsPerHour) return PacketStatus::kBadTimestamp;
  const std::uint8_t mode_byte = p[kReturnModeOffset];
  mode = ReturnMode::kStrongest;
  if (mode_byte == static_cast<std::uint8_t>(ReturnMode::kLast)) {
    mode = ReturnMode::kLast;
  } else if (mode_byte == static_cast<std::uint8_t>(ReturnMode::kDual)) {
    mode = ReturnMode::kDual;
  } else if (mode_byte != static_cast<std::uint8_t>(ReturnMode::kStrongest) && mode_byte != 0) {
    return PacketStatus::kUnknownReturnMode;
  }
  return PacketStatus::kOk;
}

/// Per block: the base azimuth [0.01 deg] and the azimuth step over one block duration, by the
/// configured interpolation.
void block_azimuths(const DecoderConfig& config, bool dual,
                    const std::array<std::uint16_t, kBlocksPerPacket>& raw_az,
                    std::array<std::uint16_t, kBlocksPerPacket>& base,
                    std::array<float, kBlocksPerPacket>& step) {
  const int stride = dual ? 2 : 1;
  if (config.interpolation == AzimuthInterpolation::kFiringTime) {
    float previous = 0.0F;
    base = raw_az;
    const int groups = kBlocksPerPacket / stride;
    std::array<float, kBlocksPerPacket> group_step{};
    for (int g = 0; g < groups; ++g) {
      if (g + 1 < groups) {
        const std::int32_t d =
            (kFullCircleCdeg + raw_az[(g + 1) * stride] - raw_az[g * stride]) % kFullCircleCdeg;
        previous = static_cast<float>(d);
      }
      group_step[g] = previous;
    }
    for (int b = 0; b < kBlocksPerPacket; ++b) step[b] = group_step[b / stride];
    return;
  }
  // tier4/nebula @ 606ac41 vlp16/vlp32 decoders: a chained "next azimuth", zero step for the
  // block after the last one with a successor.
  std::uint16_t next = 0;
  float last_step = 0.0F;
  const int zero_block = config.model == Model::kVlp16 ? kBlocksPerPacket - stride
                                                       : kBlocksPerPacket - 4 * (stride - 1) - 1;
  for (int b = 0; b < kBlocksPerPacket; ++b) {
    base[b] = b == 0 ? raw_az[0] : next;
    if (b < kBlocksPerPacket - stride) {
      next = raw_az[b + stride];
      step[b] = static_cast<float>((kFullCircleCdeg + next - base[b]) % kFullCircleCdeg);
      last_step = step[b];
    } else {
      step[b] = b == zero_block ? 0.0F : last_step;
    }
  }
}

}  // namespace

std::string_view to_string(PacketStatus status) {
  switch (status) {
    case PacketStatus::kOk:
      return "ok";
    case PacketStatus::kWrongSize:
      return "wrong size";
    case PacketStatus::kBadBlockFlag:
      return "bad block flag";
    case PacketStatus::kBadAzimuth:
      return "azimuth out of range";
    case PacketStatus::kBadTimestamp:
      return "timestamp beyond one hour";
    case PacketStatus::kUnknownReturnMode:
      return "unknown return mode";
    case PacketStatus::kWrongProduct:
      return "product id of another model";
    case PacketStatus::kCalibrationMismatch:
      return "calibration has too few lasers";
  }
  return "?";
}

StampNs resolve_hour(std::uint32_t us_past_hour, StampNs reference_ns) {
  StampNs hour_start = reference_ns - (reference_ns % kNsPerHour);
  if (reference_ns < 0 && reference_ns % kNsPerHour != 0) hour_start -= kNsPerHour;
  StampNs t = hour_start + static_cast<StampNs>(us_past_hour) * 1000;
  if (t - reference_ns > kNsHalfHour) {
    t -= kNsPerHour;
  } else if (reference_ns - t > kNsHalfHour) {
    t += kNsPerHour;
  }
  return t;
}

std::uint32_t firing_offset_ns(Model model, bool dual, int block, int slot) {
  const auto b = static_cast<std::uint32_t>(dual ? block / 2 : block);
  const auto j = static_cast<std::uint32_t>(slot);
  switch (model) {
    case Model::kVlp16: {
      const std::uint32_t sequence = 2 * b + j / kVlp16LasersPerSequence;
      return kVlpSequenceNs * sequence + kVlpFiringNs * (j % kVlp16LasersPerSequence);
    }
    case Model::kVlp32c:
      return kVlpSequenceNs * b + kVlpFiringNs * (j / 2);
    case Model::kHdl32e:
      return kHdlSequenceNs * b + kHdlFiringNs * j;
  }
  return 0;
}

Decoder::Decoder(DecoderConfig config, Calibration calibration)
    : config_(config), calibration_(std::move(calibration)) {
  distance_resolution_m_ = static_cast<float>(calibration_.distance_resolution_m);
  const std::size_t n = calibration_.lasers.size();
  cos_vert_.resize(n);
  sin_vert_.resize(n);
  rot_cdeg_exact_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto vert = static_cast<float>(calibration_.lasers[i].vert_correction_rad);
    cos_vert_[i] = std::cos(vert);
    sin_vert_[i] = std::sin(vert);
    rot_cdeg_exact_[i] =
        static_cast<double>(static_cast<float>(calibration_.lasers[i].rot_correction_rad)) * 180.0 /
        std::numbers::pi * 100.0;
  }
  cos_azimuth_.resize(kFullCircleCdeg);
  sin_azimuth_.resize(kFullCircleCdeg);
  for (std::int32_t i = 0; i < kFullCircleCdeg; ++i) {
    const auto rad = static_cast<float>(0.01 * i * std::numbers::pi / 180.0);
    cos_azimuth_[i] = std::cos(rad);
    sin_azimuth_[i] = std::sin(rad);
  }
}

PacketStatus Decoder::decode(Bytes payload, StampNs reference_ns, std::vector<DecodedPoint>& out,
                             PacketInfo* info) const {
  if (payload.size() != kDataPacketSize) return PacketStatus::kWrongSize;
  const std::uint8_t* p = payload.data();
  std::array<std::uint16_t, kBlocksPerPacket> raw_az{};
  std::uint32_t us = 0;
  ReturnMode mode = ReturnMode::kStrongest;
  if (const PacketStatus s = read_header(p, raw_az, us, mode); s != PacketStatus::kOk) return s;
  const std::uint8_t product = p[kProductIdOffset];
  const bool mismatch = !product_matches(config_.model, product);
  if (mismatch && product_name(product).empty()) return PacketStatus::kWrongProduct;
  const std::size_t lasers_needed =
      config_.model == Model::kVlp16 ? std::size_t{kVlp16LasersPerSequence} : kSlotsPerBlock;
  if (calibration_.lasers.size() < lasers_needed) return PacketStatus::kCalibrationMismatch;

  const bool dual = mode == ReturnMode::kDual;
  const StampNs packet_ns = resolve_hour(us, reference_ns);
  if (info != nullptr) {
    info->us_past_hour = us;
    info->return_mode = mode;
    info->product_id = product;
    info->stamp_ns = packet_ns;
    info->first_azimuth_cdeg = raw_az.front();
    info->last_azimuth_cdeg = raw_az.back();
    info->product_mismatch = mismatch;
  }

  // Per block: base azimuth [0.01 deg] and the azimuth step over one block duration.
  std::array<std::uint16_t, kBlocksPerPacket> base{};
  std::array<float, kBlocksPerPacket> step{};
  block_azimuths(config_, dual, raw_az, base, step);

  const double min_range = config_.min_range_m;
  const double max_range = config_.max_range_m;
  const float block_ns = static_cast<float>(block_duration_ns(config_.model));
  for (int b = 0; b < kBlocksPerPacket; ++b) {
    const std::uint8_t* block = p + kBlockStride * static_cast<std::size_t>(b) + kBlockDataOffset;
    const std::uint8_t* partner =
        dual ? p + kBlockStride * static_cast<std::size_t>(b ^ 1) + kBlockDataOffset : nullptr;
    ReturnKind kind = mode == ReturnMode::kLast ? ReturnKind::kLast : ReturnKind::kStrongest;
    if (dual) kind = (b % 2 == 0) ? ReturnKind::kDualLast : ReturnKind::kDualSecond;
    for (int j = 0; j < kSlotsPerBlock; ++j) {
      const std::uint8_t* slot = block + kSlotStride * static_cast<std::size_t>(j);
      const auto raw_distance = load_le<std::uint16_t>(slot);
      if (raw_distance == 0) continue;
      if (dual && b % 2 == 1 &&
          load_le<std::uint16_t>(partner + kSlotStride * static_cast<std::size_t>(j)) ==
              raw_distance) {
        continue;  // single echo: both blocks of the pair carry it
      }
      const int laser = config_.model == Model::kVlp16 ? j % kVlp16LasersPerSequence : j;
      const auto li = static_cast<std::size_t>(laser);
      const LaserCalibration& cal = calibration_.lasers[li];
      float distance = static_cast<float>(raw_distance) * distance_resolution_m_;
      distance += static_cast<float>(cal.dist_correction_m);
      if (!(distance > min_range && distance < max_range)) continue;

      float interp = 0.0F;
      if (config_.interpolation == AzimuthInterpolation::kNebulaCompat) {
        if (config_.model == Model::kVlp16) {
          const int firing = j / kVlp16LasersPerSequence;
          interp = step[b] *
                   (static_cast<float>(laser) * kVlpFiringUs +
                    static_cast<float>(firing) * kVlpSequenceUs) /
                   kVlp16BlockUs;
        } else {
          interp = step[b] * kVlpFiringUs / kVlpSequenceUs * static_cast<float>(j);
        }
      } else {
        const std::uint32_t t_in_block =
            firing_offset_ns(config_.model, false, 0, j);  // time since the block's first firing
        interp = step[b] * static_cast<float>(t_in_block) / block_ns;
      }
      const float with_step = static_cast<float>(base[b]) + interp;
      float corrected = static_cast<float>(static_cast<double>(with_step) - rot_cdeg_exact_[li]);
      if (corrected < 0.0F) corrected += static_cast<float>(kFullCircleCdeg);
      long az = std::lround(corrected) % kFullCircleCdeg;
      if (az < 0) az += kFullCircleCdeg;
      const auto azi = static_cast<std::size_t>(az);

      const float cos_a = cos_azimuth_[azi];
      const float sin_a = sin_azimuth_[azi];
      const float h = static_cast<float>(cal.horiz_offset_m);
      const float v = static_cast<float>(cal.vert_offset_m);
      // drivers/FORMATS.md §1.7: Velodyne frame (X right, Y forward), then ROS x = Y_v, y = -X_v.
      const float xy = distance * cos_vert_[li] - v * sin_vert_[li];
      const float x_v = xy * sin_a - h * cos_a;
      const float y_v = xy * cos_a + h * sin_a;
      const float z_v = distance * sin_vert_[li] + v * cos_vert_[li];

      DecodedPoint& point = out.emplace_back();
      point.x = y_v;
      point.y = -x_v;
      point.z = z_v;
      point.range_m = distance;
      point.intensity = slot[2];
      point.laser_id = static_cast<std::uint8_t>(laser);
      point.ring = cal.ring;
      point.azimuth_cdeg = static_cast<std::uint16_t>(az);
      point.block_azimuth_cdeg = raw_az[b];
      point.block = static_cast<std::uint8_t>(b);
      point.kind = kind;
      point.packet_offset_ns = firing_offset_ns(config_.model, dual, b, j);
      point.stamp_ns = packet_ns + point.packet_offset_ns;
    }
  }
  return PacketStatus::kOk;
}

}  // namespace liod::drivers::velodyne
