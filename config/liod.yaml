# liod configuration: every key liod knows, with its default value.
#
# Usage: liod --config config/liod.yaml [--set key.path=value ...]
#   A key's full name is its dotted path (mapping.acc_cov). Keys left out take their defaults;
#   unknown keys, wrong types, out-of-range values and non-rotation matrices are errors. --set
#   values are YAML: --set mapping.extrinsic_T=[0.1,0,0.2] --set update.max_iteration=3
#
# Above each key: its description; "unit: <unit> | default: <default>" (unit "-": dimensionless);
# the allowed values. Doubles may be written as integers (1 == 1.0); booleans are true / false.
#
# Porting from FAST-LIO2: the same names mean the same thing in the same units. FAST-LIO2's
# top-level point_filter_num / filter_size_surf live in preprocess:, filter_size_map and
# cube_side_length in mapping:, max_iteration in update:. extrinsic_T is t_imu_lidar
# (FAST-LIO2's "LiDAR position in the IMU frame"), extrinsic_R is R_imu_lidar, row-major.
# FAST-LIO2's common.time_offset_lidar_to_imu is mapping.time_offset with the sign flipped. liod
# also reads a FAST-LIO2 file as it is (warning for each key it ignores), and
# `liod-config import FAST_LIO.yaml -o liod.yaml` writes the liod equivalent: config/FASTLIO.md.
#
# Sections:
#   preprocess  what happens to a sweep before the filter sees it
#   mapping     IMU noise and gravity, LiDAR-IMU extrinsic and time offset, the local map
#   update      the iterated Kalman filter update and its point-to-plane residuals
#   init        static initialisation from the first IMU samples
#   lidar       the LiDAR model, its calibration / metadata file, UDP ports and addresses
#   imu         the IMU source (the LiDAR's built-in IMU, Xsens over USB or serial, CAN)
#   publish     DDS topics, frame ids, QoS and the stamp source of the ROS 2 messages
#   frames      the IMU's mounting on the robot's base frame (REP-105 odometry, /tf_static)
#   runtime     ring sizes, CPU pinning, real-time priority, watchdog, input time-outs and gaps

# Point preprocessing before the filter (FAST-LIO2 preprocess.* and point_filter_num /
# filter_size_surf).
preprocess:
  # Points closer than this to the LiDAR are dropped (vehicle, operator).
  # unit: m | default: 0.5
  # allowed: 0 <= value <= 100 [m]
  blind: 0.5

  # Points farther than this from the LiDAR are dropped.
  # unit: m | default: 150
  # allowed: 0 < value <= 10000 [m]
  max_range: 150

  # Keep every n-th point of a sweep (1 = all points); 0 = from preprocess.target_points, so that
  # one default fits every sensor.
  # unit: - | default: 0
  # allowed: an integer 0 <= value <= 1000
  point_filter_num: 0

  # With point_filter_num 0: keep every n-th point, n = round(points in the sweep / this), at
  # least 1 (32000: every 2nd point of an OS1-64 1024x10, all of a VLP-16, every 8th of an OS1-128
  # 2048x10).
  # unit: points | default: 32000
  # allowed: an integer 1000 <= value <= 10000000
  target_points: 32000

  # Voxel side for downsampling each scan before matching.
  # unit: m | default: 0.5
  # allowed: 0 < value <= 10 [m]
  filter_size_surf: 0.5

