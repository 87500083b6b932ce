#pragma once
/// @file odometry.hpp
/// The estimator's one entry point, the same in the daemon and in liod-replay:
/// ScanBundle -> propagate (IMU) -> range filter -> deskew -> downsample -> IEKF update against the
/// map -> map insert and local-map trimming -> OdometryResult.
///
/// Frames: world = the odometry frame (z up, gravity (0, 0, -g), yaw 0 and origin at the IMU's
/// initial pose); the reported pose is T_world_imu at the scan's end.
/// Time: an input only. Stage timings come from a monotonic clock the caller injects (the core
/// reads no clock itself); without one they are 0.
/// Thread-safety: not thread-safe; one estimator thread owns it. It owns no thread: the map's
/// background rebuilds (map.background_rebuild) run on the background lane of the Executor the
/// caller passes to create(), and the update's update.num_threads residual chunks on its
/// parallel_for (liod/types/executor.hpp). The config says how many chunks and whether to
/// rebuild in the background; the executor, on how many threads (none of its own for
/// InlineExecutor, the default). With map.deterministic_rebuild the results are byte-identical
/// on every executor.

#include <cstddef>
#include <cstdint>
#include <expected>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "liod/core/ikd_tree.hpp"
#include "liod/core/odometry_config.hpp"
#include "liod/core/scan_bundle.hpp"
#include "liod/types/executor.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/nav_state.hpp"

namespace liod {

/// A monotonic clock in nanoseconds, injected for stage timing (e.g. steady_clock).
using MonotonicClockNs = StampNs (*)();

enum class OdometryStatus : std::uint8_t {
  kInitializing,    ///< collecting IMU data for the initial state; no pose yet
  kMapInitialized,  ///< first scan after initialisation: it seeded the map, no update
  kTracking,        ///< updated against the map
  kDegenerate,      ///< updated, but the geometry leaves a direction weakly constrained
  kSkipped,         ///< the scan could not be used (see skip_reason); the pose is propagated only
};

const char* to_string(OdometryStatus status);

/// How a scan used the IMU.
enum class ImuMode : std::uint8_t {
  kTight,         ///< tightly coupled: propagated through the IMU samples
  kLidarOnly,     ///< no IMU data: constant-velocity prediction, LiDAR-only update
  kImuSaturated,  ///< IMU readings clipped at their range: those axes replaced by prediction
};
inline constexpr std::size_t kImuModes = 3;

/// "tight", "lidar_only", "imu_saturated" (the /diagnostics and replay-stats names).
const char* to_string(ImuMode mode);

/// Wall time of each stage of one process() call [ms].
struct StageTiming {
  double propagate_ms = 0.0;
  double preprocess_ms = 0.0;  ///< range filter and decimation
  double deskew_ms = 0.0;
  double downsample_ms = 0.0;
  double update_ms = 0.0;  ///< IEKF (neighbour search, residuals, gain)
  double map_ms = 0.0;     ///< map insert and local-map trimming
  double total_ms = 0.0;
};

struct OdometryHealth {
  OdometryStatus status = OdometryStatus::kInitializing;
  const char* skip_reason = "";  ///< static text when status == kSkipped
  bool static_init = false;      ///< initialised from a detected static period
  bool imu_gap = false;          ///< the bundle's IMU data had a gap
  ImuMode imu_mode = ImuMode::kTight;
  int saturated_samples = 0;  ///< of the bundle's samples, those with a clipped axis
  int iterations = 0;
  bool converged = false;
  int valid_correspondences = 0;
  double residual_rms_m = 0.0;
  /// Degeneracy: smallest eigenvalue of the position / rotation information of the update
  /// [1/m^2, 1/rad^2] (already divided by the measurement variance) and its direction.
  double min_info_pos = 0.0;
  Eigen::Vector3d weak_pos_dir = Eigen::Vector3d::UnitX();  ///< world frame
  double min_info_rot = 0.0;
  Eigen::Vector3d weak_rot_dir = Eigen::Vector3d::UnitX();  ///< IMU frame
  /// Position directions the update left to the IMU (solution remapping, iekf.hpp); when 1,
  /// that direction is weak_pos_dir.
  int remapped_pos_dims = 0;
  /// The sweep was taken as at rest and the velocity updated to zero (zero_velocity.hpp).
  bool zero_velocity = false;
  /// Skipped because too few scan points matched a plane of the map: the estimate has lost the
  /// map (LiveOdometryConfig::lost_timeout_ns re-initialises when it lasts).
  bool no_map_match = false;
  std::size_t points_in = 0;           ///< points in the sweep
  std::size_t points_filtered = 0;     ///< after range filter and decimation
  std::size_t points_downsampled = 0;  ///< used by the update
  std::size_t map_points = 0;          ///< valid points in the map after this scan
  bool map_moved = false;              ///< the local map cube moved (points were trimmed)
  /// Points of this scan kept out of the map: off a plane the map has (insert_max_residual).
  std::size_t points_not_inserted = 0;
  /// Map points deleted by free-space carving after this scan (carve_misses).
  std::size_t map_points_carved = 0;
};

/// An axis (an eigenvector, which has no sign, e.g. OdometryHealth::weak_pos_dir) with one sign:
/// its largest component positive, so that reports of the same axis agree (/diagnostics,
/// liod-replay --health).
Eigen::Vector3d canonical_axis(const Eigen::Vector3d& axis);

struct OdometryResult {
  StampNs stamp_ns = 0;   ///< the scan's end, LiDAR clock [ns]
  bool has_pose = false;  ///< false while initialising
  NavState state;         ///< at the scan's end (state.stamp_ns is on the IMU clock)
  Mat24 covariance = Mat24::Zero();
  OdometryHealth health;
  StageTiming timing;
};

/// Receives a scan's pose as soon as the update is done, before the map insert (which only the
/// next scan needs): a live caller publishes it without waiting for the insert. Called on the
/// thread that runs process(), at most once per call, only for a scan that yields a pose (not for
/// skipped or initialising ones). `early` holds the final state, covariance, status and health;
/// its map size is the one before the insert and its timing stops before the insert.
/// last_registered_scan() is already this scan's.
class EarlyPoseSink {
 public:
  virtual ~EarlyPoseSink() = default;
  virtual void on_pose(const OdometryResult& early) = 0;
};

class Odometry {
 public:
  /// Validates the config (errors name the field and value). `executor` runs the parallel and
  /// background work (see the file comment); the caller keeps it alive for the estimator's
  /// lifetime (destroy the Odometry first).
  static std::expected<Odometry, std::string> create(const OdometryConfig& config,
                                                     MonotonicClockNs clock = nullptr,
                                                     Executor& executor = inline_executor());
  Odometry(Odometry&&) noexcept;
  Odometry& operator=(Odometry&&) noexcept;
  ~Odometry();

