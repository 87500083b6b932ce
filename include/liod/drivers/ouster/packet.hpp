#pragma once
/// @file packet.hpp
/// Ouster lidar packet layouts as data tables and a bounds-checked decoder / encoder over byte
/// spans (drivers/FORMATS.md §2.2-§2.5). Index convention of decoded fields: column c (0 ..
/// columns_per_packet-1) and row r (0 .. pixels_per_column-1, row 0 = first channel block) map to
/// c * pixels_per_column + r. Decoders hold no mutable state: thread-safe for concurrent calls on
/// distinct output buffers.

#include <cstdint>
#include <expected>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "liod/drivers/bytes.hpp"
#include "liod/drivers/ouster/metadata.hpp"

namespace liod::drivers::ouster {

/// One bit field of a pixel: bits [bit, bit + width) of the little-endian pixel, value << upshift.
struct PixelField {
  int bit = 0;
  int width = 0;  ///< 0 = field absent in this profile
  int upshift = 0;
};

/// The layout of a lidar UDP profile (drivers/FORMATS.md §2.3-§2.5). Bit positions and widths are
/// those of the Ouster SDK's field tables ([OUS-SDK] parsing.cpp), so decoded values equal the
/// SDK's ChanField images (checked against its per-field digests in test_ouster_digest).
struct ProfileLayout {
  std::string_view name;
  bool legacy = false;  ///< LEGACY: no packet header/footer, 16-B column header, 4-B column status
  int bytes_per_pixel = 0;
  PixelField range{};  ///< [mm] after upshift
  /// Calibrated reflectivity, 8 bits: LEGACY carries it in the low byte of a 16-bit slot whose
  /// high byte is not reflectivity (firmware 2.0 fills it). Exception: on LEGACY firmware 1.x
  /// (Metadata::firmware_major == 1) the codec's layout() reads the whole slot, a 16-bit
  /// uncalibrated reflectivity.
  PixelField reflectivity{};
  PixelField signal{};
  PixelField near_ir{};
  PixelField range2{};         ///< second return [mm], dual profiles only
  PixelField flags{};          ///< per-pixel flag bits (FLAGS), as the SDK exposes them
  PixelField reflectivity2{};  ///< dual profiles only
  PixelField signal2{};        ///< dual RNG19 only
  PixelField flags2{};         ///< dual profiles only
};

/// The layout for a profile name, or nullopt for an unknown profile. The FUSA variant of a profile
/// has the same pixel layout as the non-FUSA one.
[[nodiscard]] std::optional<ProfileLayout> find_profile(std::string_view name);

/// Byte sizes of one packet (drivers/FORMATS.md §2.2, [OUS-SDK] parsing.cpp L453-473).
struct PacketSizes {
  int header = 0;
  int column_header = 0;
  int column_footer = 0;
  int footer = 0;
  int column = 0;
  int packet = 0;
};
[[nodiscard]] PacketSizes packet_sizes(const ProfileLayout& layout, int pixels_per_column,
                                       int columns_per_packet);

/// CRC-64/XZ (ECMA-182 reflected, init and xorout all ones) over `data`.
[[nodiscard]] std::uint64_t crc64_xz(Bytes data);

enum class PacketStatus : std::uint8_t {
  kOk,
  kWrongSize,        ///< length differs from the metadata's lidar packet size
  kBadInitId,        ///< header init_id differs from metadata (when metadata has one)
  kBadSerial,        ///< header prod_sn differs from metadata (when metadata has one)
  kBadCrc,           ///< STANDARD non-legacy footer CRC mismatch
  kFrameIdMismatch,  ///< LEGACY: columns of one packet disagree on frame id
};
[[nodiscard]] std::string_view to_string(PacketStatus s);

struct ColumnHeader {
  std::uint64_t timestamp_ns = 0;
  std::uint16_t measurement_id = 0;
  /// status bit0 (non-legacy) / status word 0xFFFFFFFF (legacy), and measurement id < W
  bool valid = false;
  /// The raw column status as decoded: the 32-bit column footer (legacy) or the 16-bit status
  /// word (non-legacy). encode() ignores it and writes the status implied by `valid`.
  std::uint32_t status = 0;
  /// Encoder count (legacy column header bytes 12-15, 90112 ticks per turn); 0 in other profiles.
  std::uint32_t encoder_count = 0;
};

/// Decoded contents of one lidar packet; sized once by LidarPacketCodec::make_packet and reused.
struct LidarPacket {
  std::uint32_t frame_id = 0;
  std::uint32_t init_id = 0;
  std::uint64_t serial = 0;
  std::uint16_t packet_type = 0;
  std::uint8_t alert_flags = 0;
  std::vector<ColumnHeader> columns;
  std::vector<std::uint32_t> range_mm;
  std::vector<std::uint32_t> range2_mm;
  std::vector<std::uint16_t> reflectivity;
  std::vector<std::uint16_t> signal;
  std::vector<std::uint16_t> near_ir;
  std::vector<std::uint8_t> flags;
  std::vector<std::uint16_t> reflectivity2;  ///< dual profiles only, else 0
  std::vector<std::uint16_t> signal2;        ///< dual RNG19 only, else 0
  std::vector<std::uint8_t> flags2;          ///< dual profiles only, else 0
};

/// Decoder and encoder for the lidar packets of one sensor configuration.
class LidarPacketCodec {
 public:
  /// Fails when the metadata's profile or header type is unknown.
  [[nodiscard]] static std::expected<LidarPacketCodec, std::string> create(const Metadata& meta);

  [[nodiscard]] const ProfileLayout& layout() const { return layout_; }
  [[nodiscard]] const PacketSizes& sizes() const { return sizes_; }
  [[nodiscard]] int pixels_per_column() const { return pixels_; }
  [[nodiscard]] int columns_per_packet() const { return columns_; }
  /// True when packets carry a CRC-64 footer: STANDARD non-legacy header and firmware >= 3
  /// (firmware 2.x writes a placeholder there).
  [[nodiscard]] bool has_crc() const { return has_crc_; }

  /// A packet buffer with every field sized for this configuration.
  [[nodiscard]] LidarPacket make_packet() const;

  /// Decodes `data` into `out` (sized by make_packet; no allocation). On any status but kOk the
  /// contents of `out` are unspecified and must not be used.
  [[nodiscard]] PacketStatus decode(Bytes data, LidarPacket& out) const;

  /// Writes `in` as a packet into `out` (exactly sizes().packet bytes, or false), with CRC when the
  /// profile has one. Values are truncated to their field widths; ranges lose the low upshift bits.
  [[nodiscard]] bool encode(const LidarPacket& in, std::span<std::uint8_t> out) const;

 private:
  LidarPacketCodec() = default;

  ProfileLayout layout_;
  PacketSizes sizes_;
  int pixels_ = 0;
  int columns_ = 0;
  int columns_per_frame_ = 0;
  bool fusa_header_ = false;
  bool has_crc_ = false;
  std::uint32_t expected_init_id_ = 0;
  std::uint64_t expected_serial_ = 0;
};

}  // namespace liod::drivers::ouster
