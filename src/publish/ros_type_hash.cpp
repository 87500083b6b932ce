/// REP-2011 type hashes of liod's messages (ros_graph.hpp): the type descriptions as tables, their
/// canonical JSON and SHA-256. test_ros_graph checks the hashes against the values ROS 2
/// generates (rosidl's *__struct.h of Iron/Jazzy).
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <set>
#include <span>

#include "liod/publish/ros_graph.hpp"

namespace liod::publish {

namespace {

// type_description_interfaces/msg/FieldType ids.
constexpr std::uint8_t kNested = 1;
constexpr std::uint8_t kUint8 = 3;
constexpr std::uint8_t kInt32 = 6;
constexpr std::uint8_t kUint32 = 7;
constexpr std::uint8_t kFloat64 = 11;
constexpr std::uint8_t kBoolean = 15;
constexpr std::uint8_t kByte = 16;
constexpr std::uint8_t kString = 17;
constexpr std::uint8_t kBoundedString = 21;
constexpr std::uint8_t kArray = 48;               ///< added to the element's id: T[N]
constexpr std::uint8_t kUnboundedSequence = 144;  ///< added to the element's id: T[]

struct Field {
  std::string_view name;
  std::uint8_t type_id;
  std::uint32_t capacity = 0;
  std::uint32_t string_capacity = 0;
  std::string_view nested{};
};

struct Type {
  std::string_view name;
  std::span<const Field> fields;
};

constexpr std::string_view kTime = "builtin_interfaces/msg/Time";
constexpr std::string_view kHeader = "std_msgs/msg/Header";
constexpr std::string_view kPoint = "geometry_msgs/msg/Point";
constexpr std::string_view kVector3 = "geometry_msgs/msg/Vector3";
constexpr std::string_view kQuaternion = "geometry_msgs/msg/Quaternion";
constexpr std::string_view kPose = "geometry_msgs/msg/Pose";
constexpr std::string_view kPoseCov = "geometry_msgs/msg/PoseWithCovariance";
constexpr std::string_view kPoseStamped = "geometry_msgs/msg/PoseStamped";
constexpr std::string_view kPoseCovStamped = "geometry_msgs/msg/PoseWithCovarianceStamped";
constexpr std::string_view kTwist = "geometry_msgs/msg/Twist";
constexpr std::string_view kTwistCov = "geometry_msgs/msg/TwistWithCovariance";
constexpr std::string_view kTransform = "geometry_msgs/msg/Transform";
constexpr std::string_view kTransformStamped = "geometry_msgs/msg/TransformStamped";
constexpr std::string_view kPointField = "sensor_msgs/msg/PointField";
constexpr std::string_view kKeyValue = "diagnostic_msgs/msg/KeyValue";
constexpr std::string_view kStatus = "diagnostic_msgs/msg/DiagnosticStatus";
constexpr std::string_view kGid = "rmw_dds_common/msg/Gid";
constexpr std::string_view kNodeInfo = "rmw_dds_common/msg/NodeEntitiesInfo";

constexpr Field kTimeFields[] = {{"sec", kInt32}, {"nanosec", kUint32}};
constexpr Field kHeaderFields[] = {{"stamp", kNested, 0, 0, kTime}, {"frame_id", kString}};
constexpr Field kXyz[] = {{"x", kFloat64}, {"y", kFloat64}, {"z", kFloat64}};
constexpr Field kXyzw[] = {{"x", kFloat64}, {"y", kFloat64}, {"z", kFloat64}, {"w", kFloat64}};
constexpr Field kPoseFields[] = {{"position", kNested, 0, 0, kPoint},
                                 {"orientation", kNested, 0, 0, kQuaternion}};
constexpr Field kPoseCovFields[] = {{"pose", kNested, 0, 0, kPose},
                                    {"covariance", kFloat64 + kArray, 36}};
constexpr Field kPoseStampedFields[] = {{"header", kNested, 0, 0, kHeader},
                                        {"pose", kNested, 0, 0, kPose}};
constexpr Field kPoseCovStampedFields[] = {{"header", kNested, 0, 0, kHeader},
                                           {"pose", kNested, 0, 0, kPoseCov}};
constexpr Field kPathFields[] = {{"header", kNested, 0, 0, kHeader},
                                 {"poses", kNested + kUnboundedSequence, 0, 0, kPoseStamped}};
constexpr Field kTwistFields[] = {{"linear", kNested, 0, 0, kVector3},
                                  {"angular", kNested, 0, 0, kVector3}};
constexpr Field kTwistCovFields[] = {{"twist", kNested, 0, 0, kTwist},
                                     {"covariance", kFloat64 + kArray, 36}};
constexpr Field kOdometryFields[] = {{"header", kNested, 0, 0, kHeader},
                                     {"child_frame_id", kString},
                                     {"pose", kNested, 0, 0, kPoseCov},
                                     {"twist", kNested, 0, 0, kTwistCov}};
constexpr Field kTransformFields[] = {{"translation", kNested, 0, 0, kVector3},
                                      {"rotation", kNested, 0, 0, kQuaternion}};
constexpr Field kTransformStampedFields[] = {{"header", kNested, 0, 0, kHeader},
                                             {"child_frame_id", kString},
                                             {"transform", kNested, 0, 0, kTransform}};
constexpr Field kTfFields[] = {
    {"transforms", kNested + kUnboundedSequence, 0, 0, kTransformStamped}};
constexpr Field kPointFieldFields[] = {
    {"name", kString}, {"offset", kUint32}, {"datatype", kUint8}, {"count", kUint32}};
constexpr Field kCloudFields[] = {{"header", kNested, 0, 0, kHeader},
                                  {"height", kUint32},
                                  {"width", kUint32},
                                  {"fields", kNested + kUnboundedSequence, 0, 0, kPointField},
                                  {"is_bigendian", kBoolean},
                                  {"point_step", kUint32},
                                  {"row_step", kUint32},
                                  {"data", kUint8 + kUnboundedSequence},
                                  {"is_dense", kBoolean}};
constexpr Field kKeyValueFields[] = {{"key", kString}, {"value", kString}};
constexpr Field kStatusFields[] = {{"level", kByte},
                                   {"name", kString},
                                   {"message", kString},
                                   {"hardware_id", kString},
                                   {"values", kNested + kUnboundedSequence, 0, 0, kKeyValue}};
constexpr Field kDiagnosticsFields[] = {{"header", kNested, 0, 0, kHeader},
                                        {"status", kNested + kUnboundedSequence, 0, 0, kStatus}};
constexpr Field kGidFields[] = {{"data", kUint8 + kArray, 16}};
constexpr Field kNodeInfoFields[] = {{"node_namespace", kBoundedString, 0, 256},
                                     {"node_name", kBoundedString, 0, 256},
                                     {"reader_gid_seq", kNested + kUnboundedSequence, 0, 0, kGid},
                                     {"writer_gid_seq", kNested + kUnboundedSequence, 0, 0, kGid}};
constexpr Field kParticipantInfoFields[] = {
    {"gid", kNested, 0, 0, kGid},
    {"node_entities_info_seq", kNested + kUnboundedSequence, 0, 0, kNodeInfo}};

constexpr std::array kTypes{
    Type{kTime, kTimeFields},
    Type{kHeader, kHeaderFields},
    Type{kPoint, kXyz},
    Type{kVector3, kXyz},
    Type{kQuaternion, kXyzw},
    Type{kPose, kPoseFields},
    Type{kPoseCov, kPoseCovFields},
    Type{kPoseStamped, kPoseStampedFields},
    Type{kPoseCovStamped, kPoseCovStampedFields},
    Type{"nav_msgs/msg/Path", kPathFields},
    Type{kTwist, kTwistFields},
    Type{kTwistCov, kTwistCovFields},
    Type{"nav_msgs/msg/Odometry", kOdometryFields},
    Type{kTransform, kTransformFields},
    Type{kTransformStamped, kTransformStampedFields},
    Type{"tf2_msgs/msg/TFMessage", kTfFields},
    Type{kPointField, kPointFieldFields},
    Type{"sensor_msgs/msg/PointCloud2", kCloudFields},
    Type{kKeyValue, kKeyValueFields},
    Type{kStatus, kStatusFields},
    Type{"diagnostic_msgs/msg/DiagnosticArray", kDiagnosticsFields},
    Type{kGid, kGidFields},
    Type{kNodeInfo, kNodeInfoFields},
    Type{"rmw_dds_common/msg/ParticipantEntitiesInfo", kParticipantInfoFields},
};

const Type* find_type(std::string_view name) {
  for (const Type& t : kTypes) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

void collect_references(const Type& t, std::set<std::string_view>& out) {
  for (const Field& f : t.fields) {
    if (f.nested.empty() || !out.insert(f.nested).second) continue;
    if (const Type* n = find_type(f.nested)) collect_references(*n, out);
  }
}

/// Names and ROS type names need no JSON escaping (letters, digits, '_', '/').
std::string json_type(const Type& t) {
  std::string s = "{\"type_name\": \"" + std::string(t.name) + "\", \"fields\": [";
  bool first = true;
  for (const Field& f : t.fields) {
    s += first ? "" : ", ";
    first = false;
    s += "{\"name\": \"" + std::string(f.name) +
         "\", \"type\": {\"type_id\": " + std::to_string(f.type_id) +
         ", \"capacity\": " + std::to_string(f.capacity) +
         ", \"string_capacity\": " + std::to_string(f.string_capacity) +
         ", \"nested_type_name\": \"" + std::string(f.nested) + "\"}}";
  }
  return s + "]}";
}

// ---- SHA-256 (FIPS 180-4)
constexpr std::array<std::uint32_t, 64> kRound{
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
    0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
    0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
    0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};

constexpr std::uint32_t rotr(std::uint32_t x, int n) {
  return (x >> n) | (x << (32 - n));
}

void sha256_block(std::array<std::uint32_t, 8>& h, const unsigned char* p) {
  std::array<std::uint32_t, 64> w{};
  for (int i = 0; i < 16; ++i) {
    w[i] = std::uint32_t{p[4 * i]} << 24 | std::uint32_t{p[4 * i + 1]} << 16 |
           std::uint32_t{p[4 * i + 2]} << 8 | std::uint32_t{p[4 * i + 3]};
  }
  for (int i = 16; i < 64; ++i) {
    const std::uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
    const std::uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
    w[i] = w[i - 16] + s0 + w[i - 7] + s1;
  }
  std::array<std::uint32_t, 8> v = h;
  for (int i = 0; i < 64; ++i) {
    const std::uint32_t s1 = rotr(v[4], 6) ^ rotr(v[4], 11) ^ rotr(v[4], 25);
    const std::uint32_t ch = (v[4] & v[5]) ^ (~v[4] & v[6]);
    const std::uint32_t t1 = v[7] + s1 + ch + kRound[i] + w[i];
    const std::uint32_t s0 = rotr(v[0], 2) ^ rotr(v[0], 13) ^ rotr(v[0], 22);
    const std::uint32_t maj = (v[0] & v[1]) ^ (v[0] & v[2]) ^ (v[1] & v[2]);
    for (int j = 7; j > 0; --j) v[j] = v[j - 1];
    v[4] += t1;
    v[0] = t1 + s0 + maj;
  }
  for (int i = 0; i < 8; ++i) h[i] += v[i];
}

}  // namespace

std::string sha256_hex(std::string_view data) {
  std::array<std::uint32_t, 8> h{0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                                 0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  std::string msg(data);
  const std::uint64_t bits = std::uint64_t{data.size()} * 8;
  msg.push_back(static_cast<char>(0x80));
  while (msg.size() % 64 != 56) msg.push_back('\0');
  for (int i = 7; i >= 0; --i) msg.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
  for (std::size_t off = 0; off < msg.size(); off += 64) {
    sha256_block(h, reinterpret_cast<const unsigned char*>(msg.data()) + off);
  }
  std::string out;
  char byte[3];
  for (const std::uint32_t word : h) {
    for (int s = 24; s >= 0; s -= 8) {
      std::snprintf(byte, sizeof byte, "%02x", (word >> s) & 0xff);
      out += byte;
    }
  }
  return out;
}

std::string ros_type_description_json(std::string_view ros_type) {
  const Type* t = find_type(ros_type);
  if (t == nullptr) return {};
  std::set<std::string_view> refs;  // sorted by name, as rosidl sorts them
  collect_references(*t, refs);
  std::string s =
      "{\"type_description\": " + json_type(*t) + ", \"referenced_type_descriptions\": [";
  bool first = true;
  for (const std::string_view r : refs) {
    s += first ? "" : ", ";
    first = false;
    s += json_type(*find_type(r));
  }
  return s + "]}";
}

std::string ros_type_hash(std::string_view ros_type) {
  const std::string json = ros_type_description_json(ros_type);
  return json.empty() ? std::string() : "RIHS01_" + sha256_hex(json);
}

std::string ros_type_hash_user_data(std::string_view ros_type) {
  const std::string h = ros_type_hash(ros_type);
  return h.empty() ? std::string() : "typehash=" + h + ";";
}

}  // namespace liod::publish
