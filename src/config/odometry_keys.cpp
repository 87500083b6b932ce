/// @file odometry_keys.cpp
/// The estimator's keys: every field of OdometryConfig, grouped as in FAST-LIO2's YAML files
/// (preprocess / mapping) plus liod's update and init sections.

#include "liod/config/registry.hpp"

namespace liod::config {

void register_odometry_keys(ConfigRegistry& registry) {
  auto add = [&registry](KeySpec spec, auto access) {
    registry.add(make_key(std::move(spec), access));
  };

  // ---- preprocess: what happens to a sweep before the filter sees it.
  registry.add_section("preprocess",
                       "Point preprocessing before the filter (FAST-LIO2 preprocess.* and "
                       "point_filter_num / filter_size_surf).");
  add(
      {.path = "preprocess.blind",
       .unit = "m",
       .description = "Points closer than this to the LiDAR are dropped (vehicle, operator).",
       .lower = ge(0.0),
       .upper = le(100.0)},
      [](auto& c) -> auto& { return c.odometry.preprocess.blind; });
  add(
      {.path = "preprocess.max_range",
       .unit = "m",
       .description = "Points farther than this from the LiDAR are dropped.",
       .lower = gt(0.0),
       .upper = le(10000.0)},
      [](auto& c) -> auto& { return c.odometry.preprocess.max_range; });
  add(
      {.path = "preprocess.point_filter_num",
       .description = "Keep every n-th point of a sweep (1 = all points); 0 = from "
                      "preprocess.target_points, so that one default fits every sensor.",
       .lower = ge(0),
       .upper = le(1000)},
      [](auto& c) -> auto& { return c.odometry.preprocess.point_filter_num; });
  add(
      {.path = "preprocess.target_points",
       .unit = "points",
       .description = "With point_filter_num 0: keep every n-th point, n = round(points in the "
                      "sweep / this), at least 1 (32000: every 2nd point of an OS1-64 1024x10, "
                      "all of a VLP-16, every 8th of an OS1-128 2048x10).",
       .lower = ge(1000),
       .upper = le(10000000)},
      [](auto& c) -> auto& { return c.odometry.preprocess.target_points; });
  add(
      {.path = "preprocess.filter_size_surf",
       .unit = "m",
       .description = "Voxel side for downsampling each scan before matching.",
       .lower = gt(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.preprocess.filter_size_surf; });
  registry.add_constraint({.keys = {"preprocess.blind", "preprocess.max_range"},
                           .requirement = "preprocess.blind < preprocess.max_range",
                           .holds = [](const LiodConfig& c) {
                             return c.odometry.preprocess.blind < c.odometry.preprocess.max_range;
                           }});

  // ---- mapping: IMU noise, gravity, extrinsic, time offset, the local map (ikd-Tree).
  registry.add_section("mapping",
                       "IMU noise, gravity, LiDAR-IMU extrinsic and time offset, the local map "
                       "(FAST-LIO2 mapping.*, cube_side_length, filter_size_map; ikd-Tree).");
  add(
      {.path = "mapping.acc_cov",
       .unit = "(m/s^2)^2",
       .description = "Accelerometer noise variance of one sample (applied as Q dt^2 per step).",
       .lower = gt(0.0),
       .upper = le(100.0)},
      [](auto& c) -> auto& { return c.odometry.imu.acc_cov; });
  add(
      {.path = "mapping.gyr_cov",
       .unit = "(rad/s)^2",
       .description = "Gyroscope noise variance of one sample (applied as Q dt^2 per step).",
       .lower = gt(0.0),
       .upper = le(100.0)},
      [](auto& c) -> auto& { return c.odometry.imu.gyr_cov; });
  add(
      {.path = "mapping.b_acc_cov",
       .unit = "(m/s^3)^2",
       .description = "Accelerometer bias random walk: b += N(0, b_acc_cov dt^2) per step.",
       .lower = gt(0.0),
       .upper = le(1.0)},
      [](auto& c) -> auto& { return c.odometry.imu.b_acc_cov; });
  add(
      {.path = "mapping.b_gyr_cov",
       .unit = "(rad/s^2)^2",
       .description = "Gyroscope bias random walk: b += N(0, b_gyr_cov dt^2) per step.",
       .lower = gt(0.0),
       .upper = le(1.0)},
      [](auto& c) -> auto& { return c.odometry.imu.b_gyr_cov; });
  add(
      {.path = "mapping.saturated_noise_scale",
       .description = "Noise variances of samples the driver flagged as saturated are scaled by "
                      "this.",
       .lower = ge(1.0),
       .upper = le(1e6)},
      [](auto& c) -> auto& { return c.odometry.imu.saturated_noise_scale; });
  add(
      {.path = "mapping.lidar_only_accel_std",
       .unit = "m/s^2/sqrt(Hz)",
       .description = "LiDAR-only odometry (runtime.imu_fallback): white linear-acceleration "
                      "noise of the constant-velocity prediction (velocity variance + std^2 dt).",
       .lower = gt(0.0),
       .upper = le(1000.0)},
      [](auto& c) -> auto& { return c.odometry.lidar_only.accel_std; });
  add(
      {.path = "mapping.lidar_only_angular_accel_std",
       .unit = "rad/s^2/sqrt(Hz)",
       .description = "LiDAR-only odometry: white angular-acceleration noise of the "
                      "constant-rate prediction (rotation variance + std^2 dt^3 / 3).",
       .lower = gt(0.0),
       .upper = le(10000.0)},
      [](auto& c) -> auto& { return c.odometry.lidar_only.angular_accel_std; });
  add(
      {.path = "mapping.gravity",
       .unit = "m/s^2",
       .description = "Local gravity magnitude.",
       .lower = ge(9.0),
       .upper = le(10.5)},
      [](auto& c) -> auto& { return c.odometry.imu.gravity; });
  add(
      {.path = "mapping.extrinsic_T",
       .unit = "m",
       .description = "t_imu_lidar: the LiDAR origin in the IMU frame.",
       .lower = ge(-10.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.extrinsic.extrinsic_T; });
  add(
      {.path = "mapping.extrinsic_R",
       .description = "R_imu_lidar, row-major: maps LiDAR-frame vectors into the IMU frame.",
       .rotation = true},
      [](auto& c) -> auto& { return c.odometry.extrinsic.extrinsic_R; });
  add(
      {.path = "mapping.extrinsic_est_en",
       .description = "Estimate the LiDAR-IMU extrinsic online (starting from the values above)."},
      [](auto& c) -> auto& { return c.odometry.extrinsic.extrinsic_est_en; });
  add(
      {.path = "mapping.time_offset",
       .unit = "s",
       .description = "LiDAR clock minus IMU clock, initial value.",
       .lower = ge(-1.0),
       .upper = le(1.0)},
      [](auto& c) -> auto& { return c.odometry.extrinsic.time_offset; });
  add(
      {.path = "mapping.time_offset_est_en",
       .description =
           "Estimate the LiDAR-IMU time offset online, from mapping.time_offset (prior 1-sigma "
           "20 ms, kept within +-0.5 s of it): the rotation each scan registration adds to the "
           "gyro prediction, regressed on the angular-rate change over the scan interval (robust "
           "fit over the last 600 scans). Converges where the rate changes (walking, handheld, "
           "turning; a VLP-16 walk with a CAN IMU 15 ms late: within 1 ms after 10 s); on a "
           "gentle drive it moves slowly, with a std to match. For host-stamped IMUs (CAN, "
           "serial), whose receive latency is unknown; a LiDAR's built-in IMU shares its clock."},
      [](auto& c) -> auto& { return c.odometry.extrinsic.time_offset_est_en; });
  add(
      {.path = "mapping.map_structure",
       .description = "The map's structure: ikd_tree (the incremental k-d tree, FAST-LIO2's), "
                      "voxel_hash (an iVox-style voxel-hash map: points in hashed voxels of "
                      "mapping.voxel_map_side, a k-NN searches the query's voxel and its "
                      "neighbours, approximate beyond them) or bucket_kd_tree (a k-d tree "
                      "whose leaves hold up to 16 points each, exact like ikd_tree, rebuilt "
                      "inline; mapping.alpha_bal, alpha_del and background_rebuild do not apply). "
                      "bench_ikd_tree compares the three."},
      [](auto& c) -> auto& { return c.odometry.map.structure; });
  add(
      {.path = "mapping.mode",
       .description =
           "What the map is for: odometry (it starts empty at the first scan, the world frame at "
           "the start pose), localization (a prior map, mapping.prior_map, kept fixed: the pose "
           "is in its frame) or mapping_on_prior (the prior map extended by the scans)."},
      [](auto& c) -> auto& { return c.odometry.map.mode; });
  add(
      {.path = "mapping.prior_map",
       .description = "localization / mapping_on_prior: the prior map file (liod's map file, as "
                      "liod-replay --save-map writes it, or any PCD); a path."},
      [](auto& c) -> auto& { return c.odometry.map.prior_map; });
  add(
      {.path = "mapping.prior_tile_radius",
       .unit = "m",
       .description = "localization / mapping_on_prior: the prior map's tiles within this of the "
                      "sensor are kept loaded (the rest stays on disk).",
       .lower = gt(0.0),
       .upper = le(10000.0)},
      [](auto& c) -> auto& { return c.odometry.map.prior_tile_radius; });
  add(
      {.path = "mapping.save_map",
       .description = "Where the daemon saves its map (liod's map file, written atomically); "
                      "empty: map.pcd in the service's state directory ($STATE_DIRECTORY) under "
                      "systemd, else nowhere. A path."},
      [](auto& c) -> auto& { return c.odometry.map.save_map; });
  add(
      {.path = "mapping.save_on_exit",
       .description = "The daemon saves its map there when it stops cleanly (not in "
                      "localization, whose prior map is unchanged); with mapping_on_prior the "
                      "prior map's tiles not loaded are kept in the file."},
      [](auto& c) -> auto& { return c.odometry.map.save_on_exit; });
  add(
      {.path = "mapping.keep_trimmed",
       .description = "Odometry and mapping_on_prior: the points the moving local map "
                      "(mapping.cube_side_length) "
                      "trims are kept in memory (12 bytes each: 1.7 MB per km of a street at "
                      "filter_size_map 0.5), so that a saved map (mapping.save_map, liod-replay "
                      "--save-map) holds the whole run; false saves the local map only."},
      [](auto& c) -> auto& { return c.odometry.map.keep_trimmed; });
  add(
      {.path = "mapping.save_interval",
       .unit = "s",
       .description = "The daemon also saves its map there every this many seconds while it runs "
                      "(as on SIGUSR2: copied between two scans, written by a thread of its own, "
                      "atomically); 0: only on SIGUSR2 and at a clean stop.",
       .lower = ge(0.0),
       .upper = le(86400.0)},
      [](auto& c) -> auto& { return c.odometry.map.save_interval; });
  add(
      {.path = "mapping.initial_position",
       .unit = "m",
       .description = "localization / mapping_on_prior: the IMU's start position in the prior "
                      "map's frame.",
       .lower = ge(-1e6),
       .upper = le(1e6)},
      [](auto& c) -> auto& { return c.odometry.map.initial_position; });
  add(
      {.path = "mapping.initial_yaw",
       .unit = "deg",
       .description = "localization / mapping_on_prior: the IMU's start yaw about the prior "
                      "map's z axis (roll and pitch come from gravity).",
       .lower = ge(-360.0),
       .upper = le(360.0)},
      [](auto& c) -> auto& { return c.odometry.map.initial_yaw; });
  add(
      {.path = "mapping.relocalize",
       .description = "localization / mapping_on_prior: find the pose on the prior map (a "
                      "coarse-to-fine search, then ICP) at the start around "
                      "mapping.initial_position, after a re-initialisation, when tracking is lost "
                      "and when /initialpose arrives; false trusts the initial pose."},
      [](auto& c) -> auto& { return c.odometry.map.relocalize; });
  add(
      {.path = "mapping.relocalize_radius",
       .unit = "m",
       .description = "The relocalisation's search radius around its guess (the initial "
                      "position, the last pose); 0 searches the whole loaded map.",
       .lower = ge(0.0),
       .upper = le(150.0)},
      [](auto& c) -> auto& { return c.odometry.map.relocalize_radius; });
  add(
      {.path = "mapping.relocalize_yaw_radius",
       .unit = "deg",
       .description = "The yaw the relocalisation searches around its guess's (mapping.initial_"
                      "yaw, the last yaw); 180: any yaw.",
       .lower = gt(0.0),
       .upper = le(180.0)},
      [](auto& c) -> auto& { return c.odometry.map.relocalize_yaw_radius; });
  add(
      {.path = "mapping.min_match_fraction",
       .description = "On a prior map, a scan whose fraction of points matched to the map's "
                      "planes is below this is poor; mapping.lost_scans poor scans in a row: "
                      "lost, relocalise.",
       .lower = ge(0.0),
       .upper = le(1.0)},
      [](auto& c) -> auto& { return c.odometry.map.min_match_fraction; });
  add(
      {.path = "mapping.lost_scans",
       .description = "On a prior map, this many poor scans in a row (mapping.min_match_fraction) "
                      "mean lost: the pose is searched again around the last one.",
       .lower = ge(1),
       .upper = le(1000)},
      [](auto& c) -> auto& { return c.odometry.map.lost_scans; });
  add(
      {.path = "mapping.voxel_map_side",
       .unit = "m",
       .description = "voxel_hash: the side of a hash voxel, a whole multiple (1 to 6) of "
                      "mapping.filter_size_map.",
       .lower = gt(0.0),
       .upper = le(60.0)},
      [](auto& c) -> auto& { return c.odometry.map.voxel_map_side; });
  add(
      {.path = "mapping.voxel_map_neighbors",
       .description = "voxel_hash: the voxels a k-NN searches: 7 (the voxel and its faces), 19 "
                      "(and its edges), 27 (the whole 3x3x3 block: exact within one voxel side).",
       .lower = ge(7),
       .upper = le(27)},
      [](auto& c) -> auto& { return c.odometry.map.voxel_map_neighbors; });
  add(
      {.path = "mapping.filter_size_map",
       .unit = "m",
       .description = "Side of the on-tree downsampling box of the map.",
       .lower = gt(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.map.filter_size_map; });
  add(
      {.path = "mapping.cube_side_length",
       .unit = "m",
       .description = "Side of the local map cube kept around the sensor.",
       .lower = gt(0.0),
       .upper = le(100000.0)},
      [](auto& c) -> auto& { return c.odometry.map.cube_side_length; });
  add(
      {.path = "mapping.det_range",
       .unit = "m",
       .description = "The map cube moves when the sensor gets this close to one of its faces.",
       .lower = gt(0.0),
       .upper = le(10000.0)},
      [](auto& c) -> auto& { return c.odometry.map.det_range; });
  add(
      {.path = "mapping.alpha_bal",
       .description = "ikd-Tree size-balance criterion (alpha_bal, ikd-Tree paper Eq. 1).",
       .lower = ge(0.5),
       .upper = lt(1.0)},
      [](auto& c) -> auto& { return c.odometry.map.alpha_bal; });
  add(
      {.path = "mapping.alpha_del",
       .description = "ikd-Tree deleted-fraction criterion (alpha_del, ikd-Tree paper Eq. 2).",
       .lower = gt(0.0),
       .upper = lt(1.0)},
      [](auto& c) -> auto& { return c.odometry.map.alpha_del; });
  add(
      {.path = "mapping.insert_min_translation",
       .unit = "m",
       .description = "A scan enters the map only once the sensor moved this far (or turned "
                      "insert_min_rotation) since the last scan that did; 0: every scan. At rest "
                      "the map then stays fixed and the pose cannot walk with it.",
       .lower = ge(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.map.insert_min_translation; });
  add(
      {.path = "mapping.insert_min_rotation",
       .unit = "deg",
       .description = "See insert_min_translation: the turn that also lets a scan into the map.",
       .lower = ge(0.0),
       .upper = le(180.0)},
      [](auto& c) -> auto& { return c.odometry.map.insert_min_rotation; });
  add(
      {.path = "mapping.insert_max_residual",
       .unit = "m",
       .description = "A point of an inserted scan stays out of the map when its residual after "
                      "the update exceeds this although its map neighbours (within 2 * "
                      "filter_size_map) form a plane: it lies off a surface the map already has "
                      "(a moving object in front of it). Points without such a plane (new "
                      "geometry) enter as before; 0: every point enters.",
       .lower = ge(0.0),
       .upper = le(100.0)},
      [](auto& c) -> auto& { return c.odometry.map.insert_max_residual; });
  add(
      {.path = "mapping.carve_misses",
       .description = "Free-space carving: a map point that this many scans see through (it lies "
                      "more than carve_margin in front of every return around its direction) is "
                      "deleted from the map; a scan that sees it forgets its count. 0: off.",
       .lower = ge(0),
       .upper = le(255)},
      [](auto& c) -> auto& { return c.odometry.map.carve_misses; });
  add(
      {.path = "mapping.carve_range",
       .unit = "m",
       .description = "Free-space carving tests the map points within this of the sensor.",
       .lower = gt(0.0),
       .upper = le(1000.0)},
      [](auto& c) -> auto& { return c.odometry.map.carve_range; });
  add(
      {.path = "mapping.carve_margin",
       .unit = "m",
       .description = "A map point counts as seen through when it lies more than this in front of "
                      "the nearest return of its 3x3 range-image neighbourhood.",
       .lower = gt(0.0),
       .upper = le(100.0)},
      [](auto& c) -> auto& { return c.odometry.map.carve_margin; });
  add(
      {.path = "mapping.carve_bin_deg",
       .unit = "deg",
       .description = "Bin of the range image free-space carving compares map points with "
                      "(azimuth and elevation); about the sensor's vertical beam spacing or more.",
       .lower = ge(0.1),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.map.carve_bin_deg; });
  add(
      {.path = "mapping.background_rebuild",
       .description = "Rebuild large ikd-Tree subtrees in a second thread (off: deterministic)."},
      [](auto& c) -> auto& { return c.odometry.map.background_rebuild; });
  add(
      {.path = "mapping.deterministic_rebuild",
       .description = "Swap background rebuilds in at fixed points (the start of a scan's map "
                      "insert), so that results do not depend on thread timing (liod-replay "
                      "always does)."},
      [](auto& c) -> auto& { return c.odometry.map.deterministic_rebuild; });
  registry.add_constraint({.keys = {"mapping.det_range", "mapping.cube_side_length"},
                           // The cube moves when the sensor is within 1.5 det_range of a face
                           // (FAST-LIO2), so it must be wider than twice that.
                           .requirement = "mapping.cube_side_length > 3 * mapping.det_range",
                           .holds = [](const LiodConfig& c) {
                             return c.odometry.map.cube_side_length >
                                    3.0 * c.odometry.map.det_range;
                           }});

  // ---- update: the iterated error-state Kalman filter update.
  registry.add_section("update",
                       "The iterated (IEKF) update: iterations, convergence, point-to-plane "
                       "residuals (FAST-LIO2 max_iteration).");
  add(
      {.path = "update.max_iteration",
       .description = "Maximum IEKF iterations per scan.",
       .lower = ge(1),
       .upper = le(100)},
      [](auto& c) -> auto& { return c.odometry.update.max_iteration; });
  add(
      {.path = "update.convergence_rot",
       .unit = "rad",
       .description = "Iterations stop when the rotation step is below this ...",
       .lower = gt(0.0),
       .upper = le(1.0)},
      [](auto& c) -> auto& { return c.odometry.update.convergence_rot; });
  add(
      {.path = "update.convergence_pos",
       .unit = "m",
       .description = "... and the position step is below this.",
       .lower = gt(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.update.convergence_pos; });
  add(
      {.path = "update.knn",
       .description = "Map points per plane fit (nearest neighbours of a scan point).",
       .lower = ge(3),
       .upper = le(50)},
      [](auto& c) -> auto& { return c.odometry.update.knn; });
  add(
      {.path = "update.plane_thickness",
       .unit = "m",
       .description = "Largest point-to-fitted-plane distance for the fit to count as a plane.",
       .lower = gt(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.update.plane_thickness; });
  add(
      {.path = "update.max_neighbor_distance",
       .unit = "m",
       .description = "Farthest allowed neighbour of a plane fit.",
       .lower = gt(0.0),
       .upper = le(100.0)},
      [](auto& c) -> auto& { return c.odometry.update.max_neighbor_distance; });
  add(
      {.path = "update.lidar_meas_cov",
       .unit = "m^2",
       .description = "Variance of one point-to-plane residual.",
       .lower = gt(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.update.lidar_meas_cov; });
  add(
      {.path = "update.degenerate_min_info",
       .unit = "1/m^2",
       .description = "Scans whose smallest position information is below this are degenerate.",
       .lower = gt(0.0),
       .upper = le(1e12)},
      [](auto& c) -> auto& { return c.odometry.update.degenerate_min_info; });
  add(
      {.path = "update.robust_scale",
       .unit = "m",
       .description = "Robust (Cauchy) weighting of the point-to-plane residuals: a residual r "
                      "counts with weight 1 / (1 + (r / robust_scale)^2), so points off the "
                      "map's planes (moving objects) pull the pose less. 0: unweighted.",
       .lower = ge(0.0),
       .upper = le(100.0)},
      [](auto& c) -> auto& { return c.odometry.update.robust_scale; });
  add(
      {.path = "update.zero_velocity",
       .description = "Zero-velocity updates: a tightly coupled sweep whose IMU says at rest "
                      "(the zero_velocity_* limits below) while the filter's speed is below "
                      "zero_velocity_speed_max is taken as a measurement v = 0, so that a stop "
                      "pins the velocity and the accelerometer bias where the LiDAR leaves a "
                      "direction weak (tunnels, corridors)."},
      [](auto& c) -> auto& { return c.odometry.update.zero_velocity; });
  add(
      {.path = "update.zero_velocity_gyro_max",
       .unit = "rad/s",
       .description = "At rest: the sweep's mean bias-corrected angular rate is below this.",
       .lower = gt(0.0),
       .upper = le(1.0)},
      [](auto& c) -> auto& { return c.odometry.update.zero_velocity_gyro_max; });
  add(
      {.path = "update.zero_velocity_accel_std",
       .unit = "m/s^2",
       .description = "At rest: every accelerometer axis' standard deviation over the sweep is "
                      "below this (vibration of a running engine counts as motion above it).",
       .lower = gt(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.update.zero_velocity_accel_std; });
  add(
      {.path = "update.zero_velocity_accel_max",
       .unit = "m/s^2",
       .description = "At rest: the sweep's mean gravity-compensated acceleration (with the "
                      "filter's attitude, bias and gravity) is below this.",
       .lower = gt(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.update.zero_velocity_accel_max; });
  add(
      {.path = "update.zero_velocity_speed_max",
       .unit = "m/s",
       .description = "At rest: the filter's speed after the LiDAR update is below this (an IMU "
                      "cannot tell smooth cruising from rest; the filter's velocity can).",
       .lower = gt(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.update.zero_velocity_speed_max; });
  add(
      {.path = "update.zero_velocity_std",
       .unit = "m/s",
       .description = "Standard deviation of the zero-velocity measurement, per axis.",
       .lower = gt(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.update.zero_velocity_std; });
  add(
      {.path = "update.num_threads",
       .description = "Threads evaluating residuals (1 = single core).",
       .lower = ge(1),
       .upper = le(256)},
      [](auto& c) -> auto& { return c.odometry.update.num_threads; });

  // ---- init: static initialisation from the first IMU samples.
  registry.add_section("init",
                       "Initialisation from the first IMU samples (gravity direction, gyro bias) "
                       "and the initial covariance.");
  add(
      {.path = "init.window",
       .unit = "s",
       .description = "IMU data collected before initialising.",
       .lower = gt(0.0),
       .upper = le(60.0)},
      [](auto& c) -> auto& { return c.odometry.init.window; });
  add(
      {.path = "init.static_gyro_std",
       .unit = "rad/s",
       .description = "The window counts as static if the gyroscope std is below this ...",
       .lower = gt(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.init.static_gyro_std; });
  add(
      {.path = "init.static_acc_std",
       .unit = "m/s^2",
       .description = "... and the accelerometer std is below this.",
       .lower = gt(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.init.static_acc_std; });
  add(
      {.path = "init.init_pos_std",
       .unit = "m",
       .description = "Initial position std (0: the odometry frame origin is the start).",
       .lower = ge(0.0),
       .upper = le(1000.0)},
      [](auto& c) -> auto& { return c.odometry.init.init_pos_std; });
  add(
      {.path = "init.init_bias_gyr_std",
       .unit = "rad/s",
       .description = "Initial gyroscope bias std.",
       .lower = ge(0.0),
       .upper = le(1.0)},
      [](auto& c) -> auto& { return c.odometry.init.init_bias_gyr_std; });
  add(
      {.path = "init.init_bias_acc_std",
       .unit = "m/s^2",
       .description = "Initial accelerometer bias std.",
       .lower = ge(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.odometry.init.init_bias_acc_std; });
}

}  // namespace liod::config
