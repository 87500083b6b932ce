/// @file app_keys.cpp
/// Keys of the sections lidar, imu, publish and runtime (LiodConfig's non-estimator parts); most
/// publish keys bind onto the publisher's own settings (publish::PublisherConfig).

#include <optional>
#include <string>

#include "liod/config/registry.hpp"

namespace liod::config {
namespace {

// A ROS topic name: absolute, of [A-Za-z0-9_/] with no empty or leading-digit tokens.
std::optional<std::string> check_topic(const ConfigValue& v) {
  const auto& s = std::get<std::string>(v);
  if (s.size() < 2 || s[0] != '/')
    return "not an absolute ROS topic name, allowed e.g. /liod/odometry";
  char prev = '/';
  for (char c : s.substr(1)) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '/';
    if (!ok) return "contains '" + std::string(1, c) + "', allowed letters, digits, '_' and '/'";
    if (c == '/' && prev == '/') return "has an empty token ('//')";
    if (prev == '/' && c >= '0' && c <= '9') return "a token starts with a digit";
    prev = c;
  }
  if (prev == '/') return "ends with '/'";
  return std::nullopt;
}

std::optional<std::string> check_frame(const ConfigValue& v) {
  const auto& s = std::get<std::string>(v);
  if (s.empty()) return "empty, allowed a frame id such as odom or base_link";
  for (char c : s) {
    if (c == ' ' || c == '\t') return "contains white space";
  }
  return std::nullopt;
}

std::optional<std::string> check_ipv4(const ConfigValue& v, bool allow_empty) {
  const auto& s = std::get<std::string>(v);
  if (s.empty()) {
    if (allow_empty) return std::nullopt;
    return "empty, allowed a dotted IPv4 address";
  }
  int parts = 0;
  int value = -1;
  for (std::size_t i = 0; i <= s.size(); ++i) {
    if (i == s.size() || s[i] == '.') {
      if (value < 0 || value > 255) return "not a dotted IPv4 address (a.b.c.d, each 0-255)";
      ++parts;
      value = -1;
    } else if (s[i] >= '0' && s[i] <= '9') {
      value = (value < 0 ? 0 : value * 10) + (s[i] - '0');
      if (value > 255) return "not a dotted IPv4 address (a.b.c.d, each 0-255)";
    } else {
      return "not a dotted IPv4 address (a.b.c.d, each 0-255)";
    }
  }
  if (parts != 4) return "not a dotted IPv4 address (a.b.c.d, each 0-255)";
  return std::nullopt;
}

}  // namespace

/// publish.tf_static, the path and the body-frame cloud; the section frames (the mounting).
template <typename Add>
void add_frame_stream_keys(const Add& add) {
  add(
      {.path = "publish.tf_static",
       .description = "Publish base_frame -> imu_frame and base_frame -> lidar_frame once on "
                      "tf_static_topic (transient local: late joiners get it); false when the "
                      "robot's URDF (robot_state_publisher) already has these frames."},
      [](auto& c) -> auto& { return c.publish.dds.publish_tf_static; });
  add(
      {.path = "publish.tf_static_topic",
       .description = "tf2_msgs/TFMessage with the static transforms.",
       .check = check_topic},
      [](auto& c) -> auto& { return c.publish.dds.tf_static_topic; });
  add(
      {.path = "publish.path",
       .description = "Publish the trajectory of the base frame as nav_msgs/Path in odom_frame "
                      "at every scan (FAST-LIO2's path_en); cleared at a re-initialisation."},
      [](auto& c) -> auto& { return c.publish.dds.publish_path; });
  add(
      {.path = "publish.path_topic", .description = "nav_msgs/Path topic.", .check = check_topic},
      [](auto& c) -> auto& { return c.publish.dds.path_topic; });
  add(
      {.path = "publish.path_max_poses",
       .description = "The path keeps its latest poses, at most this many (oldest dropped).",
       .lower = ge(1),
       .upper = le(100000)},
      [](auto& c) -> auto& { return c.publish.dds.path_max_poses; });
  add(
      {.path = "publish.path_min_distance",
       .unit = "m",
       .description = "A scan's pose joins the path when it is at least this far from the last "
                      "pose kept (0: every scan's pose).",
       .lower = ge(0.0),
       .upper = le(100.0)},
      [](auto& c) -> auto& { return c.publish.dds.path_min_distance_m; });
  add(
      {.path = "publish.cloud_body",
       .description =
           "Publish the registered scan also in base_frame at the scan's end "
           "(FAST-LIO2's scan_bodyframe_pub_en, which uses the IMU frame), best effort."},
      [](auto& c) -> auto& { return c.publish.dds.publish_cloud_body; });
  add(
      {.path = "publish.cloud_body_topic",
       .description = "sensor_msgs/PointCloud2 of the registered scan in base_frame.",
       .check = check_topic},
      [](auto& c) -> auto& { return c.publish.dds.cloud_body_topic; });
  add(
      {.path = "publish.map_frame",
       .description = "On a prior map (mapping.mode localization / mapping_on_prior): the map's "
                      "frame id, tf parent of odom_frame (map -> odom, REP-105) and frame of "
                      "map_pose_topic.",
       .check = check_frame},
      [](auto& c) -> auto& { return c.publish.dds.map_frame; });
  add(
      {.path = "publish.map_pose_topic",
       .description = "On a prior map: geometry_msgs/PoseWithCovarianceStamped of the base's pose "
                      "in map_frame, with every scan's odometry.",
       .check = check_topic},
      [](auto& c) -> auto& { return c.publish.dds.map_pose_topic; });
  add(
      {.path = "publish.initial_pose",
       .description = "On a prior map: read pose guesses (geometry_msgs/PoseWithCovarianceStamped "
                      "of the base in map_frame, as RViz's 2D Pose Estimate sends them) from "
                      "initial_pose_topic and relocalise around each."},
      [](auto& c) -> auto& { return c.publish.dds.subscribe_initial_pose; });
  add(
      {.path = "publish.initial_pose_topic",
       .description = "The pose guesses' topic (publish.initial_pose).",
       .check = check_topic},
      [](auto& c) -> auto& { return c.publish.dds.initial_pose_topic; });
}

