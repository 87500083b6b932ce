#include "liod/publish/dds_publisher.hpp"

#include <dds/dds.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>
#include <string_view>

#include "diagnostic_msgs.h"
#include "liod/publish/dds_network.hpp"
#include "liod/publish/ros_graph.hpp"
#include "nav_msgs.h"
#include "ros_graph_writer.hpp"
#include "sensor_msgs.h"
#include "tf2_msgs.h"

namespace liod::publish {

namespace {

constexpr std::size_t kStreamCount = 9;
constexpr dds_duration_t kMaxBlockingNs = 100'000'000;  ///< reliable write blocking bound

/// sensor_msgs/PointField datatype FLOAT32.
constexpr std::uint8_t kPointFieldFloat32 = 7;
/// Cloud layout: x y z intensity, float32 each.
constexpr std::uint32_t kCloudFieldCount = 4;
constexpr std::uint32_t kCloudPointStep = kCloudFieldCount * sizeof(float);

std::size_t index(Stream s) {
  return static_cast<std::size_t>(s);
}

std::string dds_error(const char* what, dds_return_t rc) {
  return std::string(what) + " failed: " + dds_strretcode(rc);
}

/// RAII for a dds_qos_t.
struct Qos {
  dds_qos_t* qos = dds_create_qos();
  Qos(bool reliable, std::int32_t depth, bool transient_local = false,
      const std::string& user_data = {}) {
    dds_qset_reliability(qos, reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                         kMaxBlockingNs);
    dds_qset_durability(qos,
                        transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, depth);
    // Explicitly XCDR1: a Fast DDS (ROS 2 default) reader silently drops XCDR2 data.
    const dds_data_representation_id_t rep = DDS_DATA_REPRESENTATION_XCDR1;
    dds_qset_data_representation(qos, 1, &rep);
    if (!user_data.empty()) dds_qset_userdata(qos, user_data.data(), user_data.size());
  }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  ~Qos() { dds_delete_qos(qos); }
};

void set_time(builtin_interfaces_msg_dds__Time_& out, const RosTime& t) {
  out.sec = t.sec;
  out.nanosec = t.nanosec;
}

/// Row-major copy of a 6x6 (ROS order) into a ROS covariance array.
constexpr int kCovarianceSize = RosCovIdx::kDim * RosCovIdx::kDim;
static_assert(sizeof(geometry_msgs_msg_dds__PoseWithCovariance_::covariance) ==
              kCovarianceSize * sizeof(double));

void set_covariance(double (&out)[kCovarianceSize], const Mat6& m) {
  for (int r = 0; r < RosCovIdx::kDim; ++r) {
    for (int c = 0; c < RosCovIdx::kDim; ++c) {
      out[r * RosCovIdx::kDim + c] = m(r, c);
    }
  }
}

char* c_str(const std::string& s) {
  // Cyclone's generated types use char*; dds_write only reads through it.
  return const_cast<char*>(s.c_str());
}

void set_transform(geometry_msgs_msg_dds__Transform_& out, const RigidTransform& T) {
  const Eigen::Quaterniond q = Eigen::Quaterniond(T.R).normalized();
  out.translation = {T.t_m.x(), T.t_m.y(), T.t_m.z()};
  out.rotation = {q.x(), q.y(), q.z(), q.w()};
}

/// A TFMessage whose one transform (parent -> child) is `ts`, reused for every write.
void one_transform(tf2_msgs_msg_dds__TFMessage_& msg, geometry_msgs_msg_dds__TransformStamped_& ts,
                   const std::string& parent, const std::string& child) {
  msg.transforms._buffer = &ts;
  msg.transforms._length = 1;
  msg.transforms._maximum = 1;
  msg.transforms._release = false;
  ts.header.frame_id = c_str(parent);
  ts.child_frame_id = c_str(child);
}

}  // namespace

struct DdsPublisher::Impl {
  PublisherConfig config;
  DdsNetworkPlan network;
  dds_entity_t domain = 0;  ///< 0: the domain existed already (another participant's)
  dds_entity_t participant = 0;
  dds_entity_t discovery_writer = 0;                 ///< ros_discovery_info
  std::array<dds_entity_t, kStreamCount> writers{};  ///< 0: stream disabled
  std::array<std::string, kStreamCount> dds_topics;

