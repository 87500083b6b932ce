#pragma once
/// @file lidar_stream.hpp
/// One interface for every supported LiDAR: UDP datagrams in (live from io::UdpReceiver or
/// recorded from io::PcapReader), finished sweeps (liod::LidarScan) and IMU samples
/// (liod::ImuSample) out, both stamped on the sensor's own clock (the time stamps inside the
/// packets, never the capture time, except where the packet only carries part of the time: the
/// Velodyne hour comes from the capture / receive time). Points are in the sensor frame [m]; IMU
/// samples in the IMU frame (m/s^2, rad/s).
///
/// make_lidar_stream() picks the vendor decoder from the model name as the vendor writes it
/// ("OS1-64", "OS-0-128", "VLP-16", "HDL-32E", ...) and loads its metadata / calibration.
///
/// Thread-safety: a LidarStream is a single-threaded object (one per sensor and thread);
/// known_models() and make_lidar_stream() are thread-safe.

#include <array>
#include <cstdint>
#include <expected>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "liod/drivers/io/udp_datagram.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/scan.hpp"

namespace liod::drivers::sensor {

enum class Vendor : std::uint8_t { kOuster, kVelodyne, kHesai, kLivox };
[[nodiscard]] std::string_view to_string(Vendor vendor);

/// A model make_lidar_stream() accepts.
struct KnownModel {
  std::string_view name;  ///< as the vendor writes it, e.g. "OS1-64", "VLP-16"
  Vendor vendor;
  int beams;  ///< vertical channels
  /// What the model needs: "metadata" (Ouster JSON), "calibration" (Velodyne YAML, Hesai angle
  /// CSV; optional where a built-in default exists) or "none" (Livox).
  std::string_view needs;
};

/// Every model of the decoders compiled into this build.
[[nodiscard]] std::span<const KnownModel> known_models();
/// The known model names joined by ", " (for error messages and --help).
[[nodiscard]] std::string known_model_list();
/// The known model called `name` (case, '-', '_' and spaces ignored: "os1_64" finds "OS1-64",
/// "OS-1-64" too), or nullptr.
[[nodiscard]] const KnownModel* find_model(std::string_view name);

/// What to decode. Ports left unset take the metadata's (Ouster) or the vendor's defaults:
/// Ouster 7502/7503, Velodyne 2368 (+ position packets 8308), Hesai 2368, Livox Mid-360
/// 56301 (points) / 56401 (IMU).
struct SensorSpec {
  std::string model;          ///< e.g. "OS1-64", "VLP-16"; matching ignores case and '-'/'_'
  std::string metadata_path;  ///< Ouster metadata JSON
  /// Velodyne ros-drivers YAML / Hesai angle correction CSV (empty: the built-in table, where
  /// the model has one).
  std::string calibration_path;
  std::string firetime_path;  ///< Hesai firetime correction CSV (empty: built-in firetimes)
  std::optional<std::uint16_t> lidar_port;
  std::optional<std::uint16_t> imu_port;
};

/// Destination ports a stream consumes.
struct StreamPorts {
  std::uint16_t lidar = 0;
  std::optional<std::uint16_t> imu;       ///< built-in IMU (Ouster, Livox)
  std::optional<std::uint16_t> position;  ///< Velodyne position (GPRMC/PPS) packets
  /// All of the above, e.g. for io::PcapFilter::destination_ports.
  [[nodiscard]] std::vector<std::uint16_t> all() const;
};

/// Facts about one emitted sweep.
struct SweepInfo {
  std::uint64_t index = 0;  ///< 0, 1, 2, ... in emission order
  /// False when the sweep is known to miss part of a revolution: lost packets/columns, the first
  /// sweep of a Velodyne stream (it starts wherever the recording started) and any sweep emitted
  /// by flush().
  bool complete = true;
  std::optional<std::uint32_t> frame_id;  ///< Ouster frame id
};

/// Receives a stream's output. Scans and samples are only valid during the call.
class Sink {
 public:
  virtual ~Sink() = default;
  virtual void on_scan(const LidarScan& scan, const SweepInfo& info) = 0;
  virtual void on_imu(const ImuSample& sample) = 0;
  /// A notice the user should see once, e.g. packets that name another model than the
  /// configured one (decoded as configured, counted). The default ignores it.
  virtual void on_notice(std::string_view message) { static_cast<void>(message); }
};

/// What push() did with a datagram.
enum class PushResult : std::uint8_t {
  kLidar,      ///< a lidar packet was accepted (a sweep may have been emitted)
  kImu,        ///< an IMU packet was decoded (samples emitted)
  kAuxiliary,  ///< another packet of the sensor (e.g. Velodyne position)
  kMalformed,  ///< on one of the stream's ports but rejected by the decoder (counted)
  kDropped,    ///< valid but not used: late, duplicate or reordered (counted)
  kOtherPort,  ///< not addressed to any of the stream's ports (counted, ignored)
  /// Held by a lidar.model auto stream until a datagram identifies the sensor; counted (in one
  /// of the above) when the identified model's stream takes it.
  kHeld,
};
[[nodiscard]] std::string_view to_string(PushResult r);

/// Why a datagram on one of the stream's ports was not used: one table for every vendor. Each
/// reason is either "malformed" (the decoder rejected the bytes) or "dropped" (valid, not used).
/// Not every vendor can give every reason (a Velodyne packet has no CRC, an Ouster one no
/// azimuth field); the per-vendor mapping is in each stream's source and in tools/FORMATS.md.
enum class DropReason : std::uint8_t {
  kWrongSize,            ///< payload length not the model's / the metadata's packet size
  kWrongProduct,         ///< product / sensor id of no model this decoder knows
  kWrongSensor,          ///< another unit than the metadata's (Ouster init_id, serial number)
  kBadHeader,            ///< a header field out of range (version, counts, units, PPS status)
  kBadBlockId,           ///< a block / packet start flag missing (Velodyne 0xFFEE, Hesai 0xEEFF)
  kBadCrc,               ///< checksum mismatch (Ouster CRC-64, Livox CRC-32 when enforced)
  kBadAzimuth,           ///< a block azimuth >= 360 deg
  kBadTimestamp,         ///< a time field out of range
  kUnknownReturnMode,    ///< return-mode byte of no known mode
  kWrongDataType,        ///< an unknown data type, or IMU data where points were expected
  kInconsistent,         ///< fields of one packet disagree (Ouster frame ids, Livox interval)
  kNoValidData,          ///< nothing usable in the packet (Ouster IMU without valid samples)
  kCalibrationMismatch,  ///< the calibration does not fit the packets
  kDuplicate,            ///< the same packet (sequence / timestamp) again
  kReordered,            ///< older than the previous packet
  kStale,                ///< belongs to a sweep already emitted
};
inline constexpr std::size_t kDropReasonCount = static_cast<std::size_t>(DropReason::kStale) + 1;
/// snake_case name, e.g. "wrong_product" (the key in summary.json "drops" and diagnostics).
[[nodiscard]] std::string_view to_string(DropReason reason);
/// PushResult::kMalformed or PushResult::kDropped.
[[nodiscard]] PushResult push_result_of(DropReason reason);

/// Drops counted per reason.
struct DropCounts {
  std::array<std::uint64_t, kDropReasonCount> count{};
  [[nodiscard]] std::uint64_t operator[](DropReason r) const {
    return count[static_cast<std::size_t>(r)];
  }
  [[nodiscard]] std::uint64_t total() const;
  /// The reason with the most drops (the first in enum order on a tie), or nullopt when none.
  [[nodiscard]] std::optional<DropReason> dominant() const;
};
/// The non-zero counts as "wrong_size 3, duplicate 1", or "none".
[[nodiscard]] std::string to_string(const DropCounts& drops);

/// A named counter of stats(); names are snake_case, vendor counters prefixed "ouster.",
/// "velodyne.", ...
struct Counter {
  std::string name;
  std::uint64_t value = 0;
};

/// Counters every stream keeps. Every datagram pushed lands in exactly one PushResult; hence
/// datagrams == lidar_packets + imu_packets + auxiliary_packets + malformed + dropped + other_port,
/// and every malformed or dropped datagram has one reason: drops.total() == malformed + dropped.
struct CommonCounters {
  std::uint64_t datagrams = 0;
  std::uint64_t lidar_packets = 0;      ///< accepted lidar packets
  std::uint64_t imu_packets = 0;        ///< decoded IMU packets
  std::uint64_t auxiliary_packets = 0;  ///< e.g. Velodyne position packets
  std::uint64_t malformed = 0;
  std::uint64_t dropped = 0;
  std::uint64_t other_port = 0;
  std::uint64_t sweeps = 0;
  std::uint64_t complete_sweeps = 0;
  std::uint64_t points = 0;  ///< points of all emitted sweeps
  std::uint64_t imu_samples = 0;
  DropCounts drops;  ///< malformed + dropped, by reason
};

/// Datagrams -> sweeps and IMU samples for one sensor.
class LidarStream {
 public:
  virtual ~LidarStream() = default;
  LidarStream() = default;
  LidarStream(const LidarStream&) = delete;
  LidarStream& operator=(const LidarStream&) = delete;

