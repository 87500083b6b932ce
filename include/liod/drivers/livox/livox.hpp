#pragma once
/// @file livox.hpp
/// Livox Mid-360 (SDK2 protocol) point-cloud and IMU UDP packets: decoding, sweep assembly by
/// time, and an encoder for the simulator. Facts from drivers/FORMATS.md
/// §3 (ports §3.1, header §3.2, points §3.3, IMU record §3.4, timing §3.5, tag §3.6) and
/// Livox-SDK2 @ 08f523c `include/livox_lidar_def.h` (LivoxLidarEthernetPacket, packed LE) and
/// `3rdparty/FastCRC` (the CRC parameters SDK2 uses).
///
/// Output frame: the Livox point-cloud frame (x forward, y left, z up) [m]. Stamps are int64 ns on
/// the sensor's clock as the packet reports it (PTP/gPTP/GPS time when time_type is 1 or 2, the
/// sensor's free-running clock when it is 0). Free functions are pure and thread-safe; the
/// assembler and encoder classes are single-threaded (one instance per stream and thread).

#include <array>
#include <cstdint>
#include <expected>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "liod/drivers/bytes.hpp"
#include "liod/drivers/push_status.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/scan.hpp"
#include "liod/types/stamp.hpp"

namespace liod::drivers::livox {

/// Mid-360 UDP ports (drivers/FORMATS.md §3.1): the lidar sends from kLidar*Port to the host's
/// kHost*Port (the host-side ports are the ones a capture filter or a socket binds).
inline constexpr std::uint16_t kLidarPointPort = 56300;
inline constexpr std::uint16_t kHostPointPort = 56301;
inline constexpr std::uint16_t kLidarImuPort = 56400;
inline constexpr std::uint16_t kHostImuPort = 56401;

inline constexpr std::size_t kHeaderSize = 36;  ///< LivoxLidarEthernetPacket without data
inline constexpr std::size_t kImuRecordSize = 24;
/// Points per packet the encoder writes by default (the Mid-360's cartesian packets).
inline constexpr std::uint16_t kMid360PointsPerPacket = 96;
/// Mid-360 point rate: 200 000 points/s, one point every 5000 ns.
inline constexpr std::int64_t kMid360PointPeriodNs = 5000;
inline constexpr int kMid360Lines = 4;
/// Standard gravity used to convert the IMU's accelerations from g to m/s^2.
inline constexpr double kStandardGravityMps2 = 9.80665;

/// Header byte offsets (drivers/FORMATS.md §3.2).
namespace offset {
inline constexpr std::size_t kVersion = 0;
inline constexpr std::size_t kLength = 1;
inline constexpr std::size_t kTimeInterval = 3;
inline constexpr std::size_t kDotNum = 5;
inline constexpr std::size_t kUdpCnt = 7;
inline constexpr std::size_t kFrameCnt = 9;
inline constexpr std::size_t kDataType = 10;
inline constexpr std::size_t kTimeType = 11;
inline constexpr std::size_t kReserved = 12;
inline constexpr std::size_t kCrc32 = 24;
inline constexpr std::size_t kTimestamp = 28;
inline constexpr std::size_t kData = 36;
}  // namespace offset

/// data_type byte.
enum class DataType : std::uint8_t {
  kImu = 0x00,
  kCartesianHigh = 0x01,  ///< x, y, z i32 [mm], reflectivity u8, tag u8 (14 bytes)
  kCartesianLow = 0x02,   ///< x, y, z i16 [cm], reflectivity u8, tag u8 (8 bytes)
  kSpherical = 0x03,  ///< depth u32 [mm], theta u16 zenith, phi u16 azimuth [0.01 deg], refl, tag
  kDualEcho = 0x11,   ///< two CartesianHigh returns per record (28 bytes)
};

/// time_type byte (drivers/FORMATS.md §3.2, livox_ros_driver2 comm.h).
enum class TimeType : std::uint8_t { kNoSync = 0, kPtp = 1, kGps = 2 };

/// Bytes of one record of a data type; 0 for an unknown type.
std::size_t record_size(std::uint8_t data_type);

/// CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, not reflected, xorout 0; check value of
/// "123456789" = 0x29B1): SDK2's `FastCRC16::ccitt`, the crc16 of the 24-byte control-command
/// header (drivers/FORMATS.md §3.7). Bitwise (only for the rare command packets and tests).
std::uint16_t crc16_ccitt_false(Bytes data);

/// CRC-32/ISO-HDLC (the zlib/Ethernet CRC: poly 0x04C11DB7 reflected, init and xorout
/// 0xFFFFFFFF; check value of "123456789" = 0xCBF43926): SDK2's `FastCRC32::crc32`. Table-driven.
std::uint32_t crc32_iso_hdlc(Bytes data);

/// The header of a point or IMU packet, as sent (no conversion but the ns timestamp).
struct PacketHeader {
  std::uint8_t version = 0;
  std::uint16_t length = 0;               ///< whole packet incl. the 36-byte header [bytes]
  std::uint16_t time_interval_0p1us = 0;  ///< span of the packet's points [0.1 us]
  std::uint16_t dot_num = 0;              ///< records in the packet (IMU: 1)
  std::uint16_t udp_cnt = 0;
  std::uint8_t frame_cnt = 0;
  std::uint8_t data_type = 0;  ///< see DataType
  std::uint8_t time_type = 0;  ///< see TimeType
  std::uint32_t crc32 = 0;
  SensorNs timestamp_ns = 0;  ///< time of the first point [ns, the sensor's clock]
};

enum class PacketStatus : std::uint8_t {
  kOk,
  kTooShort,         ///< fewer than 36 bytes, or fewer than `length`
  kBadLength,        ///< length below the header size or not 36 + dot_num * record size
  kUnknownDataType,  ///< data_type not one of DataType
  kWrongDataType,    ///< an IMU packet where points were expected, or the reverse
  kBadCrc,           ///< crc32 does not match (only when the CRC is enforced)
  kBadTimestamp,     ///< timestamp above INT64_MAX
  kBadTimeInterval,  ///< time_interval 0 with more than one point
  kNonFinite,        ///< an IMU value is NaN or infinite
};
std::string_view to_string(PacketStatus status);

/// What the decoder does with the crc32 field. Its coverage is not confirmed by a primary source
/// (drivers/FORMATS.md §3.8): liod assumes the CRC-32 above over the timestamp and the data
/// (bytes 28 .. length-1), which is what the encoder writes.
enum class CrcPolicy : std::uint8_t {
  kIgnore,   ///< not computed
  kCount,    ///< computed; a mismatch is counted (DecodeCounts::crc_mismatch), the packet kept
  kEnforce,  ///< computed; a mismatch rejects the packet (kBadCrc)
};

/// Parses and checks the header: size, length field against the payload, data type, and
/// length == 36 + dot_num * record_size. Extra bytes after `length` are ignored.
PacketStatus parse_header(Bytes payload, PacketHeader& out);

/// The CRC-32 liod expects in the crc32 field: over bytes [28, length) of the packet.
std::uint32_t packet_crc32(Bytes packet);

/// One decoded return.
struct Point {
  float x = 0.0F;  ///< [m] point-cloud frame
  float y = 0.0F;
  float z = 0.0F;
  std::uint8_t reflectivity = 0;
  std::uint8_t tag = 0;     ///< drivers/FORMATS.md §3.6
  std::uint8_t line = 0;    ///< record index mod 4 (livox_ros_driver2's line; not elevation order)
  std::uint8_t echo = 0;    ///< 0, or 1 for the second return of a dual-echo record
  std::uint16_t index = 0;  ///< record index in the packet
  SensorNs stamp_ns = 0;    ///< absolute time [ns, the sensor's clock]
};

struct DecoderConfig {
  CrcPolicy crc = CrcPolicy::kCount;
  /// Keep only points whose return-number bits (tag & 0x30) are 0x00 or 0x10, as FAST-LIO does
  /// (drivers/FORMATS.md §3.6). Off by default.
  bool fast_lio_tag_filter = false;
  /// Plausibility bound on the point spacing time_interval * 100 / dot_num [ns]; a packet above
  /// it is rejected with kBadTimeInterval. time_interval lies outside the bytes the CRC is assumed
  /// to cover, so this is the only guard against a corrupted one. 0 = no bound (the default: the
  /// Mid-360 spaces points 5 us apart, but no real capture confirms the field's typical values).
  std::int64_t max_point_period_ns = 0;
};

/// Per-packet counts of what decode_points dropped.
struct DecodeCounts {
  std::uint32_t zero_points = 0;   ///< (0, 0, 0) / depth 0: no return
  std::uint32_t tag_rejected = 0;  ///< dropped by the tag filter
  bool crc_mismatch = false;       ///< crc32 differs (policy kCount or kEnforce)
};

/// Time of record i [ns]: timestamp + i * time_interval * 100 / dot_num, the product computed
/// exactly in integers and rounded to the nearest ns (drivers/FORMATS.md §3.5; livox_ros_driver2
/// divides first, which differs only when time_interval * 100 is not a multiple of dot_num).
StampNs record_time_ns(const PacketHeader& header, std::uint32_t i);

/// Decodes a point packet (data types 1, 2, 3, 0x11), appending its returns to `out` in record
/// order; zero points are dropped and counted. On any status other than kOk nothing is
/// appended. No allocation when `out` has the capacity (dot_num, or 2 * dot_num for dual echo).
PacketStatus decode_points(Bytes payload, const DecoderConfig& config, std::vector<Point>& out,
                           PacketHeader* header = nullptr, DecodeCounts* counts = nullptr);

/// Decodes an IMU packet (data_type 0): gyro [rad/s] unchanged, accel [g] times
/// kStandardGravityMps2 -> [m/s^2], stamp = the packet timestamp. `out` is untouched on error.
/// saturated stays false (the packet carries no range information). `crc_mismatch` (optional)
/// reports a crc32 mismatch under CrcPolicy::kCount (kEnforce rejects the packet instead).
PacketStatus decode_imu(Bytes payload, const DecoderConfig& config, ImuSample& out,
                        PacketHeader* header = nullptr, bool* crc_mismatch = nullptr);

/// Counters of a stream of point packets.
struct StreamStats {
  std::uint64_t packets = 0;     ///< accepted packets
  std::uint64_t malformed = 0;   ///< rejected by decode_points (any status but kBadCrc)
  std::uint64_t bad_crc = 0;     ///< crc32 mismatches (rejected with kEnforce, kept with kCount)
  std::uint64_t duplicates = 0;  ///< same timestamp and udp_cnt as the previous packet (dropped)
  std::uint64_t reordered = 0;   ///< timestamp earlier than the previous packet (dropped)
  std::uint64_t lost = 0;        ///< packets missing from udp_cnt gaps
  std::uint64_t counter_resets = 0;  ///< udp_cnt back to 0 with a continuous timestamp
  std::uint64_t time_jumps = 0;  ///< timestamp jumps (or time_type changes) that restart the stream
  std::uint64_t points = 0;      ///< points put into sweeps
  std::uint64_t zero_points = 0;   ///< no-return records dropped
  std::uint64_t tag_rejected = 0;  ///< dropped by the tag filter
  /// Points of a packet that overlaps the previous one and reaches back into an already emitted
  /// window (dropped: they would get a negative offset).
  std::uint64_t out_of_window = 0;
  std::uint64_t sweeps = 0;  ///< emitted sweeps (complete and partial)
  std::uint64_t partial_sweeps = 0;
  std::uint64_t sweeps_overwritten = 0;  ///< completed sweeps replaced before take_sweep
};

struct ScanAssemblerConfig {
  DecoderConfig decoder;
  /// Sweep length [ns]; sweeps are the windows [phase + k * period, phase + (k + 1) * period) of
  /// the sensor clock. Mid-360 default 10 Hz. Outside (0, 4 s] (offset_ns is a uint32) the
  /// default is used.
  std::int64_t frame_period_ns = 100'000'000;
  std::int64_t frame_phase_ns = 0;  ///< window origin on the sensor clock [ns]
  /// A forward timestamp gap above this, or a backward one above it, restarts the stream (time
  /// jump) instead of counting lost or reordered packets [ns]. <= 0: one frame period.
  std::int64_t max_gap_ns = 1'000'000'000;
};

/// Facts of an emitted sweep.
struct SweepInfo {
  std::int64_t window = 0;      ///< k of the window [phase + k * period, ...)
  StampNs window_start_ns = 0;  ///< = LidarScan::start_ns
  StampNs window_end_ns = 0;    ///< exclusive
  StampNs first_record_ns = 0;  ///< first record (returned or not) in the window
  StampNs last_record_ns = 0;   ///< last record in the window (= LidarScan::end_ns)
  std::uint32_t packets = 0;    ///< packets that contributed records
  /// Packets missing before a packet of this sweep (a gap at a window boundary counts in both).
  std::uint32_t lost_packets = 0;
  std::uint32_t zero_points = 0;  ///< no-return records of the packets starting in this window
  std::uint8_t time_type = 0;
  /// The window is not fully covered: records missing at its start or end (more than one point
  /// period: the stream started late, or was cut by a time jump or flush), or packets lost.
  bool partial = false;
};

/// Cuts point packets into sweeps by time. Each record (returned or not) belongs to the window
/// containing its time; a sweep is emitted when a record of a later window arrives (or at a time
/// jump, or by flush). LidarScan::start_ns is the window start, point offset_ns are measured from
/// it, end_ns is the last record's time, ring is the record's line (index mod 4). Packets are
/// checked against the previous accepted one: an equal timestamp = duplicate (dropped), an earlier
/// one = reordered (dropped; its udp_cnt gap was already counted lost), a udp_cnt gap counts lost
/// packets (a reset to 0 with a continuous timestamp, as a per-frame counter would do, does not),
/// a gap or step beyond max_gap_ns or a time_type change is a time jump (the sweep in progress is
/// emitted; partial unless it already covered its window). Allocates only while the sweep
/// buffers grow.
class ScanAssembler {
 public:
  using Status = PushStatus<PacketStatus>;

