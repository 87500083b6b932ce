#pragma once
/// @file ros_messages.hpp
/// Decoders of the ROS messages liod reads from bags, over MessageReader, in either encoding
/// (ROS 1 type names "sensor_msgs/PointCloud2", ROS 2 "sensor_msgs/msg/PointCloud2"):
/// - sensor_msgs/PointCloud2 and livox_ros_driver(2)/CustomMsg -> liod::LidarScan,
/// - sensor_msgs/Imu -> liod::ImuSample (+ frame_id), with a units / gravity check,
/// - packet messages (Ouster, Velodyne, Hesai Pandar, Autoware Nebula) -> raw UDP payloads for
///   liod's own drivers.
/// Every decoder returns an error for a malformed or truncated message, never reads past it.
/// The per-point time detection of PointCloud2 is tabled in tools/FORMATS.md.

#include <cstdint>
#include <expected>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "liod/bag/bag.hpp"
#include "liod/bag/message_reader.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/scan.hpp"

namespace liod::bag {

/// What a topic's type is to liod.
enum class MessageKind : std::uint8_t {
  kPointCloud2,
  kLivoxCustom,  ///< livox_ros_driver/CustomMsg, livox_ros_driver2/CustomMsg
  kImu,
  kOusterPacket,   ///< ouster_ros/PacketMsg, ouster_sensor_msgs/PacketMsg (one UDP payload)
  kVelodyneScan,   ///< velodyne_msgs/VelodyneScan
  kPandarScan,     ///< pandar_msgs/PandarScan
  kNebulaPackets,  ///< nebula_msgs/NebulaPackets
  kString,         ///< std_msgs/String (e.g. the Ouster driver's metadata topic)
  kOther,
};
/// The type without ROS 2's "/msg/": "sensor_msgs/msg/Imu" -> "sensor_msgs/Imu".
std::string ros1_type_name(std::string_view type);
MessageKind message_kind(std::string_view type);
/// True for the kinds that give LiDAR sweeps (clouds or packets).
bool is_lidar_kind(MessageKind k);

/// Unit of a per-point time field (kAuto: by field name and datatype, tools/FORMATS.md).
enum class TimeUnit : std::uint8_t { kAuto, kSeconds, kMilliseconds, kMicroseconds, kNanoseconds };
/// "auto", "s", "ms", "us", "ns"; nullopt-like kAuto with ok=false for anything else.
std::expected<TimeUnit, std::string> parse_time_unit(std::string_view text);

struct CloudOptions {
  std::string time_field;  ///< "" = detect (t, time, time_stamp, timestamp, offset_time)
  TimeUnit time_unit = TimeUnit::kAuto;  ///< with time_field: its unit (kAuto: by datatype)
};

/// How a cloud's point times were read (the first cloud's, for the log and the stats).
struct CloudTimeRule {
  std::string field;
  std::string unit;       ///< "s", "ms", "us", "ns"
  bool absolute = false;  ///< epoch times; false = relative to the header stamp
};

struct DecodedCloud {
  LidarScan scan;
  RosHeader header;
  std::size_t nan_dropped = 0;  ///< points with a NaN / infinite coordinate, not in scan
  CloudTimeRule rule;
};

/// sensor_msgs/PointCloud2: x y z (float32 / float64), intensity from `intensity` or
/// `reflectivity`, ring from `ring`, `channel` or `line`; each point's time from the time field
/// (CloudOptions). start_ns / end_ns = the earliest / latest point time. A cloud without a time
/// field is an error naming the fields it has.
std::expected<DecodedCloud, std::string> decode_point_cloud2(Encoding encoding,
                                                             std::span<const std::uint8_t> data,
                                                             const CloudOptions& options = {});

/// livox_ros_driver(2)/CustomMsg: header, uint64 timebase [ns], uint32 point_num, uint8
/// lidar_id, uint8[3] rsvd, CustomPoint[] (uint32 offset_time [ns from timebase], float32 x y z,
/// uint8 reflectivity, tag, line).
std::expected<DecodedCloud, std::string> decode_livox_custom(Encoding encoding,
                                                             std::span<const std::uint8_t> data);

struct DecodedImu {
  ImuSample sample;
  std::string frame_id;
};
/// sensor_msgs/Imu: the header stamp, angular_velocity [rad/s], linear_acceleration [m/s^2]
/// (orientation and covariances read and ignored).
std::expected<DecodedImu, std::string> decode_imu(Encoding encoding,
                                                  std::span<const std::uint8_t> data);

/// The units check over an IMU's first second (at rest or moving gently): |mean accel| near
/// 9.81 (m/s^2: scale 1), near 1 (g: scale 9.80665), anything else an error.
struct ImuUnits {
  double accel_scale = 1.0;  ///< multiply linear_acceleration by this for m/s^2
  double mean_norm = 0.0;    ///< |mean accel| as recorded
  bool z_up = true;          ///< gravity reads +z (the specific force points up the z axis)
  std::string summary;       ///< one line for the log
};
std::expected<ImuUnits, std::string> check_imu_units(std::span<const ImuSample> first_second);

/// One UDP payload carried by a packet message, with its stamp when the message has one.
struct PacketPayload {
  std::int64_t stamp_ns = 0;  ///< 0 = none (Ouster PacketMsg)
  std::span<const std::uint8_t> bytes;
};
/// The payloads of a packet message of kind `kind` (views into `data`).
std::expected<std::vector<PacketPayload>, std::string> decode_packets(
    MessageKind kind, Encoding encoding, std::span<const std::uint8_t> data);

/// std_msgs/String.
std::expected<std::string, std::string> decode_string(Encoding encoding,
                                                      std::span<const std::uint8_t> data);

}  // namespace liod::bag
