#pragma once
/// @file publisher_config.hpp
/// The settings of the DDS output (DdsPublisher, dds_publisher.hpp), in a header of their own with
/// no DDS dependency: the configuration's `publish` section binds its keys onto these fields
/// directly (config::PublishConfig::dds), so their defaults here are the keys' defaults.
///
/// Thread-safety: a plain struct.

#include <cstdint>
#include <string>

namespace liod::publish {

/// The drift an odometry's covariance must carry for its consumers (robot_localization, Nav2).
/// The filter's covariance (publish::make_odometry_message) is relative to its own map, which the
/// filter takes as exact: it stays at millimetres however far the robot went, while the true error
/// of the pose against its start grows with the distance travelled (on simulated street drives the
/// filter's position sigma stays ~0.6 mm while the error reaches 5-10 cm after 150 m: test
/// CovarianceConsistency.*). The published pose covariance adds that growth: a position sigma of
/// translation_fraction x the distance travelled on each axis, and a yaw sigma (rotation about
/// odom's z) of yaw_deg_per_m x the distance. Roll and pitch do not drift (gravity observes them).
/// Set both to the relative error measured on your robot (liod-eval's rpe_trans_pct / 100 and
/// rpe_rot_deg_per_m on a recording with ground truth).
struct DriftModel {
  double translation_fraction = 0.003;  ///< position sigma per metre travelled [m/m]
  double yaw_deg_per_m = 0.003;         ///< yaw sigma per metre travelled [deg/m]
};

/// How DDS may use multicast (publish.dds_multicast; Cyclone's General/AllowMulticast).
enum class DdsMulticast : std::uint8_t {
  kAuto,       ///< CYCLONEDDS_URI's AllowMulticast when it has one, else Cyclone's default (true)
  kEnabled,    ///< multicast discovery and data (AllowMulticast true)
  kDiscovery,  ///< multicast for participant discovery only, data unicast (AllowMulticast spdp)
  kDisabled,   ///< unicast only: discovery through dds_peers (AllowMulticast false)
};

/// Plain settings of the DDS output. Fields without a configuration key (publish_diagnostics,
/// cloud_reliable, cloud_qos_depth) keep these defaults in the daemon.
struct PublisherConfig {
  /// DDS domain 0..232; -1: ROS_DOMAIN_ID from the environment, else 0 (dds_network.hpp).
  std::int32_t domain_id = -1;
  /// Network interface DDS uses, by name ("eth0") or IPv4 address; empty: the interface
  /// CYCLONEDDS_URI selects, else the one liod picks (the first up, non-loopback, multicast
  /// interface with an IPv4 address; loopback when there is none).
  std::string dds_interface;
  DdsMulticast dds_multicast = DdsMulticast::kAuto;  ///< multicast use (see DdsMulticast)
  /// Unicast discovery peers, comma-separated IPv4 addresses or host names; empty: none.
  std::string dds_peers;
  std::string odometry_topic = "/liod/odometry";       ///< ROS topic, scan-rate nav_msgs/Odometry
  std::string imu_rate_topic = "/liod/odometry_imu";   ///< ROS topic, IMU-rate nav_msgs/Odometry
  std::string tf_topic = "/tf";                        ///< ROS topic, tf2_msgs/TFMessage
  std::string cloud_topic = "/liod/cloud_registered";  ///< ROS topic, sensor_msgs/PointCloud2
  std::string diagnostics_topic = "/diagnostics";  ///< ROS topic, diagnostic_msgs/DiagnosticArray
  std::string tf_static_topic = "/tf_static";      ///< ROS topic, tf2_msgs/TFMessage (latched)
  std::string path_topic = "/liod/path";           ///< ROS topic, nav_msgs/Path
  std::string cloud_body_topic = "/liod/cloud_body";  ///< ROS topic, PointCloud2 in base_frame
  /// ROS topic, geometry_msgs/PoseWithCovarianceStamped: the base's pose in map_frame
  std::string map_pose_topic = "/liod/map_pose";
  /// ROS topic read for pose guesses (geometry_msgs/PoseWithCovarianceStamped, as RViz's
  /// "2D Pose Estimate" sends it)
  std::string initial_pose_topic = "/initialpose";
  std::string map_frame = "map";           ///< the prior map's frame: tf parent of odom_frame
  std::string odom_frame = "odom";         ///< header.frame_id of odometry, tf parent
  std::string base_frame = "base_link";    ///< child_frame_id of odometry and tf, tf_static parent
  std::string imu_frame = "imu_link";      ///< tf_static child: the IMU (liod's IMU frame)
  std::string lidar_frame = "lidar_link";  ///< tf_static child: the LiDAR
  std::int32_t qos_depth = 10;   ///< keep-last history depth of the reliable streams, >= 1
  bool publish_imu_rate = true;  ///< the IMU-rate odometry on imu_rate_topic
  bool publish_tf = true;        ///< the transform on tf_topic
  /// base_frame -> imu_frame and base_frame -> lidar_frame once on tf_static_topic (reliable,
  /// transient local, keep last 1: late joiners get it)
  bool publish_tf_static = true;
  bool publish_path = false;           ///< nav_msgs/Path of the trajectory on path_topic
  std::int32_t path_max_poses = 2000;  ///< the path keeps its latest poses, at most this many
  double path_min_distance_m = 0.0;    ///< a pose joins the path this far from the last [m]
  bool publish_cloud_body = false;     ///< the registered scan in base_frame on cloud_body_topic
  bool publish_cloud = false;          ///< the registered scan on cloud_topic
  bool publish_diagnostics = true;     ///< the health on diagnostics_topic
  /// On a prior map (the daemon sets it from mapping.mode): map_frame -> odom_frame on tf_topic
  /// (REP-105) and the base's pose in map_frame on map_pose_topic.
  bool publish_map = false;
  /// With publish_map: pose guesses read from initial_pose_topic (DdsPublisher::take_pose_request).
  bool subscribe_initial_pose = true;
  bool cloud_reliable = false;       ///< false: best effort (SensorDataQoS on the ROS side)
  std::int32_t cloud_qos_depth = 1;  ///< keep-last depth of the cloud stream, >= 1
};

}  // namespace liod::publish