  explicit ScanAssembler(ScanAssemblerConfig config = {});

  /// Feeds one point-packet payload. `reference_ns` (host receive time) is kept for the caller's
  /// latency checks only; stamps come from the sensor. Returns the packet's verdict: malformed
  /// with the decoder's status (kBadCrc under CrcPolicy::kEnforce, counted in bad_crc, not in
  /// malformed), duplicate, reordered or accepted; true as bool when a completed sweep is
  /// waiting (has_sweep(), after a rejected packet too); take it with take_sweep(). One packet
  /// can complete two sweeps (a time jump right before a window boundary): loop
  /// `while (has_sweep()) take_sweep(...)` to get both at once (a caller taking one per true
  /// return gets the second at the next packet). Up to three completed sweeps are kept; a fourth
  /// replaces the oldest (sweeps_overwritten).
  Status push(Bytes payload, StampNs reference_ns);
  /// True while a completed sweep waits for take_sweep().
  bool has_sweep() const { return ready_count_ > 0; }
  /// Moves the oldest completed sweep into `scan` (vector storage swapped, not reallocated);
  /// leaves `scan` empty (and `info` untouched) when there is none.
  void take_sweep(LidarScan& scan, SweepInfo* info = nullptr);
  /// Emits the sweep in progress (end of stream) and moves the oldest completed sweep into
  /// `scan` (the in-progress one when none was waiting; loop with has_sweep() for the rest);
  /// false when there was nothing.
  bool flush(LidarScan& scan, SweepInfo* info = nullptr);