  /// Processes one bundle (see scan_bundle.hpp for what it must contain). With `early`, the
  /// scan's pose is also handed to it before the map insert (see EarlyPoseSink); the result is
  /// the same either way.
  OdometryResult process(const ScanBundle& bundle, EarlyPoseSink* early = nullptr);

  /// High-rate output: the current state propagated (mean only) through `samples` to the IMU
  /// time target_ns, without changing the filter. False before initialisation or when the samples
  /// do not reach from the state's stamp.
  bool predict(std::span<const ImuSample> samples, StampNs target_imu_ns, NavState& out) const;

  bool initialized() const;
  const NavState& state() const;
  /// The state the current run started from (the initialiser's: the IMU at the world's origin,
  /// yaw 0; with a prior map, at mapping.initial_position / initial_yaw in the map frame, moved
  /// with every set_initial_pose() after the start): where the odom frame lies in the world, for
  /// publish::odom_origin, so that odom stays continuous while the world (map) pose jumps.
  /// Meaningful once initialized().
  const NavState& initial_state() const;
  std::size_t map_size() const;
  /// Copies the map's valid points (world frame [m], order unspecified) into `out` (cleared
  /// first): for tests and tools, not the hot path.
  void map_points(std::vector<Eigen::Vector3f>& out) const;
  /// The map of the whole run, for saving: the local map's points and, with mapping.keep_trimmed
  /// (odometry, mapping_on_prior), those its moves trimmed away since the start (or the last
  /// reset).
  void full_map_points(std::vector<Eigen::Vector3f>& out) const;
  /// Forget the state and the map (e.g. after a clock jump); starts initialising again. With a
  /// prior map (mapping.mode localization, mapping_on_prior) the map is kept and the next run
  /// starts at the last pose (position and yaw) instead.
  void reset();

  /// Prior map (issue 17): adds world-frame points to the map (downsampled to its resolution,
  /// non-finite ones skipped), e.g. the tiles of a map file near the sensor; returns the points
  /// added. Any mode; in localization the scans never add to the map, only this does.
  std::size_t add_map_points(std::span<const Eigen::Vector3f> points);
  /// Deletes the map's points inside `box` (world [m]), e.g. a tile left behind; their count.
  std::size_t remove_map_box(const Aabb3f& box);
  /// The IMU's pose in the world (map) frame: position [m] and yaw about world z [rad] (roll and
  /// pitch stay the gravity's). Before initialisation it replaces mapping.initial_position /
  /// initial_yaw for the next start. After it, the state is moved there (velocity turned with
  /// it), its position and yaw uncertainty widened to re-register on the map, and
  /// initial_state() moved by the same rigid motion so that odom does not jump.
  void set_initial_pose(const Eigen::Vector3d& p_world_imu, double yaw_rad);

  /// Holds the updates (relocalisation, map_localization.hpp): while held, every scan is still
  /// filtered, deskewed and downsampled (last_scan_lidar()) and the state propagated through it,
  /// but it is skipped ("held: relocalising on the prior map"): no update, no map insert.
  void hold_updates(bool hold);

  /// The deskewed, downsampled points of the last processed scan in the world frame (the
  /// "registered scan"), for publishing or visualisation.
  std::span<const Eigen::Vector3f> last_registered_scan() const;
  /// The same points in the LiDAR frame (deskewed to the scan's end).
  std::span<const Eigen::Vector3f> last_scan_lidar() const;

 private:
  struct Impl;
  explicit Odometry(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace liod