# IMU noise, gravity, LiDAR-IMU extrinsic and time offset, the local map (FAST-LIO2 mapping.*,
# cube_side_length, filter_size_map; ikd-Tree).
mapping:
  # Accelerometer noise variance of one sample (applied as Q dt^2 per step).
  # unit: (m/s^2)^2 | default: 0.1
  # allowed: 0 < value <= 100 [(m/s^2)^2]
  acc_cov: 0.1

  # Gyroscope noise variance of one sample (applied as Q dt^2 per step).
  # unit: (rad/s)^2 | default: 0.1
  # allowed: 0 < value <= 100 [(rad/s)^2]
  gyr_cov: 0.1

  # Accelerometer bias random walk: b += N(0, b_acc_cov dt^2) per step.
  # unit: (m/s^3)^2 | default: 1.0e-04
  # allowed: 0 < value <= 1 [(m/s^3)^2]
  b_acc_cov: 1.0e-04

  # Gyroscope bias random walk: b += N(0, b_gyr_cov dt^2) per step.
  # unit: (rad/s^2)^2 | default: 1.0e-04
  # allowed: 0 < value <= 1 [(rad/s^2)^2]
  b_gyr_cov: 1.0e-04

  # Noise variances of samples the driver flagged as saturated are scaled by this.
  # unit: - | default: 100
  # allowed: 1 <= value <= 1000000
  saturated_noise_scale: 100

  # LiDAR-only odometry (runtime.imu_fallback): white linear-acceleration noise of the
  # constant-velocity prediction (velocity variance + std^2 dt).
  # unit: m/s^2/sqrt(Hz) | default: 2
  # allowed: 0 < value <= 1000 [m/s^2/sqrt(Hz)]
  lidar_only_accel_std: 2

  # LiDAR-only odometry: white angular-acceleration noise of the constant-rate prediction
  # (rotation variance + std^2 dt^3 / 3).
  # unit: rad/s^2/sqrt(Hz) | default: 10
  # allowed: 0 < value <= 10000 [rad/s^2/sqrt(Hz)]
  lidar_only_angular_accel_std: 10

  # Local gravity magnitude.
  # unit: m/s^2 | default: 9.80665
  # allowed: 9 <= value <= 10.5 [m/s^2]
  gravity: 9.80665

  # t_imu_lidar: the LiDAR origin in the IMU frame.
  # unit: m | default: [0, 0, 0]
  # allowed: [x, y, z] with each -10 <= value <= 10 [m]
  extrinsic_T: [0, 0, 0]

  # R_imu_lidar, row-major: maps LiDAR-frame vectors into the IMU frame.
  # unit: - | default: [1, 0, 0, 0, 1, 0, 0, 0, 1]
  # allowed: 9 numbers (3x3 row-major) forming a rotation: orthonormal, det +1 (tolerance 1e-06)
  extrinsic_R: [1, 0, 0,
                0, 1, 0,
                0, 0, 1]

  # Estimate the LiDAR-IMU extrinsic online (starting from the values above).
  # unit: - | default: false
  # allowed: true or false
  extrinsic_est_en: false

  # LiDAR clock minus IMU clock, initial value.
  # unit: s | default: 0
  # allowed: -1 <= value <= 1 [s]
  time_offset: 0

  # Estimate the LiDAR-IMU time offset online, from mapping.time_offset (prior 1-sigma 20 ms, kept
  # within +-0.5 s of it): the rotation each scan registration adds to the gyro prediction,
  # regressed on the angular-rate change over the scan interval (robust fit over the last 600
  # scans). Converges where the rate changes (walking, handheld, turning; a VLP-16 walk with a CAN
  # IMU 15 ms late: within 1 ms after 10 s); on a gentle drive it moves slowly, with a std to
  # match. For host-stamped IMUs (CAN, serial), whose receive latency is unknown; a LiDAR's
  # built-in IMU shares its clock.
  # unit: - | default: false
  # allowed: true or false
  time_offset_est_en: false

  # The map's structure: ikd_tree (the incremental k-d tree, FAST-LIO2's), voxel_hash (an
  # iVox-style voxel-hash map: points in hashed voxels of mapping.voxel_map_side, a k-NN searches
  # the query's voxel and its neighbours, approximate beyond them) or bucket_kd_tree (a k-d tree
  # whose leaves hold up to 16 points each, exact like ikd_tree, rebuilt inline;
  # mapping.alpha_bal, alpha_del and background_rebuild do not apply). bench_ikd_tree compares
  # the three.
  # unit: - | default: ikd_tree
  # allowed: one of: ikd_tree, voxel_hash, bucket_kd_tree
  map_structure: ikd_tree

  # What the map is for: odometry (it starts empty at the first scan, the world frame at the start
  # pose), localization (a prior map, mapping.prior_map, kept fixed: the pose is in its frame) or
  # mapping_on_prior (the prior map extended by the scans).
  # unit: - | default: odometry
  # allowed: one of: odometry, localization, mapping_on_prior
  mode: odometry

  # localization / mapping_on_prior: the prior map file (liod's map file, as liod-replay
  # --save-map writes it, or any PCD); a path.
  # unit: - | default: ""
  # allowed: a string
  prior_map: ""

  # localization / mapping_on_prior: the prior map's tiles within this of the sensor are kept
  # loaded (the rest stays on disk).
  # unit: m | default: 150
  # allowed: 0 < value <= 10000 [m]
  prior_tile_radius: 150

  # Where the daemon saves its map (liod's map file, written atomically); empty: map.pcd in the
  # service's state directory ($STATE_DIRECTORY) under systemd, else nowhere. A path.
  # unit: - | default: ""
  # allowed: a string
  save_map: ""

  # The daemon saves its map there when it stops cleanly (not in localization, whose prior map is
  # unchanged); with mapping_on_prior the prior map's tiles not loaded are kept in the file.
  # unit: - | default: true
  # allowed: true or false
  save_on_exit: true

  # Odometry and mapping_on_prior: the points the moving local map (mapping.cube_side_length)
  # trims are kept in memory (12 bytes each: 1.7 MB per km of a street at filter_size_map 0.5), so
  # that a saved map (mapping.save_map, liod-replay --save-map) holds the whole run; false saves
  # the local map only.
  # unit: - | default: true
  # allowed: true or false
  keep_trimmed: true

  # The daemon also saves its map there every this many seconds while it runs (as on SIGUSR2:
  # copied between two scans, written by a thread of its own, atomically); 0: only on SIGUSR2 and
  # at a clean stop.
  # unit: s | default: 0
  # allowed: 0 <= value <= 86400 [s]
  save_interval: 0

  # localization / mapping_on_prior: the IMU's start position in the prior map's frame.
  # unit: m | default: [0, 0, 0]
  # allowed: [x, y, z] with each -1e+06 <= value <= 1e+06 [m]
  initial_position: [0, 0, 0]

  # localization / mapping_on_prior: the IMU's start yaw about the prior map's z axis (roll and
  # pitch come from gravity).
  # unit: deg | default: 0
  # allowed: -360 <= value <= 360 [deg]
  initial_yaw: 0

  # localization / mapping_on_prior: find the pose on the prior map (a coarse-to-fine search,
  # then ICP) at the start around mapping.initial_position, after a re-initialisation, when
  # tracking is lost and when /initialpose arrives; false trusts the initial pose.
  # unit: - | default: true
  # allowed: true or false
  relocalize: true

  # The relocalisation's search radius around its guess (the initial position, the last pose); 0
  # searches the whole loaded map.
  # unit: m | default: 10
  # allowed: 0 <= value <= 150 [m]
  relocalize_radius: 10

  # The yaw the relocalisation searches around its guess's (mapping.initial_yaw, the last yaw);
  # 180: any yaw.
  # unit: deg | default: 180
  # allowed: 0 < value <= 180 [deg]
  relocalize_yaw_radius: 180

  # On a prior map, a scan whose fraction of points matched to the map's planes is below this is
  # poor; mapping.lost_scans poor scans in a row: lost, relocalise.
  # unit: - | default: 0.3
  # allowed: 0 <= value <= 1
  min_match_fraction: 0.3

  # On a prior map, this many poor scans in a row (mapping.min_match_fraction) mean lost: the pose
  # is searched again around the last one.
  # unit: - | default: 10
  # allowed: an integer 1 <= value <= 1000
  lost_scans: 10

  # voxel_hash: the side of a hash voxel, a whole multiple (1 to 6) of mapping.filter_size_map.
  # unit: m | default: 1
  # allowed: 0 < value <= 60 [m]
  voxel_map_side: 1

  # voxel_hash: the voxels a k-NN searches: 7 (the voxel and its faces), 19 (and its edges), 27
  # (the whole 3x3x3 block: exact within one voxel side).
  # unit: - | default: 19
  # allowed: an integer 7 <= value <= 27
  voxel_map_neighbors: 19

  # Side of the on-tree downsampling box of the map.
  # unit: m | default: 0.5
  # allowed: 0 < value <= 10 [m]
  filter_size_map: 0.5

  # Side of the local map cube kept around the sensor.
  # unit: m | default: 1000
  # allowed: 0 < value <= 100000 [m]
  cube_side_length: 1000

  # The map cube moves when the sensor gets this close to one of its faces.
  # unit: m | default: 100
  # allowed: 0 < value <= 10000 [m]
  det_range: 100

  # ikd-Tree size-balance criterion (alpha_bal, ikd-Tree paper Eq. 1).
  # unit: - | default: 0.6
  # allowed: 0.5 <= value < 1
  alpha_bal: 0.6

  # ikd-Tree deleted-fraction criterion (alpha_del, ikd-Tree paper Eq. 2).
  # unit: - | default: 0.5
  # allowed: 0 < value < 1
  alpha_del: 0.5

  # A scan enters the map only once the sensor moved this far (or turned insert_min_rotation)
  # since the last scan that did; 0: every scan. At rest the map then stays fixed and the pose
  # cannot walk with it.
  # unit: m | default: 0.05
  # allowed: 0 <= value <= 10 [m]
  insert_min_translation: 0.05

  # See insert_min_translation: the turn that also lets a scan into the map.
  # unit: deg | default: 1
  # allowed: 0 <= value <= 180 [deg]
  insert_min_rotation: 1

  # A point of an inserted scan stays out of the map when its residual after the update
  # exceeds this although its map neighbours (within 2 * filter_size_map) form a plane: it lies
  # off a surface the map already has (a moving object in front of it). Points without such a
  # plane (new geometry) enter as before; 0: every point enters.
  # unit: m | default: 0.3
  # allowed: 0 <= value <= 100 [m]
  insert_max_residual: 0.3

  # Free-space carving: a map point that this many scans see through (it lies more than
  # carve_margin in front of every return around its direction) is deleted from the map; a scan
  # that sees it forgets its count. 0: off.
  # unit: - | default: 5
  # allowed: an integer 0 <= value <= 255
  carve_misses: 5

  # Free-space carving tests the map points within this of the sensor.
  # unit: m | default: 30
  # allowed: 0 < value <= 1000 [m]
  carve_range: 30

  # A map point counts as seen through when it lies more than this in front of the nearest
  # return of its 3x3 range-image neighbourhood.
  # unit: m | default: 0.5
  # allowed: 0 < value <= 100 [m]
  carve_margin: 0.5

  # Bin of the range image free-space carving compares map points with (azimuth and
  # elevation); about the sensor's vertical beam spacing or more.
  # unit: deg | default: 1
  # allowed: 0.1 <= value <= 10 [deg]
  carve_bin_deg: 1

  # Rebuild large ikd-Tree subtrees in a second thread (off: deterministic).
  # unit: - | default: true
  # allowed: true or false
  background_rebuild: true

  # Swap background rebuilds in at fixed points (the start of a scan's map insert), so that results do not depend on thread timing (liod-replay always does).
  # unit: - | default: false
  # allowed: true or false
  deterministic_rebuild: false

