#pragma once
/// @file hesai.hpp
/// Hesai PandarXT32 / PandarXT16 / Pandar64 / Pandar40P / PandarQT64 decoding: angle and firetime
/// correction files (vendor CSV) with built-in defaults where the vendor sheet is generic, data
/// packets -> points, sweep assembly, and a PandarXT32 packet encoder (for the simulator).
///
/// Facts: drivers/FORMATS.md §4 (XT32 §4.1, Pandar64 §4.2, geometry §4.3);
/// the layouts of XT16 / Pandar40P / QT64 and the firing-time formulas were read from the real
/// captures and the vendor correction files (HesaiLidar_SDK_2.0 `correction/`), cross-checked with
/// tier4/nebula @ 606ac41 and the SDK's protocol headers (facts only).
///
/// Output frame: nebula's Hesai sensor frame, x = r cos(el) sin(az), y = r cos(el) cos(az),
/// z = r sin(el) [m], az the clockwise azimuth from the +y axis (drivers/FORMATS.md §4.3). Ring 0
/// is the lowest beam. Classes are single-threaded (one instance per thread); free functions are
/// pure and thread-safe.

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

namespace liod::drivers::hesai {

enum class Model : std::uint8_t { kPandarXT32, kPandarXT16, kPandar64, kPandar40P, kPandarQT64 };

/// Parses the vendor's model string ("PandarXT32", "PandarXT16", "Pandar64", "Pandar40P",
/// "PandarQT64"); the error names the string and the accepted ones.
std::expected<Model, std::string> parse_model(std::string_view name);
/// The vendor's model string.
std::string_view to_string(Model model);

inline constexpr int kMaxChannels = 64;
inline constexpr int kMaxBlocks = 10;

/// Wire layout of one model's data packet (byte offsets from the start of the UDP payload).
struct PacketLayout {
  int channels = 0;             ///< lasers per block
  int blocks = 0;               ///< blocks per packet
  std::size_t header_size = 0;  ///< 12 (XT, QT), 8 (Pandar64), 0 (Pandar40P)
  std::size_t block_size = 0;   ///< bytes per block incl. azimuth (and 0xFFEE flag on 40P)
  std::size_t unit_size = 0;    ///< bytes per channel: 4 (XT, QT) or 3 (64, 40P)
  std::size_t tail_size = 0;    ///< bytes after the body, without the optional UDP sequence
  std::size_t size_without_sequence = 0;
  std::size_t size_with_sequence = 0;
  double min_range_m = 0.0;  ///< sensor range limits (nebula's per-model limits)
  double max_range_m = 0.0;
  double column_period_ns = 0.0;  ///< time between firings of consecutive columns at 600 rpm
};
/// The layout of a model.
const PacketLayout& layout(Model model);

/// Return mode byte of the packet tail.
enum class ReturnMode : std::uint8_t {
  kFirst = 0x33,
  kSecond = 0x34,
  kStrongest = 0x37,
  kLast = 0x38,
  kLastStrongest = 0x39,
  kFirstSecond = 0x3A,
  kFirstLast = 0x3B,
  kFirstStrongest = 0x3C,
  kStrongestSecondStrongest = 0x3E,
};
/// Returns per firing of a mode byte: 1, 2, or 0 for an unknown (or unsupported triple) mode.
int returns_of(std::uint8_t mode_byte);

/// Per-channel angle corrections (vendor "Angle Correction File" CSV), index = channel - 1.
struct AngleCorrection {
  std::vector<double> elevation_deg;       ///< elevation, positive up
  std::vector<double> azimuth_offset_deg;  ///< added to the block azimuth
};

/// Per-channel firing times (vendor "Firetime Correction File" CSV) [us], index = channel - 1.
/// Point time = packet time + block offset (model formula) + firetime (see point_offset_ns()).
struct FiretimeCorrection {
  std::vector<double> firetime_us;
};

/// Parses an angle CSV: an optional header line (UTF-8 BOM and CRLF accepted), then rows
/// `channel,elevation_deg,azimuth_deg` with channels 1, 2, ... in order. Errors name
/// `source:line` and the field.
std::expected<AngleCorrection, std::string> parse_angle_csv(std::string_view text,
                                                            std::string_view source);
/// Parses a firetime CSV: an optional header line, then rows `channel,firetime_us` in any order;
/// every channel 1..N must appear exactly once. Errors name `source:line` and the field.
std::expected<FiretimeCorrection, std::string> parse_firetime_csv(std::string_view text,
                                                                  std::string_view source);
/// Reads and parses a file (the error names the path).
std::expected<AngleCorrection, std::string> load_angle_csv(const std::string& path);
std::expected<FiretimeCorrection, std::string> load_firetime_csv(const std::string& path);

/// Built-in nominal angles where the vendor sheet is generic: PandarXT32 (15 .. -16 deg in 1 deg
/// steps, azimuth 0) and PandarXT16 (15 .. -15 deg in 2 deg steps). Pandar64 / Pandar40P /
/// PandarQT64 are calibrated per unit: the error says to load the unit's file.
std::expected<AngleCorrection, std::string> default_angle_correction(Model model);
/// Built-in firing times of every model (the vendor's firetime sheets for these models).
FiretimeCorrection default_firetime_correction(Model model);

/// A validated calibration: channel counts match the model; rings assigned by elevation.
struct Calibration {
  Model model = Model::kPandarXT32;
  AngleCorrection angles;
  FiretimeCorrection firetimes;
  std::vector<std::uint16_t> rings;  ///< ring of each channel, 0 = lowest elevation
};
/// Checks the channel counts (errors name the model and counts) and assigns rings.
std::expected<Calibration, std::string> make_calibration(Model model, AngleCorrection angles,
                                                         FiretimeCorrection firetimes);
/// make_calibration with the built-in tables (fails for models without default angles).
std::expected<Calibration, std::string> default_calibration(Model model);

/// Firing time of (block, channel) minus the packet timestamp [ns]: block offset of the model
/// (XT: -50 us per later column; Pandar64 / 40P: -42.58 / -28.58 us - 55.56 us per later column;
/// QT64: 35.71 us + 166.67 us per earlier column) plus the channel's firetime.
std::int32_t point_offset_ns(const Calibration& calibration, int returns, int block, int channel);

struct DecoderConfig {
  Model model = Model::kPandarXT32;
  double min_range_m = 0.0;    ///< also bounded by the model's own limits (layout())
  double max_range_m = 1.0e9;  ///< also bounded by the model's own limits
  /// In a dual-return firing the first return is dropped when it is identical to, or closer than
  /// this to, the second (nebula's dual_return_distance_threshold).
  double dual_return_distance_threshold_m = 0.1;
};

/// What a point is in the firing's return group.
enum class ReturnKind : std::uint8_t { kFirst, kSecond, kLast, kStrongest, kSecondStrongest };

struct DecodedPoint {
  float x = 0.0F;  ///< [m] sensor frame (see file comment)
  float y = 0.0F;
  float z = 0.0F;
  float range_m = 0.0F;
  float azimuth_deg = 0.0F;  ///< spatial azimuth (block azimuth + channel offset), [0, 360)
  std::uint8_t intensity = 0;
  std::uint8_t channel = 0;  ///< 0-based channel (data slot)
  std::uint16_t ring = 0;    ///< 0 = lowest beam
  std::uint8_t block = 0;
  ReturnKind kind = ReturnKind::kStrongest;
  std::uint16_t block_azimuth_cdeg = 0;  ///< raw azimuth of the firing [0.01 deg]
  std::int32_t packet_offset_ns = 0;     ///< firing time minus packet timestamp [ns]
  StampNs stamp_ns = 0;                  ///< absolute firing time [ns since epoch, UTC]
};

enum class PacketStatus : std::uint8_t {
  kOk,
  kWrongSize,
  kBadStartOfPacket,  ///< not 0xEE 0xFF
  kBadHeader,         ///< protocol version, laser or block count, distance unit
  kBadBlockFlag,      ///< Pandar40P block start 0xFFEE missing
  kBadAzimuth,        ///< block azimuth >= 360 deg
  kUnknownReturnMode,
  kBadTimestamp,  ///< date/time fields out of range, microseconds >= 1e6
  kCalibrationMismatch,
};
std::string_view to_string(PacketStatus status);

/// The model a data packet's layout names, and the evidence (size, start of packet, protocol
/// version, channel and block counts of the header; Pandar40P: size and block flags).
struct Identification {
  Model model = Model::kPandarXT32;
  std::string evidence;
};
/// The model whose layout `payload` fits (lidar.model: auto); the error names the size.
std::expected<Identification, std::string> identify_model(Bytes payload);

/// Header/tail facts of a data packet.
struct PacketInfo {
  StampNs stamp_ns = 0;  ///< packet timestamp (UTC date + time + us) [ns since epoch]
  std::uint8_t return_mode = 0;
  int returns = 1;
  std::uint16_t motor_rpm = 0;
  bool has_sequence = false;
  std::uint32_t sequence = 0;
  int blocks = 0;
  std::array<std::uint16_t, kMaxBlocks> block_azimuth_cdeg{};
};

/// UTC [ns since epoch] of a Hesai date/time field (year byte: < 100 -> 2000 + y, else
/// 1900 + y; a zero year byte means bytes 1..5 hold big-endian seconds since epoch) plus
/// microseconds; false when a field is out of range.
bool packet_time_ns(const std::uint8_t* date6, std::uint32_t microseconds, StampNs& out);

/// Decodes data packets. Holds precomputed trigonometry; no allocation per packet when the output
/// vector keeps its capacity.
class Decoder {
 public:
  Decoder(DecoderConfig config, Calibration calibration);

