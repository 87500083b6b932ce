#include "liod/drivers/ouster/packet.hpp"

#include <array>
#include <cstring>
#include <limits>

namespace liod::drivers::ouster {
namespace {

constexpr int kBitsPerByte = 8;

// Legacy column layout (drivers/FORMATS.md §2.3).
constexpr int kLegacyColumnHeader = 16;
constexpr int kLegacyColumnFooter = 4;
constexpr std::size_t kLegacyTimestamp = 0;
constexpr std::size_t kLegacyMeasurementId = 8;
constexpr std::size_t kLegacyFrameId = 10;
constexpr std::size_t kLegacyEncoderCount = 12;
constexpr std::uint32_t kLegacyColumnValid = 0xFFFFFFFFU;

// Non-legacy layout (drivers/FORMATS.md §2.4).
constexpr int kPacketHeader = 32;
constexpr int kColumnHeader = 12;
constexpr int kPacketFooter = 32;
constexpr int kCrcBytes = 8;
constexpr std::size_t kColTimestamp = 0;
constexpr std::size_t kColMeasurementId = 8;
constexpr std::size_t kColStatus = 10;
constexpr std::uint16_t kColStatusValid = 0x1;
// STANDARD header.
constexpr std::size_t kStdPacketType = 0;
constexpr std::size_t kStdFrameId = 2;
constexpr std::size_t kStdInitId = 4;
constexpr std::size_t kStdSerial = 7;
constexpr std::size_t kStdAlertFlags = 12;
// FUSA header.
constexpr std::size_t kFusaPacketType = 0;
constexpr std::size_t kFusaInitId = 1;
constexpr std::size_t kFusaFrameId = 4;
constexpr std::size_t kFusaAlertFlags = 8;
constexpr std::size_t kFusaSerial = 11;
constexpr int kInitIdBytes = 3;
constexpr int kSerialBytes = 5;

constexpr int kFirstCrcFirmware = 3;
constexpr int kFirstCalibratedReflectivityFirmware = 2;
constexpr int kLegacyFw1ReflectivityBits = 16;
constexpr std::uint64_t kCrc64Poly = 0xC96C5795D7870F42ULL;  // ECMA-182, reflected

constexpr std::array<std::uint64_t, 256> make_crc_table() {
  std::array<std::uint64_t, 256> t{};
  for (std::uint64_t i = 0; i < 256; ++i) {
    std::uint64_t c = i;
    for (int k = 0; k < kBitsPerByte; ++k) c = (c & 1U) != 0 ? (c >> 1) ^ kCrc64Poly : c >> 1;
    t[i] = c;
  }
  return t;
}
constexpr auto kCrcTable = make_crc_table();

// Slicing-by-8 (Kounavis & Berry, "A Systematic Approach to Building High Performance
// Software-based CRC Generators", 2005) for the reflected CRC: table k advances a byte through
// k further zero bytes, so eight input bytes fold into the register with eight look-ups.
constexpr std::array<std::array<std::uint64_t, 256>, 8> make_crc_slices() {
  std::array<std::array<std::uint64_t, 256>, 8> t{};
  t[0] = kCrcTable;
  for (std::size_t k = 1; k < 8; ++k) {
    for (std::size_t i = 0; i < 256; ++i) {
      t[k][i] = (t[k - 1][i] >> kBitsPerByte) ^ kCrcTable[t[k - 1][i] & 0xFFU];
    }
  }
  return t;
}
constexpr auto kCrcSlices = make_crc_slices();

// Profile tables: drivers/FORMATS.md §2.3 and §2.5 ([OUS-SDK] parsing.cpp L170-315). LEGACY
// reflectivity is the low byte of its 16-bit slot, as in the current SDK, except on firmware 1.x
// (see kLegacyFw1ReflectivityBits). drivers/FORMATS.md §2.3 marks the width conflict; the SDK's
// digests of the real LEGACY captures decide it: 8 bits on firmware 2.0/2.1 (tests/pcaps), 16
// bits on firmware 1.14 (the 2021 SDK's os-992011000121 digest).
constexpr ProfileLayout kLegacy{.name = "LEGACY",
                                .legacy = true,
                                .bytes_per_pixel = 12,
                                .range = {0, 20, 0},
                                .reflectivity = {32, 8, 0},
                                .signal = {48, 16, 0},
                                .near_ir = {64, 16, 0},
                                .flags = {28, 4, 0}};
constexpr ProfileLayout kSingle{.name = "RNG19_RFL8_SIG16_NIR16",
                                .bytes_per_pixel = 12,
                                .range = {0, 19, 0},
                                .reflectivity = {32, 8, 0},
                                .signal = {48, 16, 0},
                                .near_ir = {64, 16, 0},
                                .flags = {19, 5, 0}};
constexpr ProfileLayout kDual{.name = "RNG19_RFL8_SIG16_NIR16_DUAL",
                              .bytes_per_pixel = 16,
                              .range = {0, 19, 0},
                              .reflectivity = {24, 8, 0},
                              .signal = {64, 16, 0},
                              .near_ir = {96, 16, 0},
                              .range2 = {32, 19, 0},
                              .flags = {19, 5, 0},
                              .reflectivity2 = {56, 8, 0},
                              .signal2 = {80, 16, 0},
                              .flags2 = {51, 5, 0}};
constexpr ProfileLayout kLowRate{.name = "RNG15_RFL8_NIR8",
                                 .bytes_per_pixel = 4,
                                 .range = {0, 15, 3},
                                 .reflectivity = {16, 8, 0},
                                 .near_ir = {24, 8, 4},
                                 .flags = {15, 1, 0}};
constexpr ProfileLayout kLowRateDual{.name = "RNG15_RFL8_NIR8_DUAL",
                                     .bytes_per_pixel = 8,
                                     .range = {0, 15, 3},
                                     .reflectivity = {16, 8, 0},
                                     .near_ir = {24, 8, 4},
                                     .range2 = {32, 15, 3},
                                     .flags = {15, 1, 0},
                                     .reflectivity2 = {48, 8, 0},
                                     .flags2 = {47, 1, 0}};
constexpr std::array<ProfileLayout, 5> kProfiles{kLegacy, kSingle, kDual, kLowRate, kLowRateDual};
constexpr std::string_view kFusaPrefix = "FUSA_";

std::uint64_t load_uint(const std::uint8_t* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << kBitsPerByte) | p[i];
  return v;
}

void store_uint(std::uint8_t* p, int bytes, std::uint64_t v) {
  for (int i = 0; i < bytes; ++i) {
    p[i] = static_cast<std::uint8_t>(v & 0xFFU);
    v >>= kBitsPerByte;
  }
}

std::uint32_t get_field(const std::uint8_t* px, const PixelField& f) {
  if (f.width == 0) return 0;
  const int byte = f.bit / kBitsPerByte;
  const int shift = f.bit % kBitsPerByte;
  const int bytes = (shift + f.width + kBitsPerByte - 1) / kBitsPerByte;
  return load_bits_le(px + byte, bytes, shift, f.width) << f.upshift;
}

void put_field(std::uint8_t* px, const PixelField& f, std::uint32_t value) {
  if (f.width == 0) return;
  const int byte = f.bit / kBitsPerByte;
  const int shift = f.bit % kBitsPerByte;
  const int bytes = (shift + f.width + kBitsPerByte - 1) / kBitsPerByte;
  const std::uint64_t mask = ((1ULL << f.width) - 1ULL) << shift;
  std::uint64_t w = load_uint(px + byte, bytes);
  w = (w & ~mask) | ((static_cast<std::uint64_t>(value >> f.upshift) << shift) & mask);
  store_uint(px + byte, bytes, w);
}

bool sized_for(const LidarPacket& p, std::size_t pixels, std::size_t columns) {
  return p.range_mm.size() == pixels && p.range2_mm.size() == pixels &&
         p.reflectivity.size() == pixels && p.signal.size() == pixels &&
         p.near_ir.size() == pixels && p.flags.size() == pixels &&
         p.reflectivity2.size() == pixels && p.signal2.size() == pixels &&
         p.flags2.size() == pixels && p.columns.size() == columns;
}

}  // namespace

