#pragma once
/// @file velodyne.hpp
/// Velodyne VLP-16 / VLP-32C / HDL-32E decoding: calibration (ros-drivers YAML or built-in
/// defaults), 1206-byte data packets -> points, sweep assembly, 512-byte position packets.
/// Facts from drivers/FORMATS.md §1 (packet layout §1.2, geometry §1.3,
/// timing §1.4, azimuth interpolation §1.5, dual return §1.6, XYZ §1.7, position packet §1.8).
/// Output frame: ROS sensor frame (x forward, y left, z up) [m]. All classes are single-threaded
/// (one instance per thread); free functions are pure and thread-safe.

#include <array>
#include <cstdint>
#include <expected>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "liod/drivers/bytes.hpp"
#include "liod/drivers/push_status.hpp"
#include "liod/types/scan.hpp"
#include "liod/types/stamp.hpp"

namespace liod::drivers::velodyne {

inline constexpr std::size_t kDataPacketSize = 1206;
inline constexpr std::size_t kPositionPacketSize = 512;
inline constexpr int kBlocksPerPacket = 12;
inline constexpr int kSlotsPerBlock = 32;
inline constexpr int kPointsPerPacket = kBlocksPerPacket * kSlotsPerBlock;

enum class Model : std::uint8_t { kVlp16, kVlp32c, kHdl32e };

/// Product id byte (offset 1205) of a model.
std::uint8_t product_id(Model model);
/// The model's name as Velodyne writes it ("VLP-16", "VLP-32C", "HDL-32E").
std::string_view to_string(Model model);
/// The product a factory byte names (drivers/FORMATS.md §1.2: 0x21 HDL-32E, 0x22 VLP-16, 0x23
/// VLP-32A/B, 0x24 Puck Hi-Res, 0x28 VLP-32C, 0x31 Velarray, 0x63 / 0xA1 VLS-128), "" for another
/// byte.
std::string_view product_name(std::uint8_t id);

/// Return-mode byte (offset 1204).
enum class ReturnMode : std::uint8_t { kStrongest = 0x37, kLast = 0x38, kDual = 0x39 };

/// One laser of a calibration; angles [rad], lengths [m] as in the ros-drivers YAML.
struct LaserCalibration {
  int laser_id = 0;
  double rot_correction_rad = 0.0;   ///< azimuth correction, subtracted from the azimuth
  double vert_correction_rad = 0.0;  ///< elevation angle (positive up)
  double dist_correction_m = 0.0;    ///< added to every non-zero range
  double vert_offset_m = 0.0;        ///< vert_offset_correction
  double horiz_offset_m = 0.0;       ///< horiz_offset_correction
  std::uint16_t ring = 0;            ///< rank by elevation, 0 = lowest
};

/// Calibration of one sensor; lasers[i] is data-slot laser id i.
struct Calibration {
  std::vector<LaserCalibration> lasers;
  double distance_resolution_m = 0.002;
};

/// Built-in default calibration of a model (drivers/FORMATS.md §1.3).
Calibration default_calibration(Model model);

/// Parses a ros-drivers calibration YAML text (`lasers: [{laser_id, rot_correction,
/// vert_correction, dist_correction, vert_offset_correction, horiz_offset_correction, ...}]`,
/// `num_lasers`, `distance_resolution`). `source` names the file in error messages. Rings are
/// assigned by sorting the lasers by vertical angle.
std::expected<Calibration, std::string> parse_calibration_yaml(std::string_view text,
                                                               std::string_view source);
/// Reads and parses a calibration file.
std::expected<Calibration, std::string> load_calibration_yaml(const std::string& path);

/// How the azimuth of each firing is interpolated between block azimuths.
enum class AzimuthInterpolation : std::uint8_t {
  /// By firing time (drivers/FORMATS.md §1.5): step to the next block with a different azimuth,
  /// the last block(s) reuse the previous step. The default.
  kFiringTime,
  /// Reproduces tier4/nebula @ 606ac41 exactly (its reference .pcd files): VLP-32C steps per slot
  /// instead of per pair, the last block gets a zero step, dual-return odd blocks take the next
  /// pair's azimuth. Only for comparing with nebula output.
  kNebulaCompat,
};

struct DecoderConfig {
  Model model = Model::kVlp16;
  double min_range_m = 0.3;    ///< points with range <= this are dropped
  double max_range_m = 300.0;  ///< points with range >= this are dropped
  AzimuthInterpolation interpolation = AzimuthInterpolation::kFiringTime;
};

/// Return of a point in dual mode.
enum class ReturnKind : std::uint8_t { kStrongest, kLast, kDualLast, kDualSecond };

/// A decoded firing with the metadata a sweep assembler (or a comparison) needs.
struct DecodedPoint {
  float x = 0.0F;  ///< [m] ROS sensor frame
  float y = 0.0F;
  float z = 0.0F;
  float range_m = 0.0F;
  std::uint8_t intensity = 0;            ///< calibrated reflectivity 0..255
  std::uint8_t laser_id = 0;             ///< data slot laser id
  std::uint16_t ring = 0;                ///< 0 = lowest beam
  std::uint16_t azimuth_cdeg = 0;        ///< corrected azimuth [0.01 deg], 0..35999
  std::uint16_t block_azimuth_cdeg = 0;  ///< raw azimuth of the point's block [0.01 deg]
  std::uint8_t block = 0;                ///< block index 0..11
  ReturnKind kind = ReturnKind::kStrongest;
  std::uint32_t packet_offset_ns = 0;  ///< firing time minus packet timestamp [ns]
  StampNs stamp_ns = 0;                ///< absolute firing time [ns]
};

enum class PacketStatus : std::uint8_t {
  kOk,
  kWrongSize,
  kBadBlockFlag,
  kBadAzimuth,
  kBadTimestamp,
  kUnknownReturnMode,
  kWrongProduct,         ///< a product id of no Velodyne product (see product_name)
  kCalibrationMismatch,  ///< calibration has fewer lasers than the model
};
std::string_view to_string(PacketStatus status);

/// Header facts of a data packet.
struct PacketInfo {
  std::uint32_t us_past_hour = 0;
  ReturnMode return_mode = ReturnMode::kStrongest;
  std::uint8_t product_id = 0;
  StampNs stamp_ns = 0;  ///< absolute packet timestamp [ns]
  std::uint16_t first_azimuth_cdeg = 0;
  std::uint16_t last_azimuth_cdeg = 0;
  /// The product id names another Velodyne product than the configured model; the packet was
  /// decoded as the configured model (early VLP-16 firmware writes 0x21, the HDL-32E's id).
  bool product_mismatch = false;
};

/// Absolute time [ns] of a "microseconds past the hour" stamp: the hour is taken from
/// `reference_ns` (a host clock or GPRMC time) and the result moved by one hour when it is more
/// than 30 min away from the reference (drivers/FORMATS.md §1.4, absolute time).
StampNs resolve_hour(std::uint32_t us_past_hour, StampNs reference_ns);

/// Firing time of (block, slot) after the packet timestamp [ns] (drivers/FORMATS.md §1.4).
std::uint32_t firing_offset_ns(Model model, bool dual, int block, int slot);

/// Decodes data packets. Holds precomputed trigonometry; no allocation per packet when the output
/// vector keeps its capacity.
class Decoder {
 public:
  Decoder(DecoderConfig config, Calibration calibration);

