#pragma once
/// @file odometry_config.hpp
/// Every tunable of the estimator, with its unit and default. Plain data: the YAML loader
/// (liod_config) fills it and validates ranges; the core only reads it. Names follow FAST-LIO2's
/// where the idea is the same, so that its settings port over (same meaning, same units).

#include <Eigen/Core>
#include <cstdint>
#include <string>

namespace liod {

/// Point preprocessing before the filter (FAST-LIO2 `preprocess.*` and top-level keys).
struct PreprocessConfig {
  double blind = 0.5;        ///< points closer than this to the LiDAR are dropped [m]
  double max_range = 150.0;  ///< points farther than this are dropped [m]
  /// Keep every n-th point of a sweep (1 = all); 0 = from target_points, so that one default
  /// fits every sensor (n = round(points in the sweep / target_points), at least 1).
  int point_filter_num = 0;
  /// With point_filter_num 0: the points per sweep to keep about [points] (32000: every 2nd of
  /// an OS1-64 1024x10, all of a VLP-16, every 8th of an OS1-128 2048x10).
  int target_points = 32000;
  double filter_size_surf = 0.5;  ///< voxel side for downsampling each scan [m]
};

/// IMU noise (FAST-LIO2 `mapping.*_cov`). As in FAST-LIO2 these are variances of one sample,
/// applied as Q * dt^2 per propagation step of length dt.
struct ImuNoiseConfig {
  double acc_cov = 0.1;  ///< accelerometer noise [(m/s^2)^2]
  double gyr_cov = 0.1;  ///< gyroscope noise [(rad/s)^2]
  double b_acc_cov =
      1e-4;  ///< accelerometer bias random walk [(m/s^3)^2]: b += N(0, b_acc_cov dt^2)
  double b_gyr_cov = 1e-4;  ///< gyroscope bias random walk [(rad/s^2)^2]: b += N(0, b_gyr_cov dt^2)
  double gravity = 9.80665;  ///< local gravity magnitude [m/s^2]
  /// Samples the driver flagged as saturated get their noise variances multiplied by this.
  double saturated_noise_scale = 100.0;
  /// Measurement range per axis of the gyroscope [rad/s] and accelerometer [m/s^2]
  /// (imu.gyro_range, imu.accel_range); 0 = unknown. A reading at kSaturationFraction of it or
  /// beyond is clipped: treated as a sample the driver flagged saturated.
  double gyro_range = 0.0;
  double accel_range = 0.0;
};

/// A reading at this fraction of the configured range or beyond counts as clipped (full-scale
/// codes sit a few LSB below the nominal range).
inline constexpr double kSaturationFraction = 0.99;

/// LiDAR-only odometry while the IMU has stopped: constant-velocity prediction (the state's
/// velocity, the last angular rate, as KISS-ICP does) with white-acceleration process noise: over
/// a prediction of dt the velocity variance grows by accel_std^2 dt, the position variance by
/// accel_std^2 dt^3 / 3, the rotation variance by angular_accel_std^2 dt^3 / 3 (per axis).
struct LidarOnlyConfig {
  double accel_std = 2.0;           ///< [m/s^2/sqrt(Hz)] (lidar_only.accel_std)
  double angular_accel_std = 10.0;  ///< [rad/s^2/sqrt(Hz)] (lidar_only.angular_accel_std)
};

/// LiDAR-IMU extrinsic and time offset (FAST-LIO2 `mapping.extrinsic_*`).
struct ExtrinsicConfig {
  Eigen::Vector3d extrinsic_T = Eigen::Vector3d::Zero();      ///< t_imu_lidar [m]
  Eigen::Matrix3d extrinsic_R = Eigen::Matrix3d::Identity();  ///< R_imu_lidar
  bool extrinsic_est_en = false;                              ///< estimate the extrinsic online
  double time_offset = 0.0;         ///< LiDAR clock minus IMU clock, initial value [s]
  bool time_offset_est_en = false;  ///< estimate the time offset online
};

/// The map (FAST-LIO2 `filter_size_map`, `cube_side_length`, `mapping.det_range`; ikd-Tree).
/// The map's structure (local_map.hpp).
enum class MapStructure : std::uint8_t {
  kIkdTree,       ///< ikd_tree: the incremental k-d tree (FAST-LIO2's)
  kVoxelHash,     ///< voxel_hash: the iVox-style voxel-hash map (Faster-LIO's kind)
  kBucketKdTree,  ///< bucket_kd_tree: the k-d tree with leaf buckets (bucket_kd_tree.hpp)
};

/// What the map is for (mapping.mode, issue 17).
enum class MapMode : std::uint8_t {
  kOdometry,       ///< odometry: the map starts empty with the first scan, the world at its pose
  kLocalization,   ///< localization: a prior map in the world (map) frame, kept fixed
  kMappingOnPrior  ///< mapping_on_prior: a prior map, extended by the scans
};

struct MapConfig {
  /// Which structure holds the map (mapping.map_structure).
  MapStructure structure = MapStructure::kIkdTree;
  /// With a prior map (localization, mapping_on_prior) the world frame is the prior map's; the
  /// caller loads its points (Odometry::add_map_points; the core never opens a file) and the
  /// estimate starts at initial_position / initial_yaw, roll and pitch from gravity.
  MapMode mode = MapMode::kOdometry;
  /// The prior map file (map_file.hpp) the caller loads, and the radius around the sensor of
  /// its tiles that are kept loaded [m].
  std::string prior_map;
  double prior_tile_radius = 150.0;
  /// Where the daemon saves its map ("": map.pcd in the service's state directory,
  /// $STATE_DIRECTORY, when it runs under systemd; else nowhere), and whether it does so when it
  /// stops cleanly (never in localization: the prior map is unchanged). Read by the daemon.
  std::string save_map;
  bool save_on_exit = true;
  /// Odometry and mapping_on_prior: keep the points the moving local map trims (12 bytes each), so
  /// that a saved map holds the whole run, not only the last cube_side_length
  /// (mapping.keep_trimmed).
  bool keep_trimmed = true;
  /// And every this many seconds while it runs (0: only on SIGUSR2 and at the stop) [s].
  double save_interval = 0.0;
  /// The IMU's initial position in the map frame [m] and yaw about its z axis [deg].
  Eigen::Vector3d initial_position = Eigen::Vector3d::Zero();
  double initial_yaw = 0.0;
  /// Relocalisation on the prior map (map_localization.hpp, read by LiveOdometry): on at all,
  /// the search radius around the guess [m] (0: the whole loaded map) and the yaw searched
  /// around its yaw [deg] (180: any), the match fraction below which a scan is poor and the poor
  /// scans in a row that mean lost.
  bool relocalize = true;
  double relocalize_radius = 10.0;
  double relocalize_yaw_radius = 180.0;
  double min_match_fraction = 0.3;
  int lost_scans = 10;
  /// voxel_hash: the hash voxel's side, a whole multiple (1-6) of filter_size_map [m].
  double voxel_map_side = 1.0;
  /// voxel_hash: the voxels a k-NN searches: 7 (faces), 19 (and edges), 27 (the 3x3x3 block).
  int voxel_map_neighbors = 19;
  double filter_size_map = 0.5;      ///< on-tree downsampling box side [m]
  double cube_side_length = 1000.0;  ///< side of the local map cube kept around the sensor [m]
  double det_range = 100.0;  ///< the cube moves when the sensor gets this close to a face [m]
  double alpha_bal = 0.6;    ///< ikd-Tree balance criterion
  double alpha_del = 0.5;    ///< ikd-Tree deleted-fraction criterion
  /// A scan enters the map only once the sensor moved this far or turned this much since the
  /// last scan that did (0: every scan). At rest the map then stays as it is: inserting every
  /// scan, each replaces map points (the one nearest a voxel's centre stays) by points placed
  /// with that scan's small pose error, and the pose walks with the map (1-2 cm in 2 s at rest on
  /// simulated streets; 2-3 mm with these defaults). While moving at more than 0.5 m/s every
  /// 10 Hz scan still enters [m, deg].
  double insert_min_translation = 0.05;
  double insert_min_rotation = 1.0;
  /// A point of an inserted scan stays out of the map when its residual after the update is
  /// larger than this although its neighbours (all within 2 * filter_size_map) form a plane:
  /// it lies off a surface the map already has (a car passing in front of a wall). Points
  /// without such a plane (new geometry) are inserted as before [m]. 0: every point enters.
  double insert_max_residual = 0.3;
  /// Free-space carving (free_space_carver.hpp): a map point that carve_misses scans see
  /// through (it lies more than carve_margin in front of every return around its direction) is
  /// deleted; map points within carve_range of the sensor are tested, against a range image of
  /// carve_bin_deg bins. carve_misses 0: off. [-, m, m, deg]
  int carve_misses = 5;
  double carve_range = 30.0;
  double carve_margin = 0.5;
  double carve_bin_deg = 1.0;
  /// Rebuild large subtrees in the background: on the Odometry's executor's lane (a second
  /// thread with runtime::ThreadExecutor, at once on the caller's with InlineExecutor).
  bool background_rebuild = true;
  /// Swap a finished background rebuild in only at the start of a scan's map insert (the
  /// rebuild still runs during the update), so that results do not depend on thread timing.
  /// Not a config-file key: liod-replay sets it (same input and config -> identical output);
  /// the daemon leaves it off (the swap never waits).
  bool deterministic_rebuild = false;
};

/// The iterated update (FAST-LIO2 `max_iteration`).
struct UpdateConfig {
  int max_iteration = 4;               ///< IEKF iterations per scan
  double convergence_rot = 1e-3;       ///< stop when the rotation step is below this [rad]
  double convergence_pos = 1e-3;       ///< ... and the position step below this [m]
  int knn = 5;                         ///< map points per plane fit
  double plane_thickness = 0.1;        ///< max point-to-fitted-plane distance for a valid plane [m]
  double max_neighbor_distance = 5.0;  ///< farthest allowed neighbour of a plane fit [m]
  double lidar_meas_cov = 0.001;       ///< point-to-plane residual variance [m^2]
  /// A scan whose smallest position information (H^T R^-1 H, position block) is below this is
  /// reported degenerate [1/m^2]; 1e4 means a scan-only standard deviation above 1 cm along
  /// some direction.
  double degenerate_min_info = 1e4;
  /// Robust weighting of the point-to-plane residuals (iteratively reweighted, a Cauchy kernel):
  /// a residual r counts with weight 1 / (1 + (r / robust_scale)^2) in the update, so that points
  /// off the map's planes (a moving car, a ghost left in the map) pull the pose less the farther
  /// off they are, on top of the hard residual_range_factor gate [m]. 0: unweighted.
  double robust_scale = 0.1;
  /// Zero-velocity updates (zero_velocity.hpp): a tightly coupled sweep whose IMU says "at rest"
  /// while the filter's speed is below zero_velocity_speed_max is a measurement v = 0 with
  /// zero_velocity_std per axis.
  bool zero_velocity = true;
  double zero_velocity_gyro_max = 0.02;   ///< mean bias-corrected |angular rate| [rad/s]
  double zero_velocity_accel_std = 0.1;   ///< std of each accelerometer axis [m/s^2]
  double zero_velocity_accel_max = 0.15;  ///< |mean gravity-compensated acceleration| [m/s^2]
  double zero_velocity_speed_max = 0.2;   ///< the filter's speed after the LiDAR update [m/s]
  double zero_velocity_std = 0.01;        ///< the measurement's noise [m/s]
  /// Residual evaluation chunks, run in parallel on the Odometry's executor (one thread each
  /// with runtime::ThreadExecutor::for_estimator; 1 = single core).
  int num_threads = 1;
};

/// Initialisation from the first IMU samples.
struct InitConfig {
  double window = 1.0;              ///< IMU data collected before initialising [s]
  double static_gyro_std = 0.02;    ///< a window is static if the gyro std is below this [rad/s]
  double static_acc_std = 0.1;      ///< ... and the accelerometer std below this [m/s^2]
  double init_pos_std = 0.0;        ///< initial position std [m] (0: the odometry frame origin)
  double init_bias_gyr_std = 0.01;  ///< [rad/s]
  double init_bias_acc_std = 0.1;   ///< [m/s^2]
};

struct OdometryConfig {
  PreprocessConfig preprocess;
  ImuNoiseConfig imu;
  ExtrinsicConfig extrinsic;
  MapConfig map;
  UpdateConfig update;
  InitConfig init;
  LidarOnlyConfig lidar_only;
};

}  // namespace liod