  nav_msgs_msg_dds__Odometry_ odometry{};
  tf2_msgs_msg_dds__TFMessage_ tf{};
  geometry_msgs_msg_dds__TransformStamped_ tf_transform{};
  tf2_msgs_msg_dds__TFMessage_ tf_static{};
  std::array<geometry_msgs_msg_dds__TransformStamped_, 2> tf_static_transforms{};
  nav_msgs_msg_dds__Path_ path{};
  std::vector<geometry_msgs_msg_dds__PoseStamped_> path_poses;  ///< capacity path_max_poses
  sensor_msgs_msg_dds__PointCloud2_ cloud{};
  std::array<std::string, kCloudFieldCount> cloud_field_names{"x", "y", "z", "intensity"};
  std::array<sensor_msgs_msg_dds__PointField_, kCloudFieldCount> cloud_fields{};
  std::vector<std::uint8_t> cloud_data;
  diagnostic_msgs_msg_dds__DiagnosticArray_ diagnostics{};
  std::vector<diagnostic_msgs_msg_dds__DiagnosticStatus_> diagnostic_status;
  std::vector<diagnostic_msgs_msg_dds__KeyValue_> diagnostic_values;
  std::string empty_frame;
  tf2_msgs_msg_dds__TFMessage_ tf_map{};
  geometry_msgs_msg_dds__TransformStamped_ tf_map_transform{};
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ map_pose{};
  dds_entity_t initial_pose_reader = 0;
  std::shared_ptr<PoseRequestSlot> pose_requests;

  ~Impl() {
    if (participant > 0) dds_delete(participant);
    // The domain goes with its last participant (a reader of this process may still use it).
    if (domain > 0 && dds_get_children(domain, nullptr, 0) == 0) dds_delete(domain);
  }

  std::expected<void, std::string> add_stream(Stream s, const std::string& ros_topic,
                                              const char* key, const dds_topic_descriptor_t* desc,
                                              std::string_view ros_type, bool reliable,
                                              std::int32_t depth, bool transient_local = false) {
    auto name = to_dds_topic_name(ros_topic);
    if (!name) return std::unexpected(std::string(key) + ": " + name.error());
    const Qos qos(reliable, depth, transient_local, ros_type_hash_user_data(ros_type));
    const dds_entity_t topic = dds_create_topic(participant, desc, name->c_str(), qos.qos, nullptr);
    if (topic < 0) return std::unexpected(dds_error(("creating topic " + *name).c_str(), topic));
    const dds_entity_t writer = dds_create_writer(participant, topic, qos.qos, nullptr);
    if (writer < 0) return std::unexpected(dds_error(("creating writer " + *name).c_str(), writer));
    writers[index(s)] = writer;
    dds_topics[index(s)] = std::move(*name);
    return {};
  }

  std::expected<void, std::string> write(Stream s, const void* sample) const {
    const dds_return_t rc = dds_write(writers[index(s)], sample);
    if (rc < 0)
      return std::unexpected(dds_error(("dds_write " + dds_topics[index(s)]).c_str(), rc));
    return {};
  }

  std::expected<void, std::string> publish_odometry(Stream s, const OdometryMessage& msg) {
    const auto t = to_ros_time(msg.stamp_ns);
    if (!t) return std::unexpected(t.error());
    nav_msgs_msg_dds__Odometry_& o = odometry;
    set_time(o.header.stamp, *t);
    o.header.frame_id = c_str(config.odom_frame);
    o.child_frame_id = c_str(config.base_frame);
    auto& pose = o.pose.pose;
    pose.position = {msg.p_odom_base_m.x(), msg.p_odom_base_m.y(), msg.p_odom_base_m.z()};
    pose.orientation = {msg.q_odom_base.x(), msg.q_odom_base.y(), msg.q_odom_base.z(),
                        msg.q_odom_base.w()};
    set_covariance(o.pose.covariance, msg.pose_covariance);
    auto& twist = o.twist.twist;
    twist.linear = {msg.v_base_mps.x(), msg.v_base_mps.y(), msg.v_base_mps.z()};
    twist.angular = {msg.w_base_radps.x(), msg.w_base_radps.y(), msg.w_base_radps.z()};
    set_covariance(o.twist.covariance, msg.twist_covariance);
    return write(s, &o);
  }