std::optional<ProfileLayout> find_profile(std::string_view name) {
  if (name.starts_with(kFusaPrefix)) name.remove_prefix(kFusaPrefix.size());
  for (const ProfileLayout& p : kProfiles) {
    if (p.name == name) return p;
  }
  return std::nullopt;
}

PacketSizes packet_sizes(const ProfileLayout& layout, int pixels_per_column,
                         int columns_per_packet) {
  PacketSizes s;
  s.header = layout.legacy ? 0 : kPacketHeader;
  s.column_header = layout.legacy ? kLegacyColumnHeader : kColumnHeader;
  s.column_footer = layout.legacy ? kLegacyColumnFooter : 0;
  s.footer = layout.legacy ? 0 : kPacketFooter;
  s.column = s.column_header + pixels_per_column * layout.bytes_per_pixel + s.column_footer;
  s.packet = s.header + columns_per_packet * s.column + s.footer;
  return s;
}

std::uint64_t crc64_xz(Bytes data) {
  std::uint64_t crc = ~0ULL;
  const std::uint8_t* p = data.data();
  std::size_t n = data.size();
  for (; n >= 8; n -= 8, p += 8) {
    crc ^= load_le<std::uint64_t>(p);
    crc = kCrcSlices[7][crc & 0xFFU] ^ kCrcSlices[6][(crc >> 8U) & 0xFFU] ^
          kCrcSlices[5][(crc >> 16U) & 0xFFU] ^ kCrcSlices[4][(crc >> 24U) & 0xFFU] ^
          kCrcSlices[3][(crc >> 32U) & 0xFFU] ^ kCrcSlices[2][(crc >> 40U) & 0xFFU] ^
          kCrcSlices[1][(crc >> 48U) & 0xFFU] ^ kCrcSlices[0][crc >> 56U];
  }
  for (; n > 0; --n, ++p) crc = kCrcTable[(crc ^ *p) & 0xFFU] ^ (crc >> kBitsPerByte);
  return ~crc;
}

