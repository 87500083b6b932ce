#pragma once
/// @file dds_publisher.hpp
/// liod's ROS 2 compatible DDS output over Cyclone DDS (C API). A ROS 2 node on either Cyclone or
/// Fast DDS subscribes with no bridge: DDS topic "rt/<ros topic>", type names
/// `<pkg>::msg::dds_::<Msg>_` from our own IDL (src/publish/idl), final types in XCDR1.
///
/// Streams and their QoS (a ROS 2 subscription with the default QoS profile - reliable, volatile,
/// keep last - matches every stream except the cloud when it is best-effort, which needs the
/// SensorDataQoS profile on the ROS side):
///   odometry            nav_msgs/Odometry            reliable, volatile, keep last qos_depth
///   IMU-rate odometry   nav_msgs/Odometry            reliable, volatile, keep last qos_depth
///   tf                  tf2_msgs/TFMessage           reliable, volatile, keep last qos_depth
///   cloud               sensor_msgs/PointCloud2      best effort (or reliable), volatile, last 1..
///   cloud in base frame sensor_msgs/PointCloud2      as the cloud
///   tf_static           tf2_msgs/TFMessage           reliable, transient local, keep last 1
///   path                nav_msgs/Path                reliable, volatile, keep last 1
///   diagnostics         diagnostic_msgs/DiagnosticArray  reliable, volatile, keep last qos_depth
///   map pose            geometry_msgs/PoseWithCovarianceStamped  reliable, volatile, keep last
///                       qos_depth (on a prior map; map -> odom goes on tf)
/// and one reader: initial_pose_topic, geometry_msgs/PoseWithCovarianceStamped, best effort (so it
/// matches RViz's reliable writer and best-effort ones), keep last 1.
///
/// Allocation: every message struct and the cloud byte buffer live in the publisher and are
/// reused; strings point at the config's and the caller's std::string storage (no copies). After
/// the first message of each kind (and once the cloud/diagnostics buffers reached their largest
/// size) publishing performs no C++ heap allocation (test_dds_publisher_alloc). Cyclone itself
/// mallocs the serialised sample (serdata) of each write: 2 malloc calls per write measured on the
/// publishing thread; that is inside the DDS library.
///
/// Blocking: a reliable write blocks (at most 100 ms, then an error) only when Cyclone's writer
/// history holds more unacknowledged data than its WhcHigh limit (500 kB by default); with
/// keep-last depths that is bounded by depth x message size, so a stalled or vanished subscriber
/// does not block the publisher (test_liod_echo: 2000 writes to a SIGSTOPped subscriber).
///
/// ROS graph (ros_graph.hpp): participant USER_DATA `enclave=/;`, each writer's USER_DATA
/// `typehash=RIHS01_...;`, and the `ros_discovery_info` topic naming node /liod and its writers,
/// as rmw_cyclonedds writes them: `ros2 node list` shows /liod, `ros2 topic info -v` its topics
/// (Iron, Jazzy and later; on Humble the topics work, the node is not listed).
///
/// Network (dds_network.hpp): the domain, interface, multicast and peers come from the config,
/// ROS_DOMAIN_ID and CYCLONEDDS_URI; network() says what was decided and where from.
///
/// Thread-safety: not thread-safe; one publisher thread owns the object (it may be moved to that
/// thread). Different DdsPublisher objects are independent.

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "liod/publish/dds_network.hpp"
#include "liod/publish/frames.hpp"
#include "liod/publish/odometry_message.hpp"
#include "liod/publish/publisher_config.hpp"
#include "liod/types/stamp.hpp"

namespace liod::publish {

/// The streams, for match queries.
enum class Stream : std::uint8_t {
  kOdometry,
  kImuRateOdometry,
  kTf,
  kCloud,
  kDiagnostics,
  kTfStatic,
  kPath,
  kCloudBody,
  kMapPose
};

/// A pose guess read from initial_pose_topic (geometry_msgs/PoseWithCovarianceStamped): the
/// base's pose in header.frame_id with its covariance (RosCovIdx order).
struct PoseRequest {
  StampNs stamp_ns = 0;
  std::string frame_id;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  Mat6 covariance = Mat6::Zero();
};

/// The latest pose request, handed from the DDS listener thread to whoever takes it (the
/// estimator). Thread-safe; a newer request replaces one not yet taken (counted).
class PoseRequestSlot {
 public:
  void put(PoseRequest r) {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (pending_) ++replaced_;
    request_ = std::move(r);
    pending_ = true;
    ++received_;
    has_.store(true, std::memory_order_release);
  }
  /// False when nothing is pending (a relaxed load, then the lock only when there is).
  bool take(PoseRequest& out) {
    if (!has_.load(std::memory_order_acquire)) return false;
    const std::lock_guard<std::mutex> lock(mutex_);
    if (!pending_) return false;
    out = std::move(request_);
    pending_ = false;
    has_.store(false, std::memory_order_release);
    return true;
  }
  std::uint64_t received() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return received_;
  }
  std::uint64_t replaced() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return replaced_;
  }

 private:
  mutable std::mutex mutex_;
  std::atomic<bool> has_{false};
  PoseRequest request_;
  bool pending_ = false;
  std::uint64_t received_ = 0;
  std::uint64_t replaced_ = 0;
};

/// One diagnostic_msgs/DiagnosticStatus.
struct DiagnosticEntry {
  enum class Level : std::uint8_t { kOk = 0, kWarn = 1, kError = 2, kStale = 3 };
  Level level = Level::kOk;
  std::string name;         ///< e.g. "liod: estimator"
  std::string message;      ///< one human-readable line
  std::string hardware_id;  ///< e.g. the sensor's serial number, may be empty
  std::vector<std::pair<std::string, std::string>> values;  ///< key, value
};