# The iterated (IEKF) update: iterations, convergence, point-to-plane residuals (FAST-LIO2
# max_iteration).
update:
  # Maximum IEKF iterations per scan.
  # unit: - | default: 4
  # allowed: an integer 1 <= value <= 100
  max_iteration: 4

  # Iterations stop when the rotation step is below this ...
  # unit: rad | default: 0.001
  # allowed: 0 < value <= 1 [rad]
  convergence_rot: 0.001

  # ... and the position step is below this.
  # unit: m | default: 0.001
  # allowed: 0 < value <= 10 [m]
  convergence_pos: 0.001

  # Map points per plane fit (nearest neighbours of a scan point).
  # unit: - | default: 5
  # allowed: an integer 3 <= value <= 50
  knn: 5

  # Largest point-to-fitted-plane distance for the fit to count as a plane.
  # unit: m | default: 0.1
  # allowed: 0 < value <= 10 [m]
  plane_thickness: 0.1

  # Farthest allowed neighbour of a plane fit.
  # unit: m | default: 5
  # allowed: 0 < value <= 100 [m]
  max_neighbor_distance: 5

  # Variance of one point-to-plane residual.
  # unit: m^2 | default: 0.001
  # allowed: 0 < value <= 10 [m^2]
  lidar_meas_cov: 0.001

  # Scans whose smallest position information is below this are degenerate.
  # unit: 1/m^2 | default: 10000
  # allowed: 0 < value <= 1e+12 [1/m^2]
  degenerate_min_info: 10000

  # Robust (Cauchy) weighting of the point-to-plane residuals: a residual r counts with weight
  # 1 / (1 + (r / robust_scale)^2), so points off the map's planes (moving objects) pull the
  # pose less. 0: unweighted.
  # unit: m | default: 0.1
  # allowed: 0 <= value <= 100 [m]
  robust_scale: 0.1

  # Zero-velocity updates: a tightly coupled sweep whose IMU says at rest (the zero_velocity_*
  # limits below) while the filter's speed is below zero_velocity_speed_max is taken as a
  # measurement v = 0, so that a stop pins the velocity and the accelerometer bias where the LiDAR
  # leaves a direction weak (tunnels, corridors).
  # unit: - | default: true
  # allowed: true or false
  zero_velocity: true

  # At rest: the sweep's mean bias-corrected angular rate is below this.
  # unit: rad/s | default: 0.02
  # allowed: 0 < value <= 1 [rad/s]
  zero_velocity_gyro_max: 0.02

  # At rest: every accelerometer axis' standard deviation over the sweep is below this (vibration
  # of a running engine counts as motion above it).
  # unit: m/s^2 | default: 0.1
  # allowed: 0 < value <= 10 [m/s^2]
  zero_velocity_accel_std: 0.1

  # At rest: the sweep's mean gravity-compensated acceleration (with the filter's attitude, bias
  # and gravity) is below this.
  # unit: m/s^2 | default: 0.15
  # allowed: 0 < value <= 10 [m/s^2]
  zero_velocity_accel_max: 0.15

  # At rest: the filter's speed after the LiDAR update is below this (an IMU cannot tell smooth
  # cruising from rest; the filter's velocity can).
  # unit: m/s | default: 0.2
  # allowed: 0 < value <= 10 [m/s]
  zero_velocity_speed_max: 0.2

  # Standard deviation of the zero-velocity measurement, per axis.
  # unit: m/s | default: 0.01
  # allowed: 0 < value <= 10 [m/s]
  zero_velocity_std: 0.01

  # Threads evaluating residuals (1 = single core).
  # unit: - | default: 1
  # allowed: an integer 1 <= value <= 256
  num_threads: 1