void register_frames_keys(ConfigRegistry& registry, const auto& add) {
  registry.add_section("frames",
                       "The robot's frames (REP-105): the IMU's mounting on publish.base_frame. "
                       "The odometry and tf are the base's; odom is the base's pose at start-up, "
                       "z up, yaw 0.");
  add(
      {.path = "frames.imu_in_base.translation",
       .unit = "m",
       .description = "t_base_imu: the IMU origin in the base frame.",
       .lower = ge(-100.0),
       .upper = le(100.0)},
      [](auto& c) -> auto& { return c.frames.imu_in_base_translation; });
  add(
      {.path = "frames.imu_in_base.rotation",
       .description = "R_base_imu, row-major: maps IMU-frame vectors into the base frame.",
       .rotation = true},
      [](auto& c) -> auto& { return c.frames.imu_in_base_rotation; });
  registry.add_constraint({.keys = {"publish.tf_static", "publish.base_frame", "publish.imu_frame",
                                    "publish.lidar_frame"},
                           .requirement =
                               "publish.tf_static is false or publish.base_frame, imu_frame and "
                               "lidar_frame are three distinct frames (a transform needs two)",
                           .holds = [](const LiodConfig& c) {
                             const publish::PublisherConfig& d = c.publish.dds;
                             return !d.publish_tf_static ||
                                    (d.base_frame != d.imu_frame && d.base_frame != d.lidar_frame &&
                                     d.imu_frame != d.lidar_frame);
                           }});
}