  /// Decodes one payload, appending its valid points (distance 0, out of range and dual-return
  /// duplicates dropped) in firing order (block group, channel, return). On any status other than
  /// kOk nothing is appended. `info`, when given, is filled for kOk.
  PacketStatus decode(Bytes payload, std::vector<DecodedPoint>& out,
                      PacketInfo* info = nullptr) const;

  const DecoderConfig& config() const { return config_; }
  const Calibration& calibration() const { return calibration_; }

 private:
  DecoderConfig config_;
  Calibration calibration_;
  bool calibration_ok_ = false;
  float min_range_m_ = 0.0F, max_range_m_ = 0.0F;
  std::array<float, kMaxChannels> cos_el_{}, sin_el_{}, cos_off_{}, sin_off_{};
  std::array<double, kMaxChannels> offset_deg_{};
  /// point_offset_ns() by [returns - 1][block][channel]
  std::array<std::array<std::array<std::int32_t, kMaxChannels>, kMaxBlocks>, 2> offset_ns_{};
  std::vector<float> cos_az_, sin_az_;  ///< per 0.01 deg of block azimuth
};

/// Counters of a stream of data packets.
struct StreamStats {
  std::uint64_t packets = 0;         ///< accepted packets
  std::uint64_t malformed = 0;       ///< rejected by the decoder
  std::uint64_t duplicates = 0;      ///< same UDP sequence (or timestamp) as the previous packet
  std::uint64_t reordered = 0;       ///< older than the previous packet (dropped)
  std::uint64_t lost = 0;            ///< missing packets from sequence (or timestamp) gaps
  std::uint64_t sweeps = 0;          ///< emitted sweeps (complete and partial)
  std::uint64_t partial_sweeps = 0;  ///< emitted sweeps not covering a full turn or with losses
};

struct ScanAssemblerConfig {
  /// A channel's points start a new sweep once its spatial azimuth has wrapped past this angle
  /// (points exactly at the angle end the old sweep); a sweep is emitted when every channel has
  /// wrapped.
  double cut_azimuth_deg = 0.0;
  /// Nominal packet period [ns] for loss detection without UDP sequence; 0 = model default.
  std::int64_t packet_period_ns = 0;
};

/// Cuts decoded packets into sweeps per channel at the cut angle, so each channel contributes
/// exactly one turn (with cut 0 this reproduces nebula's reference clouds of all five models point
/// by point); each point's offset_ns is measured from the earliest point of its sweep. A stream
/// starting at the cut puts the channels already past it into the next sweep.
/// Packets with a UDP sequence are checked for duplicates (same number), reordering (older
/// number, dropped) and losses (gaps); without a sequence the packet timestamp is used. A gap of
/// more than 1 s between packet timestamps ends the sweep in progress. The first sweep of a
/// stream, a flushed one, one ended by a gap, and any sweep with lost packets count as partial.
class ScanAssembler {
 public:
  using Status = PushStatus<PacketStatus>;