# Initialisation from the first IMU samples (gravity direction, gyro bias) and the initial
# covariance.
init:
  # IMU data collected before initialising.
  # unit: s | default: 1
  # allowed: 0 < value <= 60 [s]
  window: 1

  # The window counts as static if the gyroscope std is below this ...
  # unit: rad/s | default: 0.02
  # allowed: 0 < value <= 10 [rad/s]
  static_gyro_std: 0.02

  # ... and the accelerometer std is below this.
  # unit: m/s^2 | default: 0.1
  # allowed: 0 < value <= 10 [m/s^2]
  static_acc_std: 0.1

  # Initial position std (0: the odometry frame origin is the start).
  # unit: m | default: 0
  # allowed: 0 <= value <= 1000 [m]
  init_pos_std: 0

  # Initial gyroscope bias std.
  # unit: rad/s | default: 0.01
  # allowed: 0 <= value <= 1 [rad/s]
  init_bias_gyr_std: 0.01

  # Initial accelerometer bias std.
  # unit: m/s^2 | default: 0.1
  # allowed: 0 <= value <= 10 [m/s^2]
  init_bias_acc_std: 0.1

# The LiDAR: model, calibration and UDP reception.
lidar:
  # Sensor model as the vendor writes it (OS1-64, OS0-128, VLP-16, VLP-32C, HDL-32E, PandarXT32,
  # Pandar64, Mid-360, ...; liod-decode --help lists them), or auto: an Ouster from lidar.metadata
  # (prod_line, pixels_per_column), a Velodyne / Hesai / Livox from its first packets (then
  # listening on lidar.port, default 2368); the log names the evidence. An explicit model is checked
  # against the metadata.
  # unit: - | default: auto
  # allowed: a string
  model: auto

  # Ouster: the sensor metadata JSON (from the sensor or ouster-cli); a path, relative paths from
  # the working directory.
  # unit: - | default: ""
  # allowed: a string
  metadata: ""

  # Velodyne / Hesai: calibration file (ros-drivers YAML / angle correction CSV); empty = the
  # model's built-in table.
  # unit: - | default: ""
  # allowed: a string
  calibration: ""

  # UDP port of the lidar data (0 = the vendor default: Ouster 7502, Velodyne / Hesai 2368,
  # Mid-360 56301).
  # unit: - | default: 0
  # allowed: an integer 0 <= value <= 65535
  port: 0

  # UDP port of the built-in IMU (0 = the vendor default: Ouster 7503, Mid-360 56401).
  # unit: - | default: 0
  # allowed: an integer 0 <= value <= 65535
  imu_port: 0

  # Local IPv4 address the UDP sockets bind to (0.0.0.0 = all interfaces).
  # unit: - | default: 0.0.0.0
  # allowed: a string
  bind_address: 0.0.0.0

  # Accept only datagrams sent from this IPv4 address, the sensor's (empty = any sender).
  # unit: - | default: ""
  # allowed: a string
  source_address: ""

  # Join this IPv4 multicast group (empty = unicast / broadcast).
  # unit: - | default: ""
  # allowed: a string
  multicast_group: ""

  # Socket receive buffer requested per socket (SO_RCVBUF).
  # unit: bytes | default: 8388608
  # allowed: an integer 65536 <= value <= 1073741824 [bytes]
  receive_buffer_bytes: 8388608

  # Let other sockets bind the UDP ports too (SO_REUSEADDR + SO_REUSEPORT). false: bound
  # exclusively, and liod refuses to start when another process holds a port; true: another
  # process can take the sensor's datagrams.
  # unit: - | default: false
  # allowed: true or false
  share_port: false

  # Ouster: take the LiDAR-IMU extrinsic from the metadata's imu_to_sensor_transform instead of
  # mapping.extrinsic_T / extrinsic_R.
  # unit: - | default: true
  # allowed: true or false
  extrinsic_from_metadata: true