void register_app_keys(ConfigRegistry& registry) {
  auto add = [&registry](KeySpec spec, auto access) {
    registry.add(make_key(std::move(spec), access));
  };

  // ---- lidar
  registry.add_section("lidar", "The LiDAR: model, calibration and UDP reception.");
  add(
      {.path = "lidar.model",
       .description =
           "Sensor model as the vendor writes it (OS1-64, OS0-128, VLP-16, VLP-32C, "
           "HDL-32E, PandarXT32, Pandar64, Mid-360, ...; liod-decode --help lists them), or auto: "
           "an Ouster from lidar.metadata (prod_line, pixels_per_column), a Velodyne / Hesai / "
           "Livox from its first packets (then listening on lidar.port, default 2368); the log "
           "names the evidence. An explicit model is checked against the metadata."},
      [](auto& c) -> auto& { return c.lidar.model; });
  add(
      {.path = "lidar.metadata",
       .description = "Ouster: the sensor metadata JSON (from the sensor or ouster-cli); "
                      "a path, relative paths from the working directory."},
      [](auto& c) -> auto& { return c.lidar.metadata; });
  add(
      {.path = "lidar.calibration",
       .description = "Velodyne / Hesai: calibration file (ros-drivers YAML / angle correction "
                      "CSV); empty = the model's built-in table."},
      [](auto& c) -> auto& { return c.lidar.calibration; });
  add(
      {.path = "lidar.port",
       .description = "UDP port of the lidar data (0 = the vendor default: Ouster 7502, "
                      "Velodyne / Hesai 2368, Mid-360 56301).",
       .lower = ge(0),
       .upper = le(65535)},
      [](auto& c) -> auto& { return c.lidar.port; });
  add(
      {.path = "lidar.imu_port",
       .description = "UDP port of the built-in IMU (0 = the vendor default: Ouster 7503, "
                      "Mid-360 56401).",
       .lower = ge(0),
       .upper = le(65535)},
      [](auto& c) -> auto& { return c.lidar.imu_port; });
  add(
      {.path = "lidar.bind_address",
       .description = "Local IPv4 address the UDP sockets bind to (0.0.0.0 = all interfaces).",
       .check = [](const ConfigValue& v) { return check_ipv4(v, false); }},
      [](auto& c) -> auto& { return c.lidar.bind_address; });
  add(
      {.path = "lidar.source_address",
       .description = "Accept only datagrams sent from this IPv4 address, the sensor's "
                      "(empty = any sender).",
       .check = [](const ConfigValue& v) { return check_ipv4(v, true); }},
      [](auto& c) -> auto& { return c.lidar.source_address; });
  add(
      {.path = "lidar.multicast_group",
       .description = "Join this IPv4 multicast group (empty = unicast / broadcast).",
       .check = [](const ConfigValue& v) { return check_ipv4(v, true); }},
      [](auto& c) -> auto& { return c.lidar.multicast_group; });
  add(
      {.path = "lidar.receive_buffer_bytes",
       .unit = "bytes",
       .description = "Socket receive buffer requested per socket (SO_RCVBUF).",
       .lower = ge(65536),
       .upper = le(1 << 30)},
      [](auto& c) -> auto& { return c.lidar.receive_buffer_bytes; });
  add(
      {.path = "lidar.share_port",
       .description = "Let other sockets bind the UDP ports too (SO_REUSEADDR + SO_REUSEPORT). "
                      "false: bound exclusively, and liod refuses to start when another process "
                      "holds a port; true: another process can take the sensor's datagrams."},
      [](auto& c) -> auto& { return c.lidar.share_port; });
  add(
      {.path = "lidar.extrinsic_from_metadata",
       .description = "Ouster: take the LiDAR-IMU extrinsic from the metadata's "
                      "imu_to_sensor_transform instead of mapping.extrinsic_T / extrinsic_R."},
      [](auto& c) -> auto& { return c.lidar.extrinsic_from_metadata; });

  // ---- imu
  registry.add_section("imu", "The IMU source.");
  add(
      {.path = "imu.source",
       .description = "Where IMU samples come from: the LiDAR's built-in IMU, an Xsens MTi over "
                      "USB or a serial port, or a CAN IMU through SocketCAN."},
      [](auto& c) -> auto& { return c.imu.source; });
  add(
      {.path = "imu.device",
       .description = "xsens_serial: the serial device.",
       .check = [](const ConfigValue& v) -> std::optional<std::string> {
         if (std::get<std::string>(v).empty()) return "empty, allowed a device path";
         return std::nullopt;
       }},
      [](auto& c) -> auto& { return c.imu.device; });
  add(
      {.path = "imu.baud",
       .unit = "baud",
       .description = "xsens_serial: baud rate.",
       .check = [](const ConfigValue& v) -> std::optional<std::string> {
         switch (std::get<std::int64_t>(v)) {
           case 9600:
           case 19200:
           case 38400:
           case 57600:
           case 115200:
           case 230400:
           case 460800:
           case 921600:
           case 2000000:
           case 4000000:
             return std::nullopt;
           default:
             return "not a supported baud rate, allowed 9600, 19200, 38400, 57600, 115200, "
                    "230400, 460800, 921600, 2000000, 4000000";
         }
       }},
      [](auto& c) -> auto& { return c.imu.baud; });
  add(
      {.path = "imu.rate_hz",
       .unit = "Hz",
       .description = "Output rate requested from the device (Xsens: acceleration and rate of "
                      "turn).",
       .lower = ge(1),
       .upper = le(2000)},
      [](auto& c) -> auto& { return c.imu.rate_hz; });
  add(
      {.path = "imu.can_interface",
       .description = "can: the SocketCAN interface.",
       .check = [](const ConfigValue& v) -> std::optional<std::string> {
         const auto& s = std::get<std::string>(v);
         if (s.empty() || s.size() > 15) return "not an interface name (1-15 characters)";
         return std::nullopt;
       }},
      [](auto& c) -> auto& { return c.imu.can_interface; });
  add(
      {.path = "imu.can_protocol",
       .description = "can: message set, SAE J1939 (PGN 61482 / 61485) or Xsens MTi-600 CAN."},
      [](auto& c) -> auto& { return c.imu.can_protocol; });
  add(
      {.path = "imu.can_source_address",
       .description = "can, j1939: the IMU's J1939 source address.",
       .lower = ge(0),
       .upper = le(253)},
      [](auto& c) -> auto& { return c.imu.can_source_address; });
  add(
      {.path = "imu.rotation",
       .description = "R_imu_device, row-major: maps the IMU device's axes into liod's IMU frame "
                      "(axis remapping for a rotated mounting; applied to every sample, before the "
                      "estimator; mapping.extrinsic_* and an Ouster's metadata extrinsic are "
                      "composed with it).",
       .rotation = true},
      [](auto& c) -> auto& { return c.imu.rotation; });
  add(
      {.path = "imu.gyro_range",
       .unit = "rad/s",
       .description = "Gyroscope measurement range per axis (0 = unknown): a reading at 99 % of it "
                      "or beyond is treated as clipped (as a sample the driver flagged "
                      "saturated: mapping.saturated_noise_scale, the LiDAR carries it).",
       .lower = ge(0.0),
       .upper = le(1000.0)},
      [](auto& c) -> auto& { return c.odometry.imu.gyro_range; });
  add(
      {.path = "imu.accel_range",
       .unit = "m/s^2",
       .description = "Accelerometer measurement range per axis (0 = unknown), as imu.gyro_range.",
       .lower = ge(0.0),
       .upper = le(10000.0)},
      [](auto& c) -> auto& { return c.odometry.imu.accel_range; });

  // ---- publish
  registry.add_section("publish",
                       "DDS output as ROS 2 messages (a ROS 2 node subscribes with no bridge).");
  add(
      {.path = "publish.domain_id",
       .description = "DDS domain; -1: ROS_DOMAIN_ID from the environment, else 0.",
       .lower = ge(-1),
       .upper = le(232)},
      [](auto& c) -> auto& { return c.publish.dds.domain_id; });
  add(
      {.path = "publish.dds_interface",
       .description = "Network interface for DDS, by name (eth0) or IPv4 address; empty: the "
                      "one CYCLONEDDS_URI selects, else the first up multicast interface."},
      [](auto& c) -> auto& { return c.publish.dds.dds_interface; });
  add(
      {.path = "publish.dds_multicast",
       .description = "Multicast: auto = CYCLONEDDS_URI's or Cyclone's default, enabled, "
                      "discovery (participant discovery only), disabled (unicast, dds_peers)."},
      [](auto& c) -> auto& { return c.publish.dds.dds_multicast; });
  add(
      {.path = "publish.dds_peers",
       .description = "Unicast discovery peers, comma-separated addresses or host names."},
      [](auto& c) -> auto& { return c.publish.dds.dds_peers; });
  add(
      {.path = "publish.odometry_topic",
       .description = "nav_msgs/Odometry at scan rate (DDS topic rt/<name>).",
       .check = check_topic},
      [](auto& c) -> auto& { return c.publish.dds.odometry_topic; });
  add(
      {.path = "publish.imu_rate_topic",
       .description = "nav_msgs/Odometry propagated at every IMU sample.",
       .check = check_topic},
      [](auto& c) -> auto& { return c.publish.dds.imu_rate_topic; });
  add(
      {.path = "publish.tf_topic",
       .description = "tf2_msgs/TFMessage with odom_frame -> base_frame.",
       .check = check_topic},
      [](auto& c) -> auto& { return c.publish.dds.tf_topic; });
  add(
      {.path = "publish.cloud_topic",
       .description = "sensor_msgs/PointCloud2 of the deskewed scan in odom_frame.",
       .check = check_topic},
      [](auto& c) -> auto& { return c.publish.dds.cloud_topic; });
  add(
      {.path = "publish.diagnostics_topic",
       .description = "diagnostic_msgs/DiagnosticArray with liod's health.",
       .check = check_topic},
      [](auto& c) -> auto& { return c.publish.dds.diagnostics_topic; });
  add(
      {.path = "publish.odom_frame",
       .description = "Frame id of the odometry frame (header.frame_id).",
       .check = check_frame},
      [](auto& c) -> auto& { return c.publish.dds.odom_frame; });
  add(
      {.path = "publish.base_frame",
       .description = "Frame id of the robot's base frame (child_frame_id of the odometry and tf; "
                      "the IMU is mounted on it by frames.imu_in_base).",
       .check = check_frame},
      [](auto& c) -> auto& { return c.publish.dds.base_frame; });
  add(
      {.path = "publish.imu_frame",
       .description = "Frame id of the IMU (tf_static child of base_frame).",
       .check = check_frame},
      [](auto& c) -> auto& { return c.publish.dds.imu_frame; });
  add(
      {.path = "publish.lidar_frame",
       .description = "Frame id of the LiDAR (tf_static child of base_frame).",
       .check = check_frame},
      [](auto& c) -> auto& { return c.publish.dds.lidar_frame; });
  add(
      {.path = "publish.qos_depth",
       .description = "History depth of the reliable topics (KEEP_LAST).",
       .lower = ge(1),
       .upper = le(1000)},
      [](auto& c) -> auto& { return c.publish.dds.qos_depth; });
  add(
      {.path = "publish.imu_rate", .description = "Publish the IMU-rate odometry."},
      [](auto& c) -> auto& { return c.publish.dds.publish_imu_rate; });
  add(
      {.path = "publish.tf", .description = "Publish the transform on tf_topic."},
      [](auto& c) -> auto& { return c.publish.dds.publish_tf; });
  add(
      {.path = "publish.cloud",
       .description = "Publish the registered (deskewed, odom-frame) scan, best effort."},
      [](auto& c) -> auto& { return c.publish.dds.publish_cloud; });
  add_frame_stream_keys(add);
  add(
      {.path = "publish.diagnostics_period",
       .unit = "s",
       .description = "Period of the diagnostics messages.",
       .lower = ge(0.1),
       .upper = le(60.0)},
      [](auto& c) -> auto& { return c.publish.diagnostics_period; });
  add(
      {.path = "publish.stamp_source",
       .description = "Message stamps: host = the sensor clock mapped to the host clock (what "
                      "other ROS nodes compare against), sensor = the sensor's own clock."},
      [](auto& c) -> auto& { return c.publish.stamp_source; });

  add(
      {.path = "publish.drift_translation",
       .unit = "m/m",
       .description = "Position sigma the published pose covariance adds per metre travelled "
                      "(the odometry's drift; the filter's own covariance is relative to its map). "
                      "Set it to your measured relative error (liod-eval rpe_trans_pct / 100).",
       .lower = ge(0.0),
       .upper = le(1.0)},
      [](auto& c) -> auto& { return c.publish.drift.translation_fraction; });
  add(
      {.path = "publish.drift_yaw",
       .unit = "deg/m",
       .description = "Yaw sigma the published pose covariance adds per metre travelled (liod-eval "
                      "rpe_rot_deg_per_m); roll and pitch do not drift.",
       .lower = ge(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.publish.drift.yaw_deg_per_m; });
  register_frames_keys(registry, add);

  // ---- runtime
  registry.add_section("runtime", "Threads, buffers and real-time settings of the daemon.");
  add(
      {.path = "runtime.lidar_ring_capacity",
       .description = "Sweeps buffered between the LiDAR thread and the estimator (oldest dropped "
                      "and counted when full).",
       .lower = ge(2),
       .upper = le(64)},
      [](auto& c) -> auto& { return c.runtime.lidar_ring_capacity; });
  add(
      {.path = "runtime.imu_ring_capacity",
       .description = "IMU samples buffered between the IMU source and the estimator.",
       .lower = ge(64),
       .upper = le(1 << 20)},
      [](auto& c) -> auto& { return c.runtime.imu_ring_capacity; });
  add(
      {.path = "runtime.result_ring_capacity",
       .description = "Estimator results buffered for the publisher.",
       .lower = ge(4),
       .upper = le(1 << 16)},
      [](auto& c) -> auto& { return c.runtime.result_ring_capacity; });
  add(
      {.path = "runtime.estimator_cpu",
       .description = "Pin the estimator thread to this CPU (-1 = no pinning).",
       .lower = ge(-1),
       .upper = le(1023)},
      [](auto& c) -> auto& { return c.runtime.estimator_cpu; });
  add(
      {.path = "runtime.realtime_priority",
       .description = "SCHED_FIFO priority of the estimator thread (0 = normal scheduling; "
                      "needs CAP_SYS_NICE).",
       .lower = ge(0),
       .upper = le(99)},
      [](auto& c) -> auto& { return c.runtime.realtime_priority; });
  add(
      {.path = "runtime.mlockall",
       .description = "Lock all current and future memory (mlockall; needs CAP_IPC_LOCK or a "
                      "large enough LimitMEMLOCK)."},
      [](auto& c) -> auto& { return c.runtime.mlockall; });
  add(
      {.path = "runtime.watchdog_stall",
       .unit = "s",
       .description = "No estimator progress for this long withholds the systemd watchdog ping.",
       .lower = gt(0.0),
       .upper = le(600.0)},
      [](auto& c) -> auto& { return c.runtime.watchdog_stall; });
  add(
      {.path = "runtime.input_timeout",
       .unit = "s",
       .description = "No data from a device for this long is reported as an input failure.",
       .lower = gt(0.0),
       .upper = le(600.0)},
      [](auto& c) -> auto& { return c.runtime.input_timeout; });
  add(
      {.path = "runtime.imu_gap",
       .unit = "s",
       .description = "A longer step between consecutive IMU samples (sensor time) re-initialises "
                      "the estimator when runtime.imu_fallback is off or before it is "
                      "initialised: the state cannot be propagated across it (counted and "
                      "named on /diagnostics).",
       .lower = gt(0.0),
       .upper = le(60.0)},
      [](auto& c) -> auto& { return c.runtime.imu_gap; });
  add(
      {.path = "runtime.imu_fallback",
       .description = "When the IMU stops (runtime.imu_timeout), saturates or turns implausible, "
                      "go on with LiDAR-only odometry (constant-velocity prediction and deskew, "
                      "the same map) instead of re-initialising after runtime.imu_gap; tight "
                      "coupling resumes without a reset when the IMU is back (mode on "
                      "/diagnostics). Off: an IMU gap re-initialises. A LiDAR gap longer than "
                      "runtime.lidar_gap and a sensor clock jump still re-initialise."},
      [](auto& c) -> auto& { return c.runtime.imu_fallback; });
  add(
      {.path = "runtime.imu_timeout",
       .unit = "s",
       .description = "With runtime.imu_fallback: a sweep the IMU has not reached once the "
                      "LiDAR is this much further (sensor time) goes on LiDAR-only, and a longer "
                      "step between IMU samples starts the IMU stream afresh.",
       .lower = gt(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.runtime.imu_timeout; });
  add(
      {.path = "runtime.lost_timeout",
       .unit = "s",
       .description = "Lost: when every scan over this much sensor time is skipped because too "
                      "few of its points match a plane of the map (the estimate left the map), "
                      "the estimator re-initialises (a new odometry frame; counted as lost and "
                      "named on /diagnostics) instead of skipping scans for ever. 0: never.",
       .lower = ge(0.0),
       .upper = le(600.0)},
      [](auto& c) -> auto& { return c.runtime.lost_timeout; });
  add(
      {.path = "runtime.lidar_gap",
       .unit = "s",
       .description = "A LiDAR gap (sensor time between consecutive sweeps) up to this long is "
                      "bridged by IMU propagation; a longer one re-initialises the estimator.",
       .lower = gt(0.0),
       .upper = le(60.0)},
      [](auto& c) -> auto& { return c.runtime.lidar_gap; });
  add(
      {.path = "runtime.imu_wait",
       .unit = "s",
       .description = "Latency budget for IMU data: a sweep still waiting for IMU data to cover "
                      "its end when the newest sweep ends this much later (sensor time) is given "
                      "up, counted with its reason on /diagnostics (an ERROR while it happens). "
                      "An IMU stream that lags the LiDAR by less costs latency, not scans.",
       .lower = gt(0.0),
       .upper = le(10.0)},
      [](auto& c) -> auto& { return c.runtime.imu_wait; });
}

}  // namespace liod::config