  std::expected<void, std::string> add_frame_streams();
  std::expected<void, std::string> add_initial_pose_reader();
  void init_frame_samples();
  void init_samples();
  std::expected<void, std::string> publish_cloud(Stream s, const std::string& frame,
                                                 StampNs stamp_ns,
                                                 std::span<const Eigen::Vector3f> points_m,
                                                 std::span<const float> intensity);
};

/// The streams of the robot's frames: tf_static (transient local, keep last 1, as tf2_ros's
/// StaticTransformBroadcaster), the path and the body-frame cloud (the cloud's QoS).
/// Cyclone's listener (its own thread): every new sample on initial_pose_topic into the slot.
static void on_initial_pose(dds_entity_t reader, void* arg) {
  auto* slot = static_cast<PoseRequestSlot*>(arg);
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_* sample = nullptr;
  void* samples[1] = {nullptr};
  dds_sample_info_t info[1];
  for (;;) {
    const dds_return_t n = dds_take(reader, samples, info, 1, 1);
    if (n <= 0) break;
    sample = static_cast<geometry_msgs_msg_dds__PoseWithCovarianceStamped_*>(samples[0]);
    if (info[0].valid_data) {
      PoseRequest r;
      r.stamp_ns = from_ros_time(sample->header.stamp.sec, sample->header.stamp.nanosec);
      r.frame_id = sample->header.frame_id != nullptr ? sample->header.frame_id : "";
      const auto& p = sample->pose.pose;
      r.position_m = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
      r.orientation =
          Eigen::Quaterniond(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z);
      for (int i = 0; i < kCovarianceSize; ++i) {
        r.covariance(i / RosCovIdx::kDim, i % RosCovIdx::kDim) = sample->pose.covariance[i];
      }
      slot->put(std::move(r));
    }
    dds_return_loan(reader, samples, n);
    samples[0] = nullptr;
  }
}

std::expected<void, std::string> DdsPublisher::Impl::add_initial_pose_reader() {
  auto name = to_dds_topic_name(config.initial_pose_topic);
  if (!name) return std::unexpected("initial_pose_topic: " + name.error());
  const Qos qos(false, 1);
  const dds_entity_t topic =
      dds_create_topic(participant, &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc,
                       name->c_str(), qos.qos, nullptr);
  if (topic < 0) return std::unexpected(dds_error(("creating topic " + *name).c_str(), topic));
  pose_requests = std::make_shared<PoseRequestSlot>();
  dds_listener_t* listener = dds_create_listener(pose_requests.get());
  dds_lset_data_available(listener, on_initial_pose);
  initial_pose_reader = dds_create_reader(participant, topic, qos.qos, listener);
  dds_delete_listener(listener);
  if (initial_pose_reader < 0) {
    return std::unexpected(dds_error(("creating reader " + *name).c_str(), initial_pose_reader));
  }
  return {};
}

std::expected<void, std::string> DdsPublisher::Impl::add_frame_streams() {
  if (config.publish_tf_static) {
    if (config.imu_frame.empty() || config.lidar_frame.empty() ||
        config.imu_frame == config.base_frame || config.lidar_frame == config.base_frame ||
        config.imu_frame == config.lidar_frame) {
      return std::unexpected(
          "tf_static needs base_frame, imu_frame and lidar_frame distinct and not empty "
          "(base_frame '" +
          config.base_frame + "', imu_frame '" + config.imu_frame + "', lidar_frame '" +
          config.lidar_frame + "')");
    }
    if (auto r =
            add_stream(Stream::kTfStatic, config.tf_static_topic, "tf_static_topic",
                       &tf2_msgs_msg_dds__TFMessage__desc, "tf2_msgs/msg/TFMessage", true, 1, true);
        !r) {
      return r;
    }
  }
  if (config.publish_path) {
    if (config.path_max_poses < 1) {
      return std::unexpected("path_max_poses " + std::to_string(config.path_max_poses) +
                             " must be >= 1");
    }
    if (auto r = add_stream(Stream::kPath, config.path_topic, "path_topic",
                            &nav_msgs_msg_dds__Path__desc, "nav_msgs/msg/Path", true, 1);
        !r) {
      return r;
    }
    path_poses.reserve(static_cast<std::size_t>(config.path_max_poses));
  }
  if (config.publish_map) {
    if (config.map_frame.empty() || config.map_frame == config.odom_frame) {
      return std::unexpected("map_frame '" + config.map_frame +
                             "' must be a frame other than odom_frame");
    }
    if (auto r = add_stream(Stream::kMapPose, config.map_pose_topic, "map_pose_topic",
                            &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc,
                            "geometry_msgs/msg/PoseWithCovarianceStamped", true, config.qos_depth);
        !r) {
      return r;
    }
    if (config.subscribe_initial_pose) {
      if (auto r = add_initial_pose_reader(); !r) return r;
    }
  }
  if (config.publish_cloud_body) {
    if (auto r = add_stream(Stream::kCloudBody, config.cloud_body_topic, "cloud_body_topic",
                            &sensor_msgs_msg_dds__PointCloud2__desc, "sensor_msgs/msg/PointCloud2",
                            config.cloud_reliable, config.cloud_qos_depth);
        !r) {
      return r;
    }
  }
  return {};
}

void DdsPublisher::Impl::init_frame_samples() {
  tf_static.transforms._buffer = tf_static_transforms.data();
  tf_static.transforms._length = static_cast<std::uint32_t>(tf_static_transforms.size());
  tf_static.transforms._maximum = tf_static.transforms._length;
  tf_static.transforms._release = false;
  tf_static_transforms[0].header.frame_id = c_str(config.base_frame);
  tf_static_transforms[0].child_frame_id = c_str(config.imu_frame);
  tf_static_transforms[1].header.frame_id = c_str(config.base_frame);
  tf_static_transforms[1].child_frame_id = c_str(config.lidar_frame);
  path.header.frame_id = c_str(config.odom_frame);
}

DdsPublisher::DdsPublisher(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DdsPublisher::DdsPublisher(DdsPublisher&&) noexcept = default;
DdsPublisher& DdsPublisher::operator=(DdsPublisher&&) noexcept = default;
DdsPublisher::~DdsPublisher() = default;

/// Fixed parts of the reused samples (frame ids, the cloud's fields, the single-transform
/// messages).
void DdsPublisher::Impl::init_samples() {
  Impl& m = *this;
  one_transform(m.tf, m.tf_transform, m.config.odom_frame, m.config.base_frame);
  for (std::uint32_t i = 0; i < kCloudFieldCount; ++i) {
    m.cloud_fields[i] = {c_str(m.cloud_field_names[i]), i * std::uint32_t{sizeof(float)},
                         kPointFieldFloat32, 1};
  }
  m.cloud.header.frame_id = c_str(m.config.odom_frame);
  m.cloud.height = 1;
  m.cloud.fields._buffer = m.cloud_fields.data();
  m.cloud.fields._length = kCloudFieldCount;
  m.cloud.fields._maximum = kCloudFieldCount;
  m.cloud.fields._release = false;
  m.cloud.is_bigendian = false;
  m.cloud.point_step = kCloudPointStep;
  m.cloud.is_dense = true;
  m.diagnostics.header.frame_id = c_str(m.empty_frame);  // as ROS diagnostic publishers do
  one_transform(m.tf_map, m.tf_map_transform, m.config.map_frame, m.config.odom_frame);
  m.map_pose.header.frame_id = c_str(m.config.map_frame);
  m.init_frame_samples();
}

std::expected<DdsPublisher, std::string> DdsPublisher::create(const PublisherConfig& config) {
  const auto interfaces = list_network_interfaces();
  return create(config, DdsEnvironment::from_process(), interfaces);
}

std::expected<DdsPublisher, std::string> DdsPublisher::create(
    const PublisherConfig& config, const DdsEnvironment& env,
    std::span<const NetworkInterfaceInfo> interfaces) {
  auto network = plan_dds_network(config, env, interfaces);
  if (!network) return std::unexpected(network.error());
  if (config.qos_depth < 1) {
    return std::unexpected("qos_depth " + std::to_string(config.qos_depth) + " must be >= 1");
  }
  if (config.cloud_qos_depth < 1) {
    return std::unexpected("cloud_qos_depth " + std::to_string(config.cloud_qos_depth) +
                           " must be >= 1");
  }
  if (config.odom_frame.empty() || config.base_frame.empty()) {
    return std::unexpected("odom_frame and base_frame must not be empty (odom_frame '" +
                           config.odom_frame + "', base_frame '" + config.base_frame + "')");
  }
  if (config.publish_imu_rate) {
    const auto a = to_dds_topic_name(config.odometry_topic);
    const auto b = to_dds_topic_name(config.imu_rate_topic);
    if (a && b && *a == *b) {
      return std::unexpected("imu_rate_topic '" + config.imu_rate_topic +
                             "' is the same topic as odometry_topic '" + config.odometry_topic +
                             "': the two streams need distinct topics");
    }
  }
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  impl->network = std::move(*network);
  const std::uint32_t domain_id = impl->network.domain_id;
  auto domain = create_dds_domain(impl->network);
  if (!domain) return std::unexpected(domain.error());
  impl->domain = *domain;
  if (impl->domain == 0) {
    impl->network.warnings.push_back(
        "DDS domain " + std::to_string(domain_id) +
        " already existed in this process: its configuration applies, not the plan's");
  }
  {
    dds_qos_t* pqos = dds_create_qos();
    dds_qset_userdata(pqos, kParticipantUserData.data(), kParticipantUserData.size());
    impl->participant = dds_create_participant(domain_id, pqos, nullptr);
    dds_delete_qos(pqos);
  }
  if (impl->participant < 0) {
    const dds_return_t rc = impl->participant;
    impl->participant = 0;
    return std::unexpected(dds_error(
        ("creating a DDS participant in domain " + std::to_string(domain_id)).c_str(), rc));
  }
  const std::int32_t depth = config.qos_depth;
  if (auto r =
          impl->add_stream(Stream::kOdometry, config.odometry_topic, "odometry_topic",
                           &nav_msgs_msg_dds__Odometry__desc, "nav_msgs/msg/Odometry", true, depth);
      !r) {
    return std::unexpected(r.error());
  }
  if (config.publish_imu_rate) {
    if (auto r = impl->add_stream(Stream::kImuRateOdometry, config.imu_rate_topic, "imu_rate_topic",
                                  &nav_msgs_msg_dds__Odometry__desc, "nav_msgs/msg/Odometry", true,
                                  depth);
        !r) {
      return std::unexpected(r.error());
    }
  }
  if (config.publish_tf) {
    if (auto r = impl->add_stream(Stream::kTf, config.tf_topic, "tf_topic",
                                  &tf2_msgs_msg_dds__TFMessage__desc, "tf2_msgs/msg/TFMessage",
                                  true, depth);
        !r) {
      return std::unexpected(r.error());
    }
  }
  if (config.publish_cloud) {
    if (auto r =
            impl->add_stream(Stream::kCloud, config.cloud_topic, "cloud_topic",
                             &sensor_msgs_msg_dds__PointCloud2__desc, "sensor_msgs/msg/PointCloud2",
                             config.cloud_reliable, config.cloud_qos_depth);
        !r) {
      return std::unexpected(r.error());
    }
  }
  if (config.publish_diagnostics) {
    if (auto r =
            impl->add_stream(Stream::kDiagnostics, config.diagnostics_topic, "diagnostics_topic",
                             &diagnostic_msgs_msg_dds__DiagnosticArray__desc,
                             "diagnostic_msgs/msg/DiagnosticArray", true, depth);
        !r) {
      return std::unexpected(r.error());
    }
  }
  if (auto r = impl->add_frame_streams(); !r) return std::unexpected(r.error());

  auto discovery = detail::write_ros_discovery_info(impl->participant, impl->writers);
  if (!discovery) return std::unexpected(discovery.error());
  impl->discovery_writer = *discovery;

  impl->init_samples();
  return DdsPublisher(std::move(impl));
}

std::expected<void, std::string> DdsPublisher::publish_odometry(const OdometryMessage& msg) {
  return impl_->publish_odometry(Stream::kOdometry, msg);
}

std::expected<void, std::string> DdsPublisher::publish_imu_rate_odometry(
    const OdometryMessage& msg) {
  if (impl_->writers[index(Stream::kImuRateOdometry)] == 0) return {};
  return impl_->publish_odometry(Stream::kImuRateOdometry, msg);
}

std::expected<void, std::string> DdsPublisher::publish_tf(const OdometryMessage& msg) {
  if (impl_->writers[index(Stream::kTf)] == 0) return {};
  const auto t = to_ros_time(msg.stamp_ns);
  if (!t) return std::unexpected(t.error());
  auto& ts = impl_->tf_transform;
  set_time(ts.header.stamp, *t);
  ts.transform.translation = {msg.p_odom_base_m.x(), msg.p_odom_base_m.y(), msg.p_odom_base_m.z()};
  ts.transform.rotation = {msg.q_odom_base.x(), msg.q_odom_base.y(), msg.q_odom_base.z(),
                           msg.q_odom_base.w()};
  return impl_->write(Stream::kTf, &impl_->tf);
}

std::expected<void, std::string> DdsPublisher::publish_map_tf(StampNs stamp_ns,
                                                              const RigidTransform& T_map_odom) {
  if (!impl_->config.publish_map || impl_->writers[index(Stream::kTf)] == 0) return {};
  const auto t = to_ros_time(stamp_ns);
  if (!t) return std::unexpected(t.error());
  set_time(impl_->tf_map_transform.header.stamp, *t);
  set_transform(impl_->tf_map_transform.transform, T_map_odom);
  return impl_->write(Stream::kTf, &impl_->tf_map);
}

std::expected<void, std::string> DdsPublisher::publish_map_pose(StampNs stamp_ns,
                                                                const RigidTransform& T_map_base,
                                                                const Mat6& covariance) {
  if (impl_->writers[index(Stream::kMapPose)] == 0) return {};
  const auto t = to_ros_time(stamp_ns);
  if (!t) return std::unexpected(t.error());
  auto& m = impl_->map_pose;
  set_time(m.header.stamp, *t);
  const Eigen::Quaterniond q = Eigen::Quaterniond(T_map_base.R).normalized();
  m.pose.pose.position = {T_map_base.t_m.x(), T_map_base.t_m.y(), T_map_base.t_m.z()};
  m.pose.pose.orientation = {q.x(), q.y(), q.z(), q.w()};
  set_covariance(m.pose.covariance, covariance);
  return impl_->write(Stream::kMapPose, &m);
}

std::shared_ptr<PoseRequestSlot> DdsPublisher::pose_requests() const {
  return impl_->pose_requests;
}

std::expected<void, std::string> DdsPublisher::publish_cloud(
    StampNs stamp_ns, std::span<const Eigen::Vector3f> points_odom_m,
    std::span<const float> intensity) {
  return impl_->publish_cloud(Stream::kCloud, impl_->config.odom_frame, stamp_ns, points_odom_m,
                              intensity);
}

std::expected<void, std::string> DdsPublisher::publish_cloud_body(
    StampNs stamp_ns, std::span<const Eigen::Vector3f> points_base_m,
    std::span<const float> intensity) {
  return impl_->publish_cloud(Stream::kCloudBody, impl_->config.base_frame, stamp_ns, points_base_m,
                              intensity);
}

std::expected<void, std::string> DdsPublisher::Impl::publish_cloud(
    Stream s, const std::string& frame, StampNs stamp_ns,
    std::span<const Eigen::Vector3f> points_odom_m, std::span<const float> intensity) {
  if (writers[index(s)] == 0) return {};
  if (!intensity.empty() && intensity.size() != points_odom_m.size()) {
    return std::unexpected("publish_cloud: " + std::to_string(intensity.size()) +
                           " intensities for " + std::to_string(points_odom_m.size()) +
                           " points (give none or one per point)");
  }
  constexpr std::size_t kMaxPoints = std::numeric_limits<std::uint32_t>::max() / kCloudPointStep;
  if (points_odom_m.size() > kMaxPoints) {
    return std::unexpected("publish_cloud: " + std::to_string(points_odom_m.size()) +
                           " points exceed the PointCloud2 size limit " +
                           std::to_string(kMaxPoints));
  }
  const auto t = to_ros_time(stamp_ns);
  if (!t) return std::unexpected(t.error());
  Impl& m = *this;
  const std::size_t n = points_odom_m.size();
  m.cloud_data.resize(n * kCloudPointStep);  // keeps its capacity: no allocation once grown
  std::uint8_t* out = m.cloud_data.data();
  for (std::size_t i = 0; i < n; ++i) {
    const std::array<float, kCloudFieldCount> v{points_odom_m[i].x(), points_odom_m[i].y(),
                                                points_odom_m[i].z(),
                                                intensity.empty() ? 0.0f : intensity[i]};
    std::memcpy(out + i * kCloudPointStep, v.data(), kCloudPointStep);  // little-endian host
  }
  set_time(m.cloud.header.stamp, *t);
  m.cloud.header.frame_id = c_str(frame);
  m.cloud.width = static_cast<std::uint32_t>(n);
  m.cloud.row_step = static_cast<std::uint32_t>(n) * kCloudPointStep;
  m.cloud.data._buffer = m.cloud_data.data();
  m.cloud.data._length = static_cast<std::uint32_t>(m.cloud_data.size());
  m.cloud.data._maximum = static_cast<std::uint32_t>(m.cloud_data.size());
  m.cloud.data._release = false;
  return m.write(s, &m.cloud);
}

std::expected<void, std::string> DdsPublisher::publish_tf_static(StampNs stamp_ns,
                                                                 const StaticFrames& frames) {
  if (impl_->writers[index(Stream::kTfStatic)] == 0) return {};
  const auto t = to_ros_time(stamp_ns);
  if (!t) return std::unexpected(t.error());
  auto& ts = impl_->tf_static_transforms;
  for (auto& x : ts) set_time(x.header.stamp, *t);
  set_transform(ts[0].transform, frames.T_base_imu);
  set_transform(ts[1].transform, frames.T_base_lidar);
  return impl_->write(Stream::kTfStatic, &impl_->tf_static);
}

std::expected<void, std::string> DdsPublisher::publish_path(StampNs stamp_ns,
                                                            std::span<const StampedPose> poses) {
  Impl& m = *impl_;
  if (m.writers[index(Stream::kPath)] == 0) return {};
  if (poses.size() > m.path_poses.capacity()) {
    return std::unexpected("publish_path: " + std::to_string(poses.size()) +
                           " poses exceed path_max_poses " +
                           std::to_string(m.config.path_max_poses));
  }
  const auto t = to_ros_time(stamp_ns);
  if (!t) return std::unexpected(t.error());
  m.path_poses.resize(poses.size());  // within the reserved capacity: no allocation
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const auto pt = to_ros_time(poses[i].stamp_ns);
    if (!pt) return std::unexpected(pt.error());
    auto& out = m.path_poses[i];
    set_time(out.header.stamp, *pt);
    out.header.frame_id = c_str(m.config.odom_frame);
    const StampedPose& p = poses[i];
    out.pose.position = {p.p.x(), p.p.y(), p.p.z()};
    out.pose.orientation = {p.q.x(), p.q.y(), p.q.z(), p.q.w()};
  }
  set_time(m.path.header.stamp, *t);
  m.path.poses._buffer = m.path_poses.data();
  m.path.poses._length = static_cast<std::uint32_t>(poses.size());
  m.path.poses._maximum = static_cast<std::uint32_t>(poses.size());
  m.path.poses._release = false;
  return m.write(Stream::kPath, &m.path);
}

std::expected<void, std::string> DdsPublisher::publish_diagnostics(
    StampNs stamp_ns, std::span<const DiagnosticEntry> entries) {
  if (impl_->writers[index(Stream::kDiagnostics)] == 0) return {};
  const auto t = to_ros_time(stamp_ns);
  if (!t) return std::unexpected(t.error());
  Impl& m = *impl_;
  std::size_t value_count = 0;
  for (const auto& e : entries) value_count += e.values.size();
  // Sized first so that the pointers taken below stay valid; capacity is kept between calls.
  m.diagnostic_status.resize(entries.size());
  m.diagnostic_values.resize(value_count);
  std::size_t v = 0;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const DiagnosticEntry& e = entries[i];
    auto& s = m.diagnostic_status[i];
    s.level = static_cast<std::uint8_t>(e.level);
    s.name = c_str(e.name);
    s.message = c_str(e.message);
    s.hardware_id = c_str(e.hardware_id);
    s.values._buffer = m.diagnostic_values.data() + v;
    s.values._length = static_cast<std::uint32_t>(e.values.size());
    s.values._maximum = s.values._length;
    s.values._release = false;
    for (const auto& [key, value] : e.values) {
      m.diagnostic_values[v++] = {c_str(key), c_str(value)};
    }
  }
  set_time(m.diagnostics.header.stamp, *t);
  m.diagnostics.status._buffer = m.diagnostic_status.data();
  m.diagnostics.status._length = static_cast<std::uint32_t>(entries.size());
  m.diagnostics.status._maximum = m.diagnostics.status._length;
  m.diagnostics.status._release = false;
  return m.write(Stream::kDiagnostics, &m.diagnostics);
}