# The IMU source.
imu:
  # Where IMU samples come from: the LiDAR's built-in IMU, an Xsens MTi over USB or a serial port,
  # or a CAN IMU through SocketCAN.
  # unit: - | default: lidar
  # allowed: one of: lidar, xsens_usb, xsens_serial, can
  source: lidar

  # xsens_serial: the serial device.
  # unit: - | default: /dev/ttyUSB0
  # allowed: a string
  device: /dev/ttyUSB0

  # xsens_serial: baud rate.
  # unit: baud | default: 921600
  # allowed: an integer -2147483648 <= value <= 2147483647 [baud]
  baud: 921600

  # Output rate requested from the device (Xsens: acceleration and rate of turn).
  # unit: Hz | default: 400
  # allowed: an integer 1 <= value <= 2000 [Hz]
  rate_hz: 400

  # can: the SocketCAN interface.
  # unit: - | default: can0
  # allowed: a string
  can_interface: can0

  # can: message set, SAE J1939 (PGN 61482 / 61485) or Xsens MTi-600 CAN.
  # unit: - | default: j1939
  # allowed: one of: j1939, xsens
  can_protocol: j1939

  # can, j1939: the IMU's J1939 source address.
  # unit: - | default: 128
  # allowed: an integer 0 <= value <= 253
  can_source_address: 128

  # R_imu_device, row-major: maps the IMU device's axes into liod's IMU frame (axis remapping for
  # a rotated mounting; applied to every sample, before the estimator; mapping.extrinsic_* and an
  # Ouster's metadata extrinsic are composed with it).
  # unit: - | default: [1, 0, 0, 0, 1, 0, 0, 0, 1]
  # allowed: 9 numbers (3x3 row-major) forming a rotation: orthonormal, det +1 (tolerance 1e-06)
  rotation: [1, 0, 0,
             0, 1, 0,
             0, 0, 1]

  # Gyroscope measurement range per axis (0 = unknown): a reading at 99 % of it or beyond is
  # treated as clipped (as a sample the driver flagged saturated: mapping.saturated_noise_scale,
  # the LiDAR carries it).
  # unit: rad/s | default: 0
  # allowed: 0 <= value <= 1000 [rad/s]
  gyro_range: 0

  # Accelerometer measurement range per axis (0 = unknown), as imu.gyro_range.
  # unit: m/s^2 | default: 0
  # allowed: 0 <= value <= 10000 [m/s^2]
  accel_range: 0