std::string_view to_string(PacketStatus s) {
  switch (s) {
    case PacketStatus::kOk:
      return "ok";
    case PacketStatus::kWrongSize:
      return "wrong size";
    case PacketStatus::kBadInitId:
      return "init_id differs from metadata";
    case PacketStatus::kBadSerial:
      return "prod_sn differs from metadata";
    case PacketStatus::kBadCrc:
      return "CRC-64 mismatch";
    case PacketStatus::kFrameIdMismatch:
      return "columns disagree on frame id";
  }
  return "unknown";
}

std::expected<LidarPacketCodec, std::string> LidarPacketCodec::create(const Metadata& meta) {
  const auto layout = find_profile(meta.udp_profile_lidar);
  if (!layout) return std::unexpected("unknown udp_profile_lidar '" + meta.udp_profile_lidar + "'");
  if (meta.header_type != "STANDARD" && meta.header_type != "FUSA") {
    return std::unexpected("unknown header_type '" + meta.header_type + "'");
  }
  if (meta.pixels_per_column <= 0 || meta.columns_per_packet <= 0 || meta.columns_per_frame <= 0) {
    return std::unexpected(std::string("metadata has no data format"));
  }
  LidarPacketCodec c;
  c.layout_ = *layout;
  // Firmware 1.x sends a 16-bit (uncalibrated) reflectivity. An unknown version (0) decodes as the
  // current SDK does: flat metadata JSON does not imply firmware 1.x (2.0/2.1 write it too).
  const bool firmware_1 =
      meta.firmware_major > 0 && meta.firmware_major < kFirstCalibratedReflectivityFirmware;
  if (layout->legacy && firmware_1) c.layout_.reflectivity.width = kLegacyFw1ReflectivityBits;
  c.pixels_ = meta.pixels_per_column;
  c.columns_ = meta.columns_per_packet;
  c.columns_per_frame_ = meta.columns_per_frame;
  c.sizes_ = packet_sizes(c.layout_, c.pixels_, c.columns_);
  c.fusa_header_ = !layout->legacy && meta.header_type == "FUSA";
  // Firmware 2.x fills the CRC slot with a 0xDEADBEEF/0xC0DE placeholder; FUSA has none.
  c.has_crc_ = !layout->legacy && !c.fusa_header_ && meta.firmware_major >= kFirstCrcFirmware;
  c.expected_init_id_ = meta.init_id;
  c.expected_serial_ = meta.serial;
  return c;
}