std::size_t DdsPublisher::matched_subscribers(Stream stream) const {
  const dds_entity_t w = impl_->writers[index(stream)];
  if (w == 0) return 0;
  dds_publication_matched_status_t st{};
  if (dds_get_publication_matched_status(w, &st) < 0) return 0;
  return st.current_count;
}

bool DdsPublisher::wait_for_subscribers(Stream stream, std::size_t count,
                                        std::chrono::nanoseconds timeout) const {
  const dds_entity_t w = impl_->writers[index(stream)];
  if (w == 0) return count == 0;
  const dds_entity_t ws = dds_create_waitset(impl_->participant);
  if (ws < 0) return false;
  dds_set_status_mask(w, DDS_PUBLICATION_MATCHED_STATUS);
  dds_waitset_attach(ws, w, w);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  bool matched = false;
  for (;;) {
    dds_publication_matched_status_t st{};
    if (dds_get_publication_matched_status(w, &st) < 0) break;  // also resets the trigger
    if (st.current_count >= count) {
      matched = true;
      break;
    }
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::nanoseconds::zero()) break;
    dds_waitset_wait(ws, nullptr, 0,
                     std::chrono::duration_cast<std::chrono::nanoseconds>(left).count());
  }
  dds_delete(ws);
  return matched;
}

