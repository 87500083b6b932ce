#pragma once
/// @file ros_graph.hpp
/// What makes liod a node of the ROS 2 graph, written as rmw_cyclonedds writes it (Iron, Jazzy
/// and later):
///   - participant USER_DATA `enclave=/;`;
///   - each writer's USER_DATA `typehash=RIHS01_<64 hex>;`: the REP-2011 type hash of its message,
///     SHA-256 over the type description (the type and every type it references, sorted by name,
///     field names and types with their type ids, capacities and nested type names; default values
///     left out) as JSON with Python's default separators ", " and ": ";
///   - the topic `ros_discovery_info` (rmw_dds_common/msg/ParticipantEntitiesInfo; reliable,
///     transient local, keep last 1): the participant's GID and node `liod` in namespace `/` with
///     its writers' GIDs (a GID is the 16-byte DDS GUID). This is what `ros2 node list` reads.
/// Humble uses 24-byte GIDs and no type hashes: there, liod's topics are visible (`ros2 topic
/// list/echo`), the node is not.
///
/// Thread-safety: pure functions; the hashes are computed once (thread-safe static).

#include <string>
#include <string_view>

namespace liod::publish {

/// The ROS node liod appears as.
inline constexpr std::string_view kRosNodeName = "liod";
inline constexpr std::string_view kRosNodeNamespace = "/";
/// Participant USER_DATA as rmw_cyclonedds writes it.
inline constexpr std::string_view kParticipantUserData = "enclave=/;";

/// The types liod describes: "nav_msgs/msg/Odometry", "tf2_msgs/msg/TFMessage",
/// "sensor_msgs/msg/PointCloud2", "diagnostic_msgs/msg/DiagnosticArray",
/// "rmw_dds_common/msg/ParticipantEntitiesInfo", and every type they reference
/// ("std_msgs/msg/Header", ...).
/// The JSON text whose SHA-256 is the type hash; empty for a type liod does not describe.
std::string ros_type_description_json(std::string_view ros_type);
/// "RIHS01_" + hex SHA-256 of ros_type_description_json; empty for an unknown type.
std::string ros_type_hash(std::string_view ros_type);
/// Writer USER_DATA: "typehash=<hash>;".
std::string ros_type_hash_user_data(std::string_view ros_type);
/// Hex SHA-256 (FIPS 180-4) of `data`.
std::string sha256_hex(std::string_view data);

}  // namespace liod::publish