  const StreamStats& stats() const { return stats_; }
  /// The decoder's status of the last pushed packet (kBadCrc also when only counted).
  PacketStatus last_status() const { return last_status_; }
  const ScanAssemblerConfig& config() const { return config_; }
  /// reference_ns of the last accepted packet.
  StampNs last_reference_ns() const { return last_reference_ns_; }

 private:
  std::int64_t window_of(StampNs t) const;
  void start_window(std::int64_t window);
  void emit_current();

  ScanAssemblerConfig config_;
  std::vector<Point> packet_points_;
  LidarScan current_;
  SweepInfo current_info_;
  bool has_current_ = false;
  std::int64_t current_point_period_ns_ = 0;
  static constexpr std::size_t kReadySlots = 3;  ///< two from one push, one from flush
  std::array<LidarScan, kReadySlots> ready_;     ///< completed sweeps, oldest first
  std::array<SweepInfo, kReadySlots> ready_info_;
  std::size_t ready_count_ = 0;
  bool has_last_ = false;
  PacketHeader last_;
  StampNs last_end_ns_ = 0;  ///< timestamp + time span of the previous packet
  StampNs last_reference_ns_ = 0;
  PacketStatus last_status_ = PacketStatus::kOk;
  StreamStats stats_;
};

/// Writes one IMU packet (data_type 0, dot_num 1, time_interval 0) into `out` (at least 60
/// bytes): gyro [rad/s] as is, accel [m/s^2] / kStandardGravityMps2 [g], timestamp =
/// sample.stamp_ns, crc32 = packet_crc32. Returns the packet size, 0 when `out` is too small or
/// the stamp is negative.
std::size_t encode_imu_packet(const ImuSample& sample, std::uint16_t udp_cnt, TimeType time_type,
                              std::span<std::uint8_t> out);

struct PointEncoderConfig {
  DataType data_type = DataType::kCartesianHigh;  ///< kCartesianHigh or kCartesianLow
  TimeType time_type = TimeType::kPtp;
  std::uint8_t version = 0;
  std::uint16_t points_per_packet = kMid360PointsPerPacket;
  std::int64_t point_period_ns = kMid360PointPeriodNs;
  /// Time of a record slot (the grid is origin + n * point_period). Unset: the first point's time.
  bool has_grid_origin = false;
  StampNs grid_origin_ns = 0;
  /// frame_cnt = floor((t - frame_phase) / frame_period) mod 256 of a packet's first record.
  std::int64_t frame_period_ns = 100'000'000;
  std::int64_t frame_phase_ns = 0;
  /// A gap between points longer than this restarts the grid at the next point instead of
  /// sending packets of zero points across it [ns].
  std::int64_t max_fill_ns = 1'000'000'000;
};

struct EncoderStats {
  std::uint64_t packets = 0;
  std::uint64_t points = 0;        ///< points written
  std::uint64_t zero_records = 0;  ///< empty slots written as (0, 0, 0)
  std::uint64_t retimed = 0;       ///< points moved to another slot (collision, off grid)
  std::int64_t max_retime_ns = 0;  ///< largest |slot time - point time|
  std::uint64_t clamped = 0;       ///< coordinates clamped to the format's range
  std::uint64_t grid_restarts = 0;
};

/// Packs points with absolute times into point packets on a fixed time grid, as the sensor sends
/// them: every slot of the grid is a record, slots without a point are zero points, consecutive
/// packets carry consecutive udp_cnt (wrapping at 65536). A point goes to the slot nearest its
/// time, or the next free one; points must come in non-decreasing time (an earlier one takes the
/// next free slot and counts as retimed) and stamps must be >= 0 (the field is a u64). Coordinates
/// are rounded to the format's unit (mm or cm), reflectivity = round(clamp(intensity, 0, 255)),
/// tag as given. Allocation-free after create(); the sink sees each packet's bytes only during
/// the call.
class PointEncoder {
 public:
  /// Receives each finished packet and the time of its first record.
  using Sink = std::function<void(Bytes packet, StampNs first_record_ns)>;