# DDS output as ROS 2 messages (a ROS 2 node subscribes with no bridge).
publish:
  # DDS domain; -1: ROS_DOMAIN_ID from the environment, else 0.
  # unit: - | default: -1
  # allowed: an integer -1 <= value <= 232
  domain_id: -1

  # Network interface for DDS, by name (eth0) or IPv4 address; empty: the one CYCLONEDDS_URI
  # selects, else the first up multicast interface.
  # unit: - | default: ""
  # allowed: a string
  dds_interface: ""

  # Multicast: auto = CYCLONEDDS_URI's or Cyclone's default, enabled, discovery (participant
  # discovery only), disabled (unicast, dds_peers).
  # unit: - | default: auto
  # allowed: one of: auto, enabled, discovery, disabled
  dds_multicast: auto

  # Unicast discovery peers, comma-separated addresses or host names.
  # unit: - | default: ""
  # allowed: a string
  dds_peers: ""

  # nav_msgs/Odometry at scan rate (DDS topic rt/<name>).
  # unit: - | default: /liod/odometry
  # allowed: a string
  odometry_topic: /liod/odometry

  # nav_msgs/Odometry propagated at every IMU sample.
  # unit: - | default: /liod/odometry_imu
  # allowed: a string
  imu_rate_topic: /liod/odometry_imu

  # tf2_msgs/TFMessage with odom_frame -> base_frame.
  # unit: - | default: /tf
  # allowed: a string
  tf_topic: /tf

  # sensor_msgs/PointCloud2 of the deskewed scan in odom_frame.
  # unit: - | default: /liod/cloud_registered
  # allowed: a string
  cloud_topic: /liod/cloud_registered

  # diagnostic_msgs/DiagnosticArray with liod's health.
  # unit: - | default: /diagnostics
  # allowed: a string
  diagnostics_topic: /diagnostics

  # Frame id of the odometry frame (header.frame_id).
  # unit: - | default: odom
  # allowed: a string
  odom_frame: odom

  # Frame id of the robot's base frame (child_frame_id of the odometry and tf; the IMU is mounted
  # on it by frames.imu_in_base).
  # unit: - | default: base_link
  # allowed: a string
  base_frame: base_link

  # Frame id of the IMU (tf_static child of base_frame).
  # unit: - | default: imu_link
  # allowed: a string
  imu_frame: imu_link

  # Frame id of the LiDAR (tf_static child of base_frame).
  # unit: - | default: lidar_link
  # allowed: a string
  lidar_frame: lidar_link

  # History depth of the reliable topics (KEEP_LAST).
  # unit: - | default: 10
  # allowed: an integer 1 <= value <= 1000
  qos_depth: 10

  # Publish the IMU-rate odometry.
  # unit: - | default: true
  # allowed: true or false
  imu_rate: true

  # Publish the transform on tf_topic.
  # unit: - | default: true
  # allowed: true or false
  tf: true

  # Publish the registered (deskewed, odom-frame) scan, best effort.
  # unit: - | default: false
  # allowed: true or false
  cloud: false

  # Publish base_frame -> imu_frame and base_frame -> lidar_frame once on tf_static_topic
  # (transient local: late joiners get it); false when the robot's URDF (robot_state_publisher)
  # already has these frames.
  # unit: - | default: true
  # allowed: true or false
  tf_static: true

  # tf2_msgs/TFMessage with the static transforms.
  # unit: - | default: /tf_static
  # allowed: a string
  tf_static_topic: /tf_static

  # Publish the trajectory of the base frame as nav_msgs/Path in odom_frame at every scan
  # (FAST-LIO2's path_en); cleared at a re-initialisation.
  # unit: - | default: false
  # allowed: true or false
  path: false

  # nav_msgs/Path topic.
  # unit: - | default: /liod/path
  # allowed: a string
  path_topic: /liod/path

  # The path keeps its latest poses, at most this many (oldest dropped).
  # unit: - | default: 2000
  # allowed: an integer 1 <= value <= 100000
  path_max_poses: 2000

  # A scan's pose joins the path when it is at least this far from the last pose kept (0: every
  # scan's pose).
  # unit: m | default: 0
  # allowed: 0 <= value <= 100 [m]
  path_min_distance: 0

  # Publish the registered scan also in base_frame at the scan's end (FAST-LIO2's
  # scan_bodyframe_pub_en, which uses the IMU frame), best effort.
  # unit: - | default: false
  # allowed: true or false
  cloud_body: false

  # sensor_msgs/PointCloud2 of the registered scan in base_frame.
  # unit: - | default: /liod/cloud_body
  # allowed: a string
  cloud_body_topic: /liod/cloud_body

  # On a prior map (mapping.mode localization / mapping_on_prior): the map's frame id, tf parent
  # of odom_frame (map -> odom, REP-105) and frame of map_pose_topic.
  # unit: - | default: map
  # allowed: a string
  map_frame: map

  # On a prior map: geometry_msgs/PoseWithCovarianceStamped of the base's pose in map_frame, with
  # every scan's odometry.
  # unit: - | default: /liod/map_pose
  # allowed: a string
  map_pose_topic: /liod/map_pose

  # On a prior map: read pose guesses (geometry_msgs/PoseWithCovarianceStamped of the base in
  # map_frame, as RViz's 2D Pose Estimate sends them) from initial_pose_topic and relocalise around
  # each.
  # unit: - | default: true
  # allowed: true or false
  initial_pose: true

  # The pose guesses' topic (publish.initial_pose).
  # unit: - | default: /initialpose
  # allowed: a string
  initial_pose_topic: /initialpose

  # Period of the diagnostics messages.
  # unit: s | default: 1
  # allowed: 0.1 <= value <= 60 [s]
  diagnostics_period: 1

  # Message stamps: host = the sensor clock mapped to the host clock (what other ROS nodes compare
  # against), sensor = the sensor's own clock.
  # unit: - | default: host
  # allowed: one of: host, sensor
  stamp_source: host

  # Position sigma the published pose covariance adds per metre travelled (the odometry's drift;
  # the filter's own covariance is relative to its map). Set it to your measured relative error
  # (liod-eval rpe_trans_pct / 100).
  # unit: m/m | default: 0.003
  # allowed: 0 <= value <= 1 [m/m]
  drift_translation: 0.003

  # Yaw sigma the published pose covariance adds per metre travelled (liod-eval
  # rpe_rot_deg_per_m); roll and pitch do not drift.
  # unit: deg/m | default: 0.003
  # allowed: 0 <= value <= 10 [deg/m]
  drift_yaw: 0.003