  ScanAssembler(Decoder decoder, ScanAssemblerConfig config = {});

  /// Feeds one payload. `reference_ns` is unused for time (Hesai packets carry absolute UTC) and
  /// kept for the common driver interface. Returns the packet's verdict (malformed with the
  /// decoder's status, duplicate, reordered or accepted), true as bool when a sweep was
  /// completed.
  Status push(Bytes payload, StampNs reference_ns);
  /// Moves the completed sweep into `scan` (vector storage is swapped, not reallocated).
  void take_sweep(LidarScan& scan);
  /// Emits the sweep in progress as partial (end of stream); false when it is empty. Points of
  /// channels already past the cut stay for a second flush().
  bool flush(LidarScan& scan);
  /// Whether the sweep last completed (or flushed) is partial.
  bool sweep_partial() const { return ready_partial_; }

  const StreamStats& stats() const { return stats_; }
  /// The decoder's status of the last pushed packet.
  PacketStatus last_status() const { return last_status_; }

 private:
  void emit_current();

  Decoder decoder_;
  ScanAssemblerConfig config_;
  double cut_cdeg_ = 0.0;
  std::vector<DecodedPoint> packet_points_;
  std::vector<DecodedPoint> current_, next_;
  std::array<double, kMaxChannels> last_phase_cdeg_{};
  std::array<bool, kMaxChannels> wrapped_{};
  bool have_phase_ = false;
  bool current_partial_ = true;
  bool next_partial_ = false;
  LidarScan ready_;
  bool ready_partial_ = false;
  bool has_last_ = false;
  bool last_had_sequence_ = false;
  std::uint32_t last_sequence_ = 0;
  StampNs last_packet_ns_ = 0;
  PacketStatus last_status_ = PacketStatus::kOk;
  StreamStats stats_;
};

/// One block of a PandarXT32 packet to encode.
struct Xt32EncodeBlock {
  std::uint16_t azimuth_cdeg = 0;            ///< raw block azimuth [0.01 deg], < 36000
  std::array<float, 32> range_m{};           ///< per channel; <= 0 or non-finite = no return
  std::array<std::uint8_t, 32> intensity{};  ///< reflectivity
};

/// A PandarXT32 data packet to encode (protocol 6.1, with UDP sequence).
struct Xt32EncodePacket {
  std::array<Xt32EncodeBlock, 8> blocks{};
  ReturnMode return_mode = ReturnMode::kStrongest;
  StampNs stamp_ns = 0;  ///< UTC packet timestamp [ns since epoch], 2000..2099, rounded to us
  std::uint32_t sequence = 0;
  std::uint16_t motor_rpm = 600;
  std::uint8_t distance_unit_mm = 4;
};

inline constexpr std::size_t kXt32PacketSize = 1080;

/// Writes a 1080-byte PandarXT32 payload into `out` (ranges rounded to the distance unit and
/// clamped to the 16-bit field). False (out untouched) when `out` is too small, an azimuth is
/// >= 36000, the distance unit is 0, or the stamp is outside 2000..2099.
bool encode_xt32_packet(const Xt32EncodePacket& packet, std::span<std::uint8_t> out);

}  // namespace liod::drivers::hesai