bool DdsPublisher::flush(std::chrono::nanoseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  bool ok = true;
  for (std::size_t i = 0; i < kStreamCount; ++i) {
    if (impl_->writers[i] == 0) continue;
    const bool cloud =
        static_cast<Stream>(i) == Stream::kCloud || static_cast<Stream>(i) == Stream::kCloudBody;
    if (cloud && !impl_->config.cloud_reliable) continue;
    const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(
        deadline - std::chrono::steady_clock::now());
    const dds_return_t rc =
        dds_wait_for_acks(impl_->writers[i], std::max<std::int64_t>(left.count(), 0));
    ok = ok && rc == DDS_RETCODE_OK;
  }
  return ok;
}

std::array<std::uint8_t, 16> DdsPublisher::participant_gid() const {
  std::array<std::uint8_t, 16> gid{};
  dds_guid_t guid{};
  if (dds_get_guid(impl_->participant, &guid) == DDS_RETCODE_OK) {
    std::memcpy(gid.data(), guid.v, gid.size());
  }
  return gid;
}

const DdsNetworkPlan& DdsPublisher::network() const {
  return impl_->network;
}

const std::string& DdsPublisher::dds_topic(Stream stream) const {
  return impl_->dds_topics[index(stream)];
}

}  // namespace liod::publish