  /// Decodes one 1206-byte payload, appending its points (distance 0, out of range and dual
  /// duplicates dropped) to `out`. `reference_ns` supplies the hour of the timestamp. On any
  /// status other than kOk nothing is appended. A product id of another Velodyne product is
  /// decoded as the configured model and flagged in `info->product_mismatch`; only an id of no
  /// Velodyne product gives kWrongProduct.
  PacketStatus decode(Bytes payload, StampNs reference_ns, std::vector<DecodedPoint>& out,
                      PacketInfo* info = nullptr) const;

  const DecoderConfig& config() const { return config_; }
  const Calibration& calibration() const { return calibration_; }

 private:
  DecoderConfig config_;
  Calibration calibration_;
  float distance_resolution_m_ = 0.002F;
  std::vector<float> cos_vert_, sin_vert_;
  std::vector<double> rot_cdeg_exact_;            ///< rot_correction [0.01 deg]
  std::vector<float> cos_azimuth_, sin_azimuth_;  ///< per 0.01 deg
};

/// Counters of a stream of data packets.
struct StreamStats {
  std::uint64_t packets = 0;             ///< accepted packets
  std::uint64_t malformed = 0;           ///< rejected by the decoder
  std::uint64_t duplicates = 0;          ///< same timestamp as an earlier packet of the sweep
  std::uint64_t reordered = 0;           ///< timestamp earlier than the previous packet (dropped)
  std::uint64_t lost = 0;                ///< estimated missing packets from timestamp gaps
  std::uint64_t sweeps = 0;              ///< completed sweeps
  std::uint64_t partial_sweeps = 0;      ///< ended early: a time jump / stall longer than 1 s
  std::uint64_t product_mismatches = 0;  ///< accepted packets with another product's id
};

struct ScanAssemblerConfig {
  double cut_azimuth_deg = 0.0;  ///< a sweep ends when the corrected azimuth crosses this angle
  /// Nominal packet period [ns]; gaps above 1.5x count as lost packets. 0 = per model default.
  std::int64_t packet_period_ns = 0;
};

/// Cuts decoded packets into sweeps where the block (firing) azimuth, not the per-laser corrected
/// one, crosses the cut angle, so all lasers of a firing stay in one sweep; each point's offset_ns
/// is measured from the sweep's first point. Packets with the timestamp of the previous packet
/// (duplicates) or an earlier one (reordered) are dropped and counted; timestamp gaps above 1.5
/// packet periods count the missing packets as lost. Only push() allocates, and only while the
/// sweep buffers grow.
class ScanAssembler {
 public:
  using Status = PushStatus<PacketStatus>;

