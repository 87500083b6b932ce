#pragma once
/// @file pipeline.hpp
/// The daemon's live pipeline: one thread per device source (the LiDAR's data port; the IMU source
/// imu.source names, imu_source.hpp: built-in IMU port, Xsens serial/USB, SocketCAN), one estimator
/// thread, one publisher thread, joined by bounded lock-free rings
/// (liod::runtime). Data flows one way: driver -> ring -> estimator -> ring -> publisher. The
/// estimator runs the same Odometry core as liod-replay; time enters it only as the sensor's
/// stamps.

#include <array>
#include <atomic>
#include <cstdint>
#include <expected>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "liod/config/config.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "liod/types/stamp.hpp"

namespace liod::app {

/// Severity of a log line (syslog / journald priorities).
enum class LogLevel : int { kError = 3, kWarning = 4, kNotice = 5, kInfo = 6, kDebug = 7 };

/// Where the pipeline reports: log lines and systemd notifications (READY=1, STATUS=...,
/// WATCHDOG=1, STOPPING=1). Called from the publisher thread only (and from start()/stop()).
struct PipelineHooks {
  std::function<void(LogLevel, const std::string&)> log;
  std::function<void(const std::string&)> notify;
  /// How often to send WATCHDOG=1 while the estimator progresses [ns]; 0 = never (no watchdog
  /// configured). systemd asks for half of WATCHDOG_USEC.
  std::int64_t watchdog_interval_ns = 0;
};

/// Receive-to-publish latency since start, from a 10 us-bin histogram (percentiles are bin upper
/// edges: at most 10 us above the exact value).
struct LatencySummary {
  std::uint64_t count = 0;
  double p50_ms = 0.0;
  double p99_ms = 0.0;
  double max_ms = 0.0;
};

/// The receive -> publish latencies split into their stages (each a LatencySummary of the time
/// between consecutive host stamps), to see where the time goes.
/// Scan stages: [0] the last datagram's receive stamp -> the sweep in the scan channel (LiDAR
/// thread: wake-up, decode, copy); [1] -> taken by the estimator (arrival order: the IMU
/// stream's watermark passing the sweep; the estimator busy or waking); [2] -> its update started
/// (the synchronizer waiting for the IMU sample that covers the sweep's end); [3] -> its pose
/// ready (the update, before the map insert); [4] -> its odometry written to DDS (publisher).
/// IMU stages: [0] the sample's receive stamp -> queued for the publisher (IMU thread); [1] ->
/// its high-rate pose written to DDS.
inline constexpr std::size_t kScanLatencyStages = 5;
inline constexpr std::size_t kImuLatencyStages = 2;
struct LatencyBreakdown {
  std::array<LatencySummary, kScanLatencyStages> scan{};
  std::array<LatencySummary, kImuLatencyStages> imu{};
  /// Receive stamp of the IMU datagram that released a scan's update minus the scan's own (0
  /// when the IMU had covered the sweep before it arrived): the IMU's share of stage [2].
  LatencySummary imu_cover;
  /// Duration of the publisher thread's supervision passes (an output arriving waits for one).
  LatencySummary housekeeping;
};

/// Counters of a running pipeline, readable from any thread.
struct PipelineSnapshot {
  std::uint64_t lidar_datagrams = 0;
  std::uint64_t imu_datagrams = 0;
  std::uint64_t scans_received = 0;
  std::uint64_t scans_dropped = 0;  ///< ring full (estimator too slow): oldest dropped
  /// Sweeps the synchroniser gave up, by reason: the IMU did not cover them within
  /// runtime.imu_wait (imu_late), no IMU sample before their start (no_imu), their start before
  /// the previous sweep's end (out_of_order), more sweeps waiting than its memory bound (queue).
  std::uint64_t scans_given_up_imu_late = 0;
  std::uint64_t scans_given_up_no_imu = 0;
  std::uint64_t scans_given_up_out_of_order = 0;
  std::uint64_t scans_given_up_queue = 0;
  StampNs imu_lag_ns = 0;  ///< newest sweep end minus newest IMU sample (LiDAR clock)
  std::uint64_t imu_samples = 0;
  std::uint64_t imu_dropped = 0;
  std::uint64_t scans_processed = 0;
  std::uint64_t map_points_carved = 0;    ///< deleted from the map by free-space carving
  std::uint64_t points_not_inserted = 0;  ///< scan points kept out of the map (off its planes)
  std::uint64_t scans_zero_velocity = 0;  ///< scans taken as at rest (update.zero_velocity)
  std::uint64_t odometry_published = 0;
  std::uint64_t imu_rate_published = 0;
  std::uint64_t resets = 0;
  std::uint64_t clock_placed = 0;     ///< IMU samples placed on the host clock
  std::uint64_t clock_unplaced = 0;   ///< IMU samples the clock mapper could not place (yet)
  std::uint64_t stamps_unmapped = 0;  ///< outputs not published: no host stamp for them
  std::uint64_t outputs_dropped = 0;  ///< estimator outputs the publisher fell behind on (oldest)
  std::uint64_t clouds_published = 0;
  std::uint64_t clouds_dropped = 0;         ///< registered scans not published: publisher busy
  drivers::sensor::DropCounts lidar_drops;  ///< LiDAR datagrams not used, by reason
  /// Datagrams dropped for coming from another address than lidar.source_address, per port.
  std::uint64_t lidar_filtered_source = 0;
  std::uint64_t imu_filtered_source = 0;   ///< on the built-in IMU's port (0 for other sources)
  std::uint64_t lidar_receive_errors = 0;  ///< failed receives on the LiDAR socket
  /// The kernel receive stamp of a scan's last datagram -> its odometry written to DDS.
  LatencySummary scan_latency;
  /// The receive stamp of an IMU sample -> its high-rate pose written to DDS.
  LatencySummary imu_latency;
  /// Processed scans per OdometryStatus (initializing, map initialized, tracking, degenerate,
  /// skipped) and the last skip reason.
  std::array<std::uint64_t, 5> status_counts{};
  const char* last_skip_reason = "";
  /// The decoder's and receiver's counts on the LiDAR port: malformed datagrams, datagrams of a
  /// finished sweep (late), datagrams the kernel dropped (SO_RXQ_OVFL).
  std::uint64_t lidar_malformed = 0;
  std::uint64_t lidar_late = 0;
  std::uint64_t lidar_kernel_drops = 0;
  /// LiveOdometry's continuity counters (live_odometry.hpp).
  std::uint64_t lidar_gaps = 0;
  StampNs last_lidar_gap_ns = 0;
  std::uint64_t lidar_gaps_bridged = 0;
  std::uint64_t imu_gaps = 0;
  StampNs last_imu_gap_ns = 0;
  std::uint64_t clock_jumps = 0;
  std::uint64_t imu_implausible = 0;  ///< IMU readings dropped as no measurement
  /// Ring heads the estimator took before the other stream's watermark passed them (a device
  /// thread stalled past the wait budget).
  std::uint64_t out_of_arrival_order = 0;
  std::uint64_t clouds_truncated = 0;  ///< registered scans published truncated
  std::uint64_t imu_rate_paused = 0;   ///< the high-rate poses paused: no scan update for long
  /// How the estimator uses the IMU (ImuMode of the last scan), the sensor time spent per mode,
  /// the switches to LiDAR-only and back, and the sweeps released without IMU.
  int imu_mode = 0;
  std::array<StampNs, kImuModes> imu_mode_ns{};
  std::uint64_t imu_fallbacks = 0;
  std::uint64_t lost = 0;  ///< re-initialisations after runtime.lost_timeout without a map match
  std::uint64_t imu_returns = 0;
  std::uint64_t scans_lidar_only = 0;
  int status = 0;            ///< OdometryStatus of the last processed scan
  bool initialized = false;  ///< the estimator is initialised
};

/// A map save requested while running (Pipeline::request_map_save).
struct MapSaveOutcome {
  std::string path;
  std::expected<std::size_t, std::string> points;  ///< written, or the error
  double copy_ms = 0.0;   ///< on the estimator thread (the map flattened, unloaded tiles read)
  double write_ms = 0.0;  ///< on the saver thread
};

class Pipeline {
 public:
  /// Opens the sockets, the decoders and the DDS participant; errors name the config key.
  static std::expected<std::unique_ptr<Pipeline>, std::string> create(const config::LiodConfig& cfg,
                                                                      PipelineHooks hooks);
  virtual ~Pipeline() = default;
  /// Starts the threads.
  virtual std::expected<void, std::string> start() = 0;
  /// Asks every thread to stop and joins them (idempotent).
  virtual void stop() = 0;
  [[nodiscard]] virtual PipelineSnapshot snapshot() const = 0;
  /// Where the latency goes (not in snapshot(): its percentiles walk a dozen histograms, which
  /// the publisher's once-a-second /diagnostics need not pay for).
  [[nodiscard]] virtual LatencyBreakdown latency_breakdown() const = 0;
  /// After stop(): writes the estimator's map to `path` (EstimatorStage::save_map); the points
  /// written.
  virtual std::expected<std::size_t, std::string> save_map(const std::filesystem::path& path) = 0;
  /// While running: asks the estimator to save its map to `path` (SIGUSR2, mapping.save_interval):
  /// it copies the map between two inputs, a thread of its own writes the file atomically. False
  /// when a save is still in progress (the request is dropped).
  virtual bool request_map_save(const std::filesystem::path& path) = 0;
  /// The outcome of the last requested save, once (points written, or the error); nullopt while
  /// none finished since the last call.
  virtual std::optional<MapSaveOutcome> take_map_save_outcome() = 0;
};

}  // namespace liod::app