  [[nodiscard]] virtual const KnownModel& model() const = 0;
  [[nodiscard]] virtual const StreamPorts& ports() const = 0;
  /// Decodes one datagram, dispatching on its destination port; finished sweeps and IMU samples
  /// go to `sink` before push() returns. Never throws on bad input.
  virtual PushResult push(const io::UdpDatagram& datagram, Sink& sink) = 0;
  /// Emits the sweep in progress, if any (end of a recording, shutdown).
  virtual void flush(Sink& sink) = 0;
  [[nodiscard]] virtual const CommonCounters& counters() const = 0;
  /// The common counters followed by the vendor's own, as one flat list.
  [[nodiscard]] virtual std::vector<Counter> stats() const = 0;
  /// How lidar.model auto chose the model, e.g. "OS1-32: metadata prod_line 'OS-1-32-G', ...";
  /// "" for a configured model; "not detected: ..." when nothing identified the sensor.
  [[nodiscard]] virtual std::string detection() const { return detection_; }
  /// Records the evidence of an automatic choice (make_lidar_stream does).
  void set_detection(std::string evidence) { detection_ = std::move(evidence); }

 private:
  std::string detection_;
};

/// The model name that asks make_lidar_stream() to detect the sensor.
inline constexpr std::string_view kAutoModel = "auto";

/// A model chosen by lidar.model auto and the evidence that decided it.
struct Detection {
  const KnownModel* model = nullptr;
  std::string evidence;
};

/// The Ouster model an Ouster metadata JSON names: the product line from prod_line ("OS-1-32-G"
/// -> OS1) or, where prod_line is missing (reduced configs), from the beams' vertical field of
/// view (OS0 > 60 deg > OS1 > 30 deg > OS2), and the beams from pixels_per_column.
[[nodiscard]] std::expected<Detection, std::string> detect_ouster_model(
    const std::string& metadata_path);

/// The stream for `spec.model`, with its metadata/calibration loaded. Errors name the unknown
/// model (listing the known ones), the missing or bad file, or the mismatch between the model and
/// the metadata (e.g. beam count). With spec.model "auto" (kAutoModel): an Ouster of the model
/// the metadata names (detect_ouster_model) when spec.metadata_path is given; otherwise a stream
/// that holds the first datagrams (PushResult::kHeld, at most 256) until one identifies a
/// Velodyne (velodyne::identify_model over 8 data packets), Hesai (hesai::identify_model) or
/// Livox (SDK2 header), then decodes them all as that model. Until then ports() are the Velodyne /
/// Hesai defaults (lidar 2368 or spec.lidar_port, position 8308) and model() is named "auto";
/// the choice and its evidence go to Sink::on_notice and detection().
[[nodiscard]] std::expected<std::unique_ptr<LidarStream>, std::string> make_lidar_stream(
    const SensorSpec& spec);

}  // namespace liod::drivers::sensor