class DdsPublisher {
 public:
  /// Creates the domain (plan_dds_network, create_dds_domain), the participant, topics and
  /// writers of the enabled streams and ros_discovery_info. Errors name the config field or
  /// environment variable and value (bad topic name, depth, domain, interface) or the DDS call
  /// that failed. Reads ROS_DOMAIN_ID, CYCLONEDDS_URI and the host's interfaces.
  static std::expected<DdsPublisher, std::string> create(const PublisherConfig& config);
  /// The same with the environment and the interfaces given.
  static std::expected<DdsPublisher, std::string> create(
      const PublisherConfig& config, const DdsEnvironment& env,
      std::span<const NetworkInterfaceInfo> interfaces);

  DdsPublisher(DdsPublisher&&) noexcept;
  DdsPublisher& operator=(DdsPublisher&&) noexcept;
  ~DdsPublisher();  ///< deletes the participant (and with it every writer)
  // A moved-from DdsPublisher may only be destroyed or assigned to.

  /// nav_msgs/Odometry on odometry_topic: header (stamp, odom_frame), child_frame_id = base_frame.
  std::expected<void, std::string> publish_odometry(const OdometryMessage& msg);
  /// The same message type on imu_rate_topic (no-op when publish_imu_rate is false).
  std::expected<void, std::string> publish_imu_rate_odometry(const OdometryMessage& msg);
  /// tf2_msgs/TFMessage with one transform odom_frame -> base_frame (the pose of msg, i.e. of the
  /// base, not the IMU; no-op when publish_tf is false).
  std::expected<void, std::string> publish_tf(const OdometryMessage& msg);
  /// On a prior map (publish_map): tf2_msgs/TFMessage with one transform map_frame ->
  /// odom_frame (T_map_odom: where odom lies in the map; REP-105) on tf_topic, and the base's
  /// pose in map_frame with its covariance (RosCovIdx order, map axes) as
  /// geometry_msgs/PoseWithCovarianceStamped on map_pose_topic. No-ops without publish_map (the
  /// transform also without publish_tf).
  std::expected<void, std::string> publish_map_tf(StampNs stamp_ns,
                                                  const RigidTransform& T_map_odom);
  std::expected<void, std::string> publish_map_pose(StampNs stamp_ns,
                                                    const RigidTransform& T_map_base,
                                                    const Mat6& covariance);
  /// With publish_map and subscribe_initial_pose: the slot the initial_pose_topic reader fills
  /// (from Cyclone's listener thread); null otherwise. It outlives this object while shared.
  std::shared_ptr<PoseRequestSlot> pose_requests() const;

  /// sensor_msgs/PointCloud2, frame odom_frame, height 1, fields x y z intensity (float32,
  /// little endian, point_step 16). `intensity` is empty (published as 0) or one per point.
  /// No-op when publish_cloud is false.
  std::expected<void, std::string> publish_cloud(StampNs stamp_ns,
                                                 std::span<const Eigen::Vector3f> points_odom_m,
                                                 std::span<const float> intensity = {});
  /// The registered scan in base_frame on cloud_body_topic (as publish_cloud; no-op when
  /// publish_cloud_body is false).
  std::expected<void, std::string> publish_cloud_body(
      StampNs stamp_ns, std::span<const Eigen::Vector3f> points_base_m,
      std::span<const float> intensity = {});
  /// tf2_msgs/TFMessage with base_frame -> imu_frame (frames.T_base_imu) and base_frame ->
  /// lidar_frame (frames.T_base_lidar) on tf_static_topic; written once, the writer keeps it for
  /// subscribers that join later (transient local). No-op when publish_tf_static is false.
  std::expected<void, std::string> publish_tf_static(StampNs stamp_ns, const StaticFrames& frames);
  /// nav_msgs/Path in odom_frame: one geometry_msgs/PoseStamped per pose (its own stamp), header
  /// stamp `stamp_ns`. At most path_max_poses poses (more is an error); no-op when publish_path is
  /// false. No allocation: the message's pose array is reserved at create().
  std::expected<void, std::string> publish_path(StampNs stamp_ns,
                                                std::span<const StampedPose> poses);
  /// diagnostic_msgs/DiagnosticArray with one status per entry (no-op when publish_diagnostics is
  /// false). The entries' strings are referenced, not copied, during the call.
  std::expected<void, std::string> publish_diagnostics(StampNs stamp_ns,
                                                       std::span<const DiagnosticEntry> entries);

  /// Subscriptions currently matched on a stream (0 for a disabled stream).
  std::size_t matched_subscribers(Stream stream) const;
  /// Blocks until at least `count` subscriptions matched `stream` or the timeout passed (a DDS
  /// waitset on the publication-matched status, no polling). True when matched.
  bool wait_for_subscribers(Stream stream, std::size_t count,
                            std::chrono::nanoseconds timeout) const;
  /// Blocks until every reliable subscriber acknowledged all samples written so far, or the
  /// timeout passed (e.g. before shutdown, so the last pose is delivered). True when all acked.
  bool flush(std::chrono::nanoseconds timeout) const;

  /// The participant's GUID, which is its ROS 2 GID (ros_discovery_info); zeros if unavailable.
  std::array<std::uint8_t, 16> participant_gid() const;

  /// The network settings in use, their sources and the warnings found (log them).
  const DdsNetworkPlan& network() const;

  /// The DDS topic name of a stream ("rt/liod/odometry"), empty for a disabled stream.
  const std::string& dds_topic(Stream stream) const;

 private:
  struct Impl;
  explicit DdsPublisher(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace liod::publish
