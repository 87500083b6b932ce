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
  std::string odom_frame = "odom";                 ///< header.frame_id of odometry, tf parent
  std::string base_frame = "base_link";            ///< child_frame_id of odometry and tf
  std::int32_t qos_depth = 10;       ///< keep-last history depth of the reliable streams, >= 1
  bool publish_imu_rate = true;      ///< the IMU-rate odometry on imu_rate_topic
  bool publish_tf = true;            ///< the transform on tf_topic
  bool publish_cloud = false;        ///< the registered scan on cloud_topic
  bool publish_diagnostics = true;   ///< the health on diagnostics_topic
  bool cloud_reliable = false;       ///< false: best effort (SensorDataQoS on the ROS side)
  std::int32_t cloud_qos_depth = 1;  ///< keep-last depth of the cloud stream, >= 1
};

}  // namespace liod::publish