LidarPacket LidarPacketCodec::make_packet() const {
  LidarPacket p;
  const auto n = static_cast<std::size_t>(pixels_ * columns_);
  p.columns.resize(static_cast<std::size_t>(columns_));
  p.range_mm.resize(n);
  p.range2_mm.resize(n);
  p.reflectivity.resize(n);
  p.signal.resize(n);
  p.near_ir.resize(n);
  p.flags.resize(n);
  p.reflectivity2.resize(n);
  p.signal2.resize(n);
  p.flags2.resize(n);
  return p;
}

PacketStatus LidarPacketCodec::decode(Bytes data, LidarPacket& out) const {
  const auto n = static_cast<std::size_t>(pixels_ * columns_);
  if (data.size() != static_cast<std::size_t>(sizes_.packet) ||
      !sized_for(out, n, static_cast<std::size_t>(columns_))) {
    return PacketStatus::kWrongSize;
  }
  const std::uint8_t* base = data.data();
  if (!layout_.legacy) {
    if (fusa_header_) {
      out.packet_type = base[kFusaPacketType];
      out.init_id = static_cast<std::uint32_t>(load_uint(base + kFusaInitId, kInitIdBytes));
      out.frame_id = load_le<std::uint32_t>(base + kFusaFrameId);
      out.alert_flags = base[kFusaAlertFlags];
      out.serial = load_uint(base + kFusaSerial, kSerialBytes);
    } else {
      out.packet_type = load_le<std::uint16_t>(base + kStdPacketType);
      out.frame_id = load_le<std::uint16_t>(base + kStdFrameId);
      out.init_id = static_cast<std::uint32_t>(load_uint(base + kStdInitId, kInitIdBytes));
      out.serial = load_uint(base + kStdSerial, kSerialBytes);
      out.alert_flags = base[kStdAlertFlags];
    }
    if (expected_init_id_ != 0 && out.init_id != expected_init_id_) return PacketStatus::kBadInitId;
    if (expected_serial_ != 0 && out.serial != expected_serial_) return PacketStatus::kBadSerial;
    if (has_crc_) {
      const std::size_t body = data.size() - kCrcBytes;
      if (crc64_xz(data.first(body)) != load_le<std::uint64_t>(base + body)) {
        return PacketStatus::kBadCrc;
      }
    }
  } else {
    out.packet_type = 0;
    out.init_id = 0;
    out.serial = 0;
    out.alert_flags = 0;
    out.frame_id = load_le<std::uint16_t>(base + kLegacyFrameId);
  }
  for (int c = 0; c < columns_; ++c) {
    const std::uint8_t* col = base + sizes_.header + c * sizes_.column;
    ColumnHeader& h = out.columns[static_cast<std::size_t>(c)];
    bool valid = false;
    if (layout_.legacy) {
      h.timestamp_ns = load_le<std::uint64_t>(col + kLegacyTimestamp);
      h.measurement_id = load_le<std::uint16_t>(col + kLegacyMeasurementId);
      if (load_le<std::uint16_t>(col + kLegacyFrameId) != out.frame_id) {
        return PacketStatus::kFrameIdMismatch;
      }
      h.encoder_count = load_le<std::uint32_t>(col + kLegacyEncoderCount);
      h.status = load_le<std::uint32_t>(col + sizes_.column - kLegacyColumnFooter);
      valid = h.status == kLegacyColumnValid;
    } else {
      h.timestamp_ns = load_le<std::uint64_t>(col + kColTimestamp);
      h.measurement_id = load_le<std::uint16_t>(col + kColMeasurementId);
      h.encoder_count = 0;
      h.status = load_le<std::uint16_t>(col + kColStatus);
      valid = (h.status & kColStatusValid) != 0;
    }
    // A column stamp must fit StampNs (int64 ns): a larger one is not a time.
    h.valid =
        valid && h.measurement_id < columns_per_frame_ &&
        h.timestamp_ns <= static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
    const std::uint8_t* px = col + sizes_.column_header;
    for (int r = 0; r < pixels_; ++r, px += layout_.bytes_per_pixel) {
      const auto i = static_cast<std::size_t>(c * pixels_ + r);
      out.range_mm[i] = get_field(px, layout_.range);
      out.range2_mm[i] = get_field(px, layout_.range2);
      out.reflectivity[i] = static_cast<std::uint16_t>(get_field(px, layout_.reflectivity));
      out.signal[i] = static_cast<std::uint16_t>(get_field(px, layout_.signal));
      out.near_ir[i] = static_cast<std::uint16_t>(get_field(px, layout_.near_ir));
      out.flags[i] = static_cast<std::uint8_t>(get_field(px, layout_.flags));
      out.reflectivity2[i] = static_cast<std::uint16_t>(get_field(px, layout_.reflectivity2));
      out.signal2[i] = static_cast<std::uint16_t>(get_field(px, layout_.signal2));
      out.flags2[i] = static_cast<std::uint8_t>(get_field(px, layout_.flags2));
    }
  }
  return PacketStatus::kOk;
}