  ScanAssembler(Decoder decoder, ScanAssemblerConfig config = {});

  /// Feeds one payload. Returns the packet's verdict (malformed with the decoder's status,
  /// duplicate, reordered or accepted), true as bool when a sweep was completed; take it with
  /// take_sweep().
  Status push(Bytes payload, StampNs reference_ns);
  /// Moves the completed sweep into `scan` (its vector storage is swapped, not reallocated).
  void take_sweep(LidarScan& scan);
  /// Flushes the partial sweep in progress (end of stream); false when it is empty.
  bool flush(LidarScan& scan);

  const StreamStats& stats() const { return stats_; }
  /// The decoder's status of the last pushed packet.
  PacketStatus last_status() const { return last_status_; }
  /// Header facts of the last packet the decoder accepted.
  const PacketInfo& last_info() const { return last_info_; }

 private:
  void emit_current();

  Decoder decoder_;
  ScanAssemblerConfig config_;
  std::int64_t period_ns_ = 0;
  std::uint16_t cut_cdeg_ = 0;
  std::vector<DecodedPoint> packet_points_;
  std::vector<DecodedPoint> current_;
  LidarScan ready_;
  bool has_ready_ = false;
  bool has_last_ = false;
  std::int32_t last_phased_cdeg_ = 0;
  StampNs last_packet_ns_ = 0;
  PacketStatus last_status_ = PacketStatus::kOk;
  PacketInfo last_info_;
  StreamStats stats_;
};

/// What decided identify_model().
struct Identification {
  Model model = Model::kVlp16;
  std::string evidence;  ///< e.g. "packet period 1327 us = 12 blocks of 110.6 us (VLP-16), ..."
};

/// The model of a run of consecutive data packets of one sensor (1206 bytes, 12 block flags;
/// other payloads are skipped). Evidence, strongest first (tools/FORMATS.md, "Velodyne model"):
///  1. the firing-block duration, from the packets' timestamp step divided by the blocks per
///     packet (12, or 6 azimuths in dual mode): VLP-16 110.592 us, VLP-32C 55.296 us, HDL-32E
///     46.08 us. It does not depend on the rotation rate, unlike the azimuth step per block
///     (VLP-16 at 5 Hz and HDL-32E at 12 Hz both advance 0.2 deg per block), so it is what tells
///     an early VLP-16 (product id 0x21) from an HDL-32E. Needs two packets.
///  2. `calibration_lasers` (the given calibration file's laser count, 0 = none): 16 only fits
///     the VLP-16; with 32 the product id chooses between VLP-32C and HDL-32E.
///  3. the product id, when nothing above contradicts it.
/// The error says why no model fits (no data packet, timing of no model, contradictions).
std::expected<Identification, std::string> identify_model(std::span<const Bytes> payloads,
                                                          int calibration_lasers);

/// PPS status of a position packet (drivers/FORMATS.md §1.8).
enum class PpsStatus : std::uint8_t { kAbsent = 0, kSynchronizing = 1, kLocked = 2, kError = 3 };

struct PositionPacket {
  std::uint32_t us_past_hour = 0;
  PpsStatus pps = PpsStatus::kAbsent;
  std::string nmea;          ///< sentence without CR/LF ("" if none)
  bool checksum_ok = false;  ///< NMEA XOR checksum present and matching
  bool is_gprmc = false;
};

enum class PositionStatus : std::uint8_t { kOk, kWrongSize, kBadPps };

/// Parses a 512-byte position packet into `out` (its string keeps its capacity).
PositionStatus parse_position_packet(Bytes payload, PositionPacket& out);

/// UTC time [ns since epoch] from a GPRMC sentence (fields 1 hhmmss.ss and 9 ddmmyy; yy >= 80 is
/// 19yy, else 20yy); the error names the bad field.
std::expected<StampNs, std::string> gprmc_time_ns(std::string_view sentence);

}  // namespace liod::drivers::velodyne