  /// Checks the config: a point data type, time_interval = points * period / 100 integral and
  /// within u16, the packet within u16 length. The error names the bad field.
  static std::expected<PointEncoder, std::string> create(PointEncoderConfig config, Sink sink);

  void push(const LidarPoint& point, StampNs stamp_ns, std::uint8_t tag = 0);
  /// Pushes every point of the scan at start_ns + offset_ns.
  void push_scan(const LidarScan& scan);
  /// Writes the packet in progress, its empty slots as zero points.
  void flush();

  const EncoderStats& stats() const { return stats_; }
  std::uint16_t next_udp_cnt() const { return udp_cnt_; }

 private:
  PointEncoder(PointEncoderConfig config, Sink sink);
  void begin_packet(std::int64_t packet_index);
  void finish_packet();

  PointEncoderConfig config_;
  Sink sink_;
  std::size_t record_size_ = 0;
  std::uint16_t time_interval_0p1us_ = 0;
  std::vector<std::uint8_t> buffer_;
  bool has_any_ = false;  ///< a grid is running (a point was pushed since the last restart)
  StampNs origin_ns_ = 0;
  StampNs last_point_ns_ = 0;
  std::int64_t next_slot_ = 0;     ///< first free slot n of the grid
  std::int64_t next_packet_ = 0;   ///< first packet k not yet begun
  bool has_packet_ = false;        ///< packet packet_index_ is being filled
  std::int64_t packet_index_ = 0;  ///< packet k of the grid: slots [k * points, (k + 1) * points)
  std::uint32_t points_in_packet_ = 0;
  std::uint16_t udp_cnt_ = 0;
  EncoderStats stats_;
};

}  // namespace liod::drivers::livox
