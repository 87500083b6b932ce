#pragma once
/// @file app_config.hpp
/// The daemon's and the tools' non-estimator settings: which sensors to read and how, where to
/// publish, and how the process runs. Plain structs (no DDS, sockets or YAML here); liod_config
/// fills and validates them, the daemon turns them into driver / runtime options. Keys whose value
/// is one of a fixed set are enums (with their names beside them, enum_names.hpp), parsed once at
/// load. Where a module's own options struct holds the same settings, the configuration binds its
/// keys onto that struct (publish) or takes its defaults from it (runtime gaps), so every default
/// is written once.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <string>

#include "liod/config/enum_names.hpp"
#include "liod/core/live_odometry.hpp"
#include "liod/core/odometry_config.hpp"
#include "liod/core/scan_imu_sync.hpp"
#include "liod/publish/publisher_config.hpp"
#include "liod/types/stamp.hpp"

namespace liod::config {

/// The LiDAR: model, calibration and UDP reception (section `lidar`).
struct LidarInputConfig {
  /// As the vendor writes it (OS1-64, VLP-16, PandarXT32, Mid-360) or "auto": from the Ouster
  /// metadata, else from the first packets (drivers::sensor::make_lidar_stream).
  std::string model = "auto";
  std::string metadata;     ///< Ouster sensor metadata JSON (path)
  std::string calibration;  ///< Velodyne / Hesai calibration file (path; "" = built-in)
  int port = 0;             ///< lidar data UDP port (0 = the vendor's default)
  int imu_port = 0;         ///< built-in IMU UDP port (0 = the vendor's default)
  std::string bind_address = "0.0.0.0";  ///< local address the sockets bind to
  std::string source_address;            ///< accept only datagrams from this address ("" = any)
  std::string multicast_group;           ///< join this IPv4 group ("" = unicast / broadcast)
  int receive_buffer_bytes = 8 * 1024 * 1024;  ///< SO_RCVBUF requested per socket [bytes]
  /// Bind the UDP ports shared (SO_REUSEADDR + SO_REUSEPORT) instead of exclusively.
  bool share_port = false;
  /// Ouster: take the LiDAR-IMU extrinsic from the metadata (imu_to_sensor_transform) instead of
  /// mapping.extrinsic_T / extrinsic_R.
  bool extrinsic_from_metadata = true;
};

/// Where IMU samples come from (imu.source).
enum class ImuSource : std::uint8_t {
  kLidar,        ///< lidar: the LiDAR's built-in IMU (Ouster, Livox) over UDP
  kXsensUsb,     ///< xsens_usb: an Xsens MTi over USB
  kXsensSerial,  ///< xsens_serial: an Xsens MTi over a serial port (imu.device, imu.baud)
  kCan,          ///< can: a CAN IMU through SocketCAN (imu.can_*)
};
/// imu.source's names, in the order the allowed values are printed.
inline constexpr std::array<EnumName<ImuSource>, 4> kImuSourceNames{{
    {"lidar", ImuSource::kLidar},
    {"xsens_usb", ImuSource::kXsensUsb},
    {"xsens_serial", ImuSource::kXsensSerial},
    {"can", ImuSource::kCan},
}};
/// The names of ImuSource (enum_names.hpp).
constexpr std::span<const EnumName<ImuSource>> enum_names(ImuSource) {
  return kImuSourceNames;
}

/// The message set of a CAN IMU (imu.can_protocol).
enum class CanProtocol : std::uint8_t {
  kJ1939,  ///< j1939: SAE J1939 ARI / ACCS (PGN 61482 / 61485)
  kXsens,  ///< xsens: Xsens MTi-600 CAN output
};
/// imu.can_protocol's names, in the order the allowed values are printed.
inline constexpr std::array<EnumName<CanProtocol>, 2> kCanProtocolNames{{
    {"j1939", CanProtocol::kJ1939},
    {"xsens", CanProtocol::kXsens},
}};
/// The names of CanProtocol (enum_names.hpp).
constexpr std::span<const EnumName<CanProtocol>> enum_names(CanProtocol) {
  return kCanProtocolNames;
}

/// The IMU source (section `imu`).
struct ImuInputConfig {
  ImuSource source = ImuSource::kLidar;            ///< where the samples come from
  std::string device = "/dev/ttyUSB0";             ///< serial device (xsens_serial)
  int baud = 921600;                               ///< serial baud rate (xsens_serial)
  int rate_hz = 400;                               ///< output rate requested from the device [Hz]
  std::string can_interface = "can0";              ///< SocketCAN interface (can)
  CanProtocol can_protocol = CanProtocol::kJ1939;  ///< (can)
  int can_source_address = 0x80;                   ///< J1939 source address of the IMU (can)
  /// R_imu_device: maps the device's measurement axes into liod's IMU frame (axis remapping of a
  /// device mounted rotated, e.g. upside down). Applied to every sample of every source, before
  /// the estimator; mapping.extrinsic_* are then relative to the remapped IMU frame.
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
};

/// The clock output messages are stamped on (publish.stamp_source).
enum class StampSource : std::uint8_t {
  kHost,    ///< host: the sensor clock mapped to the host clock
  kSensor,  ///< sensor: the sensor's own clock
};
/// publish.stamp_source's names, in the order the allowed values are printed.
inline constexpr std::array<EnumName<StampSource>, 2> kStampSourceNames{{
    {"host", StampSource::kHost},
    {"sensor", StampSource::kSensor},
}};
/// The names of StampSource (enum_names.hpp).
constexpr std::span<const EnumName<StampSource>> enum_names(StampSource) {
  return kStampSourceNames;
}

}  // namespace liod::config