bool LidarPacketCodec::encode(const LidarPacket& in, std::span<std::uint8_t> out) const {
  const auto n = static_cast<std::size_t>(pixels_ * columns_);
  if (out.size() != static_cast<std::size_t>(sizes_.packet) ||
      !sized_for(in, n, static_cast<std::size_t>(columns_))) {
    return false;
  }
  std::memset(out.data(), 0, out.size());
  std::uint8_t* base = out.data();
  if (!layout_.legacy) {
    if (fusa_header_) {
      base[kFusaPacketType] = static_cast<std::uint8_t>(in.packet_type);
      store_uint(base + kFusaInitId, kInitIdBytes, in.init_id);
      store_uint(base + kFusaFrameId, sizeof(std::uint32_t), in.frame_id);
      base[kFusaAlertFlags] = in.alert_flags;
      store_uint(base + kFusaSerial, kSerialBytes, in.serial);
    } else {
      store_uint(base + kStdPacketType, sizeof(std::uint16_t), in.packet_type);
      store_uint(base + kStdFrameId, sizeof(std::uint16_t), in.frame_id);
      store_uint(base + kStdInitId, kInitIdBytes, in.init_id);
      store_uint(base + kStdSerial, kSerialBytes, in.serial);
      base[kStdAlertFlags] = in.alert_flags;
    }
  }
  for (int c = 0; c < columns_; ++c) {
    std::uint8_t* col = base + sizes_.header + c * sizes_.column;
    const ColumnHeader& h = in.columns[static_cast<std::size_t>(c)];
    if (layout_.legacy) {
      store_uint(col + kLegacyTimestamp, sizeof(std::uint64_t), h.timestamp_ns);
      store_uint(col + kLegacyMeasurementId, sizeof(std::uint16_t), h.measurement_id);
      store_uint(col + kLegacyFrameId, sizeof(std::uint16_t), in.frame_id);
      store_uint(col + kLegacyEncoderCount, sizeof(std::uint32_t), h.encoder_count);
      store_uint(col + sizes_.column - kLegacyColumnFooter, sizeof(std::uint32_t),
                 h.valid ? kLegacyColumnValid : 0U);
    } else {
      store_uint(col + kColTimestamp, sizeof(std::uint64_t), h.timestamp_ns);
      store_uint(col + kColMeasurementId, sizeof(std::uint16_t), h.measurement_id);
      store_uint(col + kColStatus, sizeof(std::uint16_t), h.valid ? kColStatusValid : 0U);
    }
    std::uint8_t* px = col + sizes_.column_header;
    for (int r = 0; r < pixels_; ++r, px += layout_.bytes_per_pixel) {
      const auto i = static_cast<std::size_t>(c * pixels_ + r);
      put_field(px, layout_.range, in.range_mm[i]);
      put_field(px, layout_.range2, in.range2_mm[i]);
      put_field(px, layout_.reflectivity, in.reflectivity[i]);
      put_field(px, layout_.signal, in.signal[i]);
      put_field(px, layout_.near_ir, in.near_ir[i]);
      put_field(px, layout_.flags, in.flags[i]);
      put_field(px, layout_.reflectivity2, in.reflectivity2[i]);
      put_field(px, layout_.signal2, in.signal2[i]);
      put_field(px, layout_.flags2, in.flags2[i]);
    }
  }
  if (has_crc_) {
    const std::size_t body = out.size() - kCrcBytes;
    store_uint(base + body, kCrcBytes, crc64_xz(Bytes(out.data(), body)));
  }
  return true;
}

}  // namespace liod::drivers::ouster