# The robot's frames (REP-105): the IMU's mounting on publish.base_frame. The odometry and tf are
# the base's; odom is the base's pose at start-up, z up, yaw 0.
frames:
  imu_in_base:
    # t_base_imu: the IMU origin in the base frame.
    # unit: m | default: [0, 0, 0]
    # allowed: [x, y, z] with each -100 <= value <= 100 [m]
    translation: [0, 0, 0]

    # R_base_imu, row-major: maps IMU-frame vectors into the base frame.
    # unit: - | default: [1, 0, 0, 0, 1, 0, 0, 0, 1]
    # allowed: 9 numbers (3x3 row-major) forming a rotation: orthonormal, det +1 (tolerance 1e-06)
    rotation: [1, 0, 0,
               0, 1, 0,
               0, 0, 1]

# Threads, buffers and real-time settings of the daemon.
runtime:
  # Sweeps buffered between the LiDAR thread and the estimator (oldest dropped and counted when
  # full).
  # unit: - | default: 4
  # allowed: an integer 2 <= value <= 64
  lidar_ring_capacity: 4

  # IMU samples buffered between the IMU source and the estimator.
  # unit: - | default: 4096
  # allowed: an integer 64 <= value <= 1048576
  imu_ring_capacity: 4096

  # Estimator results buffered for the publisher.
  # unit: - | default: 64
  # allowed: an integer 4 <= value <= 65536
  result_ring_capacity: 64

  # Pin the estimator thread to this CPU (-1 = no pinning).
  # unit: - | default: -1
  # allowed: an integer -1 <= value <= 1023
  estimator_cpu: -1

  # SCHED_FIFO priority of the estimator and LiDAR threads; the IMU and publisher threads get one
  # more, so a high-rate pose preempts a scan update (0 = normal scheduling; needs CAP_SYS_NICE).
  # unit: - | default: 0
  # allowed: an integer 0 <= value <= 99
  realtime_priority: 0

  # Lock all current and future memory (mlockall; needs CAP_IPC_LOCK or a large enough
  # LimitMEMLOCK).
  # unit: - | default: false
  # allowed: true or false
  mlockall: false

  # No estimator progress for this long withholds the systemd watchdog ping (progress: it processed
  # data, or it loops waiting with nothing queued; a sensor outage alone does not withhold it).
  # unit: s | default: 2
  # allowed: 0 < value <= 600 [s]
  watchdog_stall: 2

  # No data from a device for this long is reported as an input failure.
  # unit: s | default: 5
  # allowed: 0 < value <= 600 [s]
  input_timeout: 5

  # A longer step between consecutive IMU samples (sensor time) re-initialises the estimator when
  # runtime.imu_fallback is off or before it is initialised: the state cannot be propagated across
  # it (counted and named on /diagnostics).
  # unit: s | default: 0.5
  # allowed: 0 < value <= 60 [s]
  imu_gap: 0.5

  # When the IMU stops (runtime.imu_timeout), saturates or turns implausible, go on with
  # LiDAR-only odometry (constant-velocity prediction and deskew, the same map) instead of
  # re-initialising after runtime.imu_gap; tight coupling resumes without a reset when the IMU is
  # back (mode on /diagnostics). Off: an IMU gap re-initialises. A LiDAR gap longer than
  # runtime.lidar_gap and a sensor clock jump still re-initialise.
  # unit: - | default: true
  # allowed: true or false
  imu_fallback: true

  # With runtime.imu_fallback: a sweep the IMU has not reached once the LiDAR is this much further
  # (sensor time) goes on LiDAR-only, and a longer step between IMU samples starts the IMU stream
  # afresh.
  # unit: s | default: 0.2
  # allowed: 0 < value <= 10 [s]
  imu_timeout: 0.2

  # Lost: when every scan over this much sensor time is skipped because too few of its points
  # match a plane of the map (the estimate left the map), the estimator re-initialises (a new
  # odometry frame; counted as lost and named on /diagnostics) instead of skipping scans for ever.
  # 0: never.
  # unit: s | default: 1
  # allowed: 0 <= value <= 600 [s]
  lost_timeout: 1

  # A LiDAR gap (sensor time between consecutive sweeps) up to this long is bridged by IMU
  # propagation; a longer one re-initialises the estimator.
  # unit: s | default: 3
  # allowed: 0 < value <= 60 [s]
  lidar_gap: 3

  # Latency budget for IMU data: a sweep still waiting for IMU data to cover its end when the
  # newest sweep ends this much later (sensor time) is given up, counted with its reason on
  # /diagnostics (an ERROR while it happens). An IMU stream that lags the LiDAR by less costs
  # latency, not scans.
  # unit: s | default: 1
  # allowed: 0 < value <= 10 [s]
  imu_wait: 1