namespace liod::publish {
/// publish.dds_multicast's names (found by ADL in DdsMulticast's namespace).
inline constexpr std::array<config::EnumName<DdsMulticast>, 4> kDdsMulticastNames{{
    {"auto", DdsMulticast::kAuto},
    {"enabled", DdsMulticast::kEnabled},
    {"discovery", DdsMulticast::kDiscovery},
    {"disabled", DdsMulticast::kDisabled},
}};
/// The names of DdsMulticast (enum_names.hpp).
constexpr std::span<const config::EnumName<DdsMulticast>> enum_names(DdsMulticast) {
  return kDdsMulticastNames;
}
}  // namespace liod::publish

namespace liod {
/// mapping.map_structure's names (found by ADL in MapStructure's namespace).
inline constexpr std::array<config::EnumName<MapStructure>, 3> kMapStructureNames{{
    {"ikd_tree", MapStructure::kIkdTree},
    {"voxel_hash", MapStructure::kVoxelHash},
    {"bucket_kd_tree", MapStructure::kBucketKdTree},
}};
/// The names of MapStructure (enum_names.hpp).
constexpr std::span<const config::EnumName<MapStructure>> enum_names(MapStructure) {
  return kMapStructureNames;
}
/// mapping.mode's names.
inline constexpr std::array<config::EnumName<MapMode>, 3> kMapModeNames{{
    {"odometry", MapMode::kOdometry},
    {"localization", MapMode::kLocalization},
    {"mapping_on_prior", MapMode::kMappingOnPrior},
}};
/// The names of MapMode (enum_names.hpp).
constexpr std::span<const config::EnumName<MapMode>> enum_names(MapMode) {
  return kMapModeNames;
}
}  // namespace liod

namespace liod::config {

/// DDS output (section `publish`).
struct PublishConfig {
  /// The publisher's own settings: publish.domain_id, dds_interface, dds_multicast, dds_peers,
  /// the topics, frames and qos_depth, and
  /// publish.imu_rate / tf / cloud (publish_imu_rate / publish_tf / publish_cloud) are bound onto
  /// it; its other fields keep their defaults (diagnostics on, the cloud best effort, depth 1).
  publish::PublisherConfig dds;
  double diagnostics_period = 1.0;                ///< [s]
  StampSource stamp_source = StampSource::kHost;  ///< how the daemon stamps what it publishes
  /// The drift the published pose covariance carries (publish.drift_translation, drift_yaw).
  publish::DriftModel drift;
};

/// The robot's frames (section `frames`): the IMU's mounting on the base frame
/// (publish.base_frame), T_base_imu. The odometry and tf are the base's; /tf_static carries
/// base -> IMU and base -> LiDAR (with mapping.extrinsic_*, T_imu_lidar). Identity: the base is
/// the IMU (liod's IMU frame, after imu.rotation).
struct FramesConfig {
  /// t_base_imu: the IMU origin in the base frame [m].
  Eigen::Vector3d imu_in_base_translation = Eigen::Vector3d::Zero();
  /// R_base_imu: maps IMU-frame vectors into the base frame.
  Eigen::Matrix3d imu_in_base_rotation = Eigen::Matrix3d::Identity();
};

/// Process settings (section `runtime`).
struct RuntimeConfig {
  int lidar_ring_capacity = 4;    ///< sweeps buffered between the LiDAR thread and the estimator
  int imu_ring_capacity = 4096;   ///< IMU samples buffered
  int result_ring_capacity = 64;  ///< results buffered for the publisher
  int estimator_cpu = -1;         ///< pin the estimator thread to this CPU (-1 = no pinning)
  int realtime_priority = 0;      ///< SCHED_FIFO: estimator/LiDAR P, IMU/publisher P+1 (0 = normal)
  bool mlockall = false;          ///< lock the process's memory (mlockall)
  double watchdog_stall = 2.0;    ///< no estimator progress for this long withholds WATCHDOG=1 [s]
  double input_timeout = 5.0;     ///< no data from a device for this long is an error [s]
  /// A longer step between consecutive IMU samples (sensor time) re-initialises the estimator:
  /// the state cannot be propagated across it [s]. Default: LiveOdometryConfig's.
  double imu_gap = to_seconds(LiveOdometryConfig{}.imu_gap_ns);
  /// A LiDAR gap (sensor time between consecutive sweeps) up to this long is bridged by IMU
  /// propagation; a longer one re-initialises the estimator [s]. Default: LiveOdometryConfig's.
  double lidar_gap = to_seconds(LiveOdometryConfig{}.lidar_gap_ns);
  /// Latency budget for IMU data: a sweep the IMU has not covered when the newest sweep ends
  /// this much later (sensor time) is given up, counted [s]. Default: SyncConfig's.
  double imu_wait = SyncConfig{}.max_wait_s;
  /// When the IMU stops, go on with LiDAR-only odometry instead of re-initialising after
  /// imu_gap; tight coupling resumes without a reset when it is back. Default:
  /// LiveOdometryConfig's.
  bool imu_fallback = LiveOdometryConfig{}.imu_fallback;
  /// With imu_fallback: a sweep the IMU has not reached once the LiDAR is this much further goes
  /// on LiDAR-only [s]. Default: LiveOdometryConfig's.
  double imu_timeout = to_seconds(LiveOdometryConfig{}.imu_timeout_ns);
  /// Re-initialise after this long of scans that match no map plane [s]; 0: never. Default:
  /// LiveOdometryConfig's.
  double lost_timeout = to_seconds(LiveOdometryConfig{}.lost_timeout_ns);
};

}  // namespace liod::config
