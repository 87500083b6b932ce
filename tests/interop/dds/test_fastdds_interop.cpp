// Interop with Fast DDS, the default middleware of ROS 2: a Fast DDS subscriber with types that
// fastddsgen generated from the same IDL (as a ROS 2 node on rmw_fastrtps would see liod) receives
// nav_msgs/Odometry and tf2_msgs/TFMessage from DdsPublisher (Cyclone) over UDP on 127.0.0.1,
// every sample and with equal values. Matching and data waits use DDS wait sets / conditions with
// timeouts. Domain 74 is this executable's own; its tests use distinct topics, so that ctest can
// run them in parallel.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fastdds/dds/core/condition/StatusCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <numbers>
#include <string>
#include <vector>

#include "fastdds_types/diagnostic_msgsPubSubTypes.h"
#include "fastdds_types/nav_msgsPubSubTypes.h"
#include "fastdds_types/rmw_dds_commonPubSubTypes.h"
#include "fastdds_types/sensor_msgsPubSubTypes.h"
#include "fastdds_types/tf2_msgsPubSubTypes.h"
#include "liod/publish/dds_publisher.hpp"
#include "unit/publish/cyclone_reader.hpp"

namespace liod::publish {
namespace {

namespace fdds = eprosima::fastdds::dds;
using namespace std::chrono_literals;

constexpr std::uint32_t kDomain = 74;
constexpr const char* kProfilesFile = LIOD_SOURCE_DIR "/tests/interop/dds/fastdds_loopback.xml";

eprosima::fastrtps::Duration_t to_fastdds(std::chrono::milliseconds d) {
  return eprosima::fastrtps::Duration_t(static_cast<std::int32_t>(d.count() / 1000),
                                        static_cast<std::uint32_t>((d.count() % 1000) * 1'000'000));
}

/// A Fast DDS participant (UDP loopback profile) with one reliable, volatile reader of type T
/// (or transient local, as a ROS 2 /tf_static subscription is).
template <typename PubSubType>
class FastDdsReader {
 public:
  using Sample = typename PubSubType::type;

  explicit FastDdsReader(const std::string& dds_topic, bool reliable = true,
                         bool transient_local = false) {
    auto* factory = fdds::DomainParticipantFactory::get_instance();
    if (factory->load_XML_profiles_file(kProfilesFile) != ReturnCode_t::RETCODE_OK) return;
    participant_ = factory->create_participant_with_profile(kDomain, "liod_loopback");
    if (participant_ == nullptr) return;
    fdds::TypeSupport type(new PubSubType());
    type.register_type(participant_);
    topic_ = participant_->create_topic(dds_topic, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    if (topic_ == nullptr || subscriber_ == nullptr) return;
    fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
    qos.reliability().kind =
        reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
    qos.durability().kind =
        transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
    qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = 1000;
    reader_ = subscriber_->create_datareader(topic_, qos);
  }
  FastDdsReader(const FastDdsReader&) = delete;
  FastDdsReader& operator=(const FastDdsReader&) = delete;
  ~FastDdsReader() {
    if (participant_ != nullptr) {
      participant_->delete_contained_entities();
      fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
    }
  }

  bool ok() const { return reader_ != nullptr; }

  /// Waits (a Fast DDS wait set on the subscription-matched status) until a writer matched.
  bool wait_for_writer(std::chrono::milliseconds timeout) {
    fdds::StatusCondition& condition = reader_->get_statuscondition();
    condition.set_enabled_statuses(fdds::StatusMask::subscription_matched());
    fdds::WaitSet waitset;
    waitset.attach_condition(condition);
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      fdds::SubscriptionMatchedStatus status;
      reader_->get_subscription_matched_status(status);
      if (status.current_count > 0) return true;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left <= 0ms) return false;
      fdds::ConditionSeq active;
      waitset.wait(active, to_fastdds(left));
    }
  }

  /// The next valid sample, waiting up to `timeout` for data.
  bool take(Sample& out, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      fdds::SampleInfo info;
      while (reader_->take_next_sample(&out, &info) == ReturnCode_t::RETCODE_OK) {
        if (info.valid_data) return true;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left <= 0ms) return false;
      reader_->wait_for_unread_message(to_fastdds(left));
    }
  }

 private:
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Topic* topic_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
};

OdometryMessage make_message(int i) {
  OdometryMessage m;
  m.stamp_ns = StampNs{1'765'000'000} * kNsPerSecond + StampNs{i} * 10'000'000 + 3;
  m.p_odom_base_m = Eigen::Vector3d(0.01 * i, -0.02 * i, 0.5 + 1e-4 * i);
  m.q_odom_base =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * i, Eigen::Vector3d(0.1, 0.2, 1.0).normalized()));
  m.v_base_mps = Eigen::Vector3d(1.0 + i, 0.25, -0.125);
  m.w_base_radps = Eigen::Vector3d(0.001 * i, -0.002, 0.003);
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) {
      m.pose_covariance(r, c) = 1e-3 * (10 * r + c) + i;
      m.twist_covariance(r, c) = -1e-3 * (10 * r + c) - i;
    }
  }
  return m;
}

class FastDdsInterop : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { testing::use_loopback_config(); }
};

TEST_F(FastDdsInterop, EveryOdometrySampleArrivesWithEqualValues) {
  constexpr int kSamples = 100;
  PublisherConfig c;
  c.domain_id = kDomain;
  c.qos_depth = 2 * kSamples;  // keeps every unacknowledged sample of the burst
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  FastDdsReader<nav_msgs::msg::dds_::Odometry_PubSubType> reader("rt/liod/odometry");
  ASSERT_TRUE(reader.ok());
  ASSERT_TRUE(reader.wait_for_writer(20s)) << "the Fast DDS reader did not match liod's writer";
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kOdometry, 1, 20s));

  for (int i = 0; i < kSamples; ++i) ASSERT_TRUE(pub->publish_odometry(make_message(i)));
  for (int i = 0; i < kSamples; ++i) {
    nav_msgs::msg::dds_::Odometry_ o;
    ASSERT_TRUE(reader.take(o, 10s)) << "sample " << i << " of " << kSamples << " did not arrive";
    const OdometryMessage m = make_message(i);
    EXPECT_EQ(from_ros_time(o.header().stamp().sec(), o.header().stamp().nanosec()), m.stamp_ns);
    EXPECT_EQ(o.header().frame_id(), "odom");
    EXPECT_EQ(o.child_frame_id(), "base_link");
    const auto& pose = o.pose().pose();
    EXPECT_EQ(pose.position().x(), m.p_odom_base_m.x());
    EXPECT_EQ(pose.position().y(), m.p_odom_base_m.y());
    EXPECT_EQ(pose.position().z(), m.p_odom_base_m.z());
    EXPECT_EQ(pose.orientation().x(), m.q_odom_base.x());
    EXPECT_EQ(pose.orientation().y(), m.q_odom_base.y());
    EXPECT_EQ(pose.orientation().z(), m.q_odom_base.z());
    EXPECT_EQ(pose.orientation().w(), m.q_odom_base.w());
    const auto& twist = o.twist().twist();
    EXPECT_EQ(twist.linear().x(), m.v_base_mps.x());
    EXPECT_EQ(twist.linear().z(), m.v_base_mps.z());
    EXPECT_EQ(twist.angular().x(), m.w_base_radps.x());
    EXPECT_EQ(twist.angular().z(), m.w_base_radps.z());
    for (int r = 0; r < 6; ++r) {
      for (int col = 0; col < 6; ++col) {
        EXPECT_EQ(o.pose().covariance()[r * 6 + col], m.pose_covariance(r, col));
        EXPECT_EQ(o.twist().covariance()[r * 6 + col], m.twist_covariance(r, col));
      }
    }
  }
}

TEST_F(FastDdsInterop, EveryTfMessageArrivesWithEqualValues) {
  constexpr int kSamples = 50;
  PublisherConfig c;
  c.domain_id = kDomain;
  c.qos_depth = 2 * kSamples;
  c.odom_frame = "odom_liod";
  c.base_frame = "imu_link";
  c.publish_tf_static = false;  // the base is the IMU here: no base -> IMU transform
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  FastDdsReader<tf2_msgs::msg::dds_::TFMessage_PubSubType> reader("rt/tf");
  ASSERT_TRUE(reader.ok());
  ASSERT_TRUE(reader.wait_for_writer(20s));
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kTf, 1, 20s));

  for (int i = 0; i < kSamples; ++i) ASSERT_TRUE(pub->publish_tf(make_message(i)));
  for (int i = 0; i < kSamples; ++i) {
    tf2_msgs::msg::dds_::TFMessage_ tf;
    ASSERT_TRUE(reader.take(tf, 10s)) << "sample " << i << " of " << kSamples << " did not arrive";
    ASSERT_EQ(tf.transforms().size(), 1u);
    const auto& ts = tf.transforms()[0];
    const OdometryMessage m = make_message(i);
    EXPECT_EQ(from_ros_time(ts.header().stamp().sec(), ts.header().stamp().nanosec()), m.stamp_ns);
    EXPECT_EQ(ts.header().frame_id(), "odom_liod");
    EXPECT_EQ(ts.child_frame_id(), "imu_link");
    EXPECT_EQ(ts.transform().translation().x(), m.p_odom_base_m.x());
    EXPECT_EQ(ts.transform().translation().y(), m.p_odom_base_m.y());
    EXPECT_EQ(ts.transform().translation().z(), m.p_odom_base_m.z());
    EXPECT_EQ(ts.transform().rotation().x(), m.q_odom_base.x());
    EXPECT_EQ(ts.transform().rotation().y(), m.q_odom_base.y());
    EXPECT_EQ(ts.transform().rotation().z(), m.q_odom_base.z());
    EXPECT_EQ(ts.transform().rotation().w(), m.q_odom_base.w());
  }
}

/// Base -> IMU of the tests: a lever arm, 90 deg yaw and 20 deg pitch.
RigidTransform test_mounting() {
  return {(Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()) *
           Eigen::AngleAxisd(20.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitY()))
              .toRotationMatrix(),
          Eigen::Vector3d(0.3, -0.1, 0.5)};
}

/// The transform of a TransformStamped.
RigidTransform transform_of(const geometry_msgs::msg::dds_::TransformStamped_& ts) {
  const auto& t = ts.transform();
  return {Eigen::Quaterniond(t.rotation().w(), t.rotation().x(), t.rotation().y(), t.rotation().z())
              .toRotationMatrix(),
          Eigen::Vector3d(t.translation().x(), t.translation().y(), t.translation().z())};
}

TEST_F(FastDdsInterop, TfStaticReachesEarlyAndLateJoinersAndTfIsTheBase) {
  PublisherConfig c;
  c.domain_id = kDomain;
  c.tf_topic = "/liod_frames_test/tf";  // apart from the other TF test's
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  FastDdsReader<tf2_msgs::msg::dds_::TFMessage_PubSubType> early("rt/tf_static", true, true);
  ASSERT_TRUE(early.ok());
  ASSERT_TRUE(early.wait_for_writer(20s));
  const RigidTransform T_base_imu = test_mounting();
  const RigidTransform T_imu_lidar{
      Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix(),
      Eigen::Vector3d(0.05, 0.0, 0.12)};
  ASSERT_TRUE(pub->publish_tf_static(from_ros_time(1'765'000'000, 9),
                                     static_frames(T_base_imu, T_imu_lidar)));
  // A subscriber created after the only write: transient local gives it the latched sample.
  FastDdsReader<tf2_msgs::msg::dds_::TFMessage_PubSubType> late("rt/tf_static", true, true);
  ASSERT_TRUE(late.ok());
  for (auto* reader : {&early, &late}) {
    tf2_msgs::msg::dds_::TFMessage_ tf;
    ASSERT_TRUE(reader->take(tf, 20s)) << (reader == &late ? "late" : "early") << " joiner";
    ASSERT_EQ(tf.transforms().size(), 2u);
    const auto& imu = tf.transforms()[0];
    const auto& lidar = tf.transforms()[1];
    EXPECT_EQ(imu.header().frame_id(), "base_link");
    EXPECT_EQ(imu.child_frame_id(), "imu_link");
    EXPECT_EQ(lidar.header().frame_id(), "base_link");
    EXPECT_EQ(lidar.child_frame_id(), "lidar_link");
    EXPECT_EQ(imu.header().stamp().sec(), 1'765'000'000);
    const RigidTransform got_imu = transform_of(imu);
    const RigidTransform got_lidar = transform_of(lidar);
    EXPECT_LT((got_imu.t_m - T_base_imu.t_m).norm(), 1e-15);
    EXPECT_LT((got_imu.R - T_base_imu.R).norm(), 1e-12);
    // Brute force: a LiDAR point into the IMU frame, then into the base frame.
    const Eigen::Vector3d p_lidar(1.0, -2.0, 3.0);
    const Eigen::Vector3d p_base =
        T_base_imu.R * (T_imu_lidar.R * p_lidar + T_imu_lidar.t_m) + T_base_imu.t_m;
    EXPECT_LT((got_lidar.apply(p_lidar) - p_base).norm(), 1e-12);
  }

  // /tf: odom -> base_link, the IMU's state moved onto the base by the mounting.
  FastDdsReader<tf2_msgs::msg::dds_::TFMessage_PubSubType> tf_reader("rt/liod_frames_test/tf");
  ASSERT_TRUE(tf_reader.ok());
  ASSERT_TRUE(tf_reader.wait_for_writer(20s));
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kTf, 1, 20s));
  NavState x;
  x.R_world_imu =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.1, 0.3, 1.0).normalized()).toRotationMatrix();
  x.p_world_imu = Eigen::Vector3d(5.0, -3.0, 0.25);
  const OdometryMessage m =
      make_odometry_message(from_ros_time(1'765'000'001, 0), x, Mat24::Identity(),
                            Eigen::Vector3d::Zero(), base_extrinsic(T_base_imu));
  ASSERT_TRUE(pub->publish_tf(m));
  tf2_msgs::msg::dds_::TFMessage_ tf;
  ASSERT_TRUE(tf_reader.take(tf, 10s));
  ASSERT_EQ(tf.transforms().size(), 1u);
  EXPECT_EQ(tf.transforms()[0].header().frame_id(), "odom");
  EXPECT_EQ(tf.transforms()[0].child_frame_id(), "base_link");
  const RigidTransform T_odom_base =
      RigidTransform{x.R_world_imu, x.p_world_imu} * T_base_imu.inverse();
  const RigidTransform got = transform_of(tf.transforms()[0]);
  EXPECT_LT((got.t_m - T_odom_base.t_m).norm(), 1e-12);
  EXPECT_LT((got.R - T_odom_base.R).norm(), 1e-12);
}

TEST_F(FastDdsInterop, BestEffortPointCloud2ArrivesWithEqualFieldsAndData) {
  // A ROS 2 subscriber needs best-effort (SensorDataQoS) for the cloud, as this reader has. Best
  // effort may drop a sample, so an unanswered cloud is sent again (at most 5 times).
  PublisherConfig c;
  c.domain_id = kDomain;
  c.publish_cloud = true;
  c.cloud_topic = "/interop/cloud";
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  FastDdsReader<sensor_msgs::msg::dds_::PointCloud2_PubSubType> reader("rt/interop/cloud", false);
  ASSERT_TRUE(reader.ok());
  ASSERT_TRUE(reader.wait_for_writer(20s));
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kCloud, 1, 20s));
  std::vector<Eigen::Vector3f> points;
  std::vector<float> intensity;
  for (int i = 0; i < 2000; ++i) {  // 32 kB: several RTPS fragments
    points.emplace_back(0.01f * static_cast<float>(i), -1.0f, static_cast<float>(i % 7));
    intensity.push_back(static_cast<float>(i % 256));
  }
  sensor_msgs::msg::dds_::PointCloud2_ cloud;
  bool received = false;
  int sends = 0;
  while (sends < 5 && !received) {
    ASSERT_TRUE(pub->publish_cloud(kNsPerSecond * 12 + 34, points, intensity));
    ++sends;
    received = reader.take(cloud, 2s);
  }
  ASSERT_TRUE(received);
  std::printf("PointCloud2 of %zu points received after %d send(s)\n", points.size(), sends);
  EXPECT_EQ(cloud.header().frame_id(), "odom");
  EXPECT_EQ(from_ros_time(cloud.header().stamp().sec(), cloud.header().stamp().nanosec()),
            kNsPerSecond * 12 + 34);
  EXPECT_EQ(cloud.height(), 1u);
  EXPECT_EQ(cloud.width(), points.size());
  EXPECT_EQ(cloud.point_step(), 16u);
  EXPECT_EQ(cloud.row_step(), 16u * points.size());
  EXPECT_FALSE(cloud.is_bigendian());
  ASSERT_EQ(cloud.fields().size(), 4u);
  const char* names[] = {"x", "y", "z", "intensity"};
  for (std::size_t f = 0; f < 4; ++f) {
    EXPECT_EQ(cloud.fields()[f].name(), names[f]);
    EXPECT_EQ(cloud.fields()[f].offset(), 4u * f);
    EXPECT_EQ(cloud.fields()[f].datatype(), 7);  // FLOAT32
    EXPECT_EQ(cloud.fields()[f].count(), 1u);
  }
  ASSERT_EQ(cloud.data().size(), 16u * points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    float v[4];
    std::memcpy(v, cloud.data().data() + 16 * i, sizeof(v));
    EXPECT_EQ(v[0], points[i].x());
    EXPECT_EQ(v[1], points[i].y());
    EXPECT_EQ(v[2], points[i].z());
    EXPECT_EQ(v[3], intensity[i]);
  }
}

TEST_F(FastDdsInterop, DiagnosticArrayArrivesWithEqualValues) {
  PublisherConfig c;
  c.domain_id = kDomain;
  c.diagnostics_topic = "/interop/diagnostics";
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  FastDdsReader<diagnostic_msgs::msg::dds_::DiagnosticArray_PubSubType> reader(
      "rt/interop/diagnostics");
  ASSERT_TRUE(reader.ok());
  ASSERT_TRUE(reader.wait_for_writer(20s));
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kDiagnostics, 1, 20s));
  const std::vector<DiagnosticEntry> entries{
      {DiagnosticEntry::Level::kError,
       "liod: imu",
       "no data for 2.0 s",
       "MTi-300 03880001",
       {{"rate_hz", "0.0"}, {"gaps", "1"}}},
      {DiagnosticEntry::Level::kOk, "liod: estimator", "tracking", "", {}}};
  ASSERT_TRUE(pub->publish_diagnostics(kNsPerSecond * 5, entries));
  diagnostic_msgs::msg::dds_::DiagnosticArray_ a;
  ASSERT_TRUE(reader.take(a, 10s));
  EXPECT_EQ(from_ros_time(a.header().stamp().sec(), a.header().stamp().nanosec()),
            kNsPerSecond * 5);
  ASSERT_EQ(a.status().size(), entries.size());
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const auto& s = a.status()[i];
    EXPECT_EQ(s.level(), static_cast<std::uint8_t>(entries[i].level));
    EXPECT_EQ(s.name(), entries[i].name);
    EXPECT_EQ(s.message(), entries[i].message);
    EXPECT_EQ(s.hardware_id(), entries[i].hardware_id);
    ASSERT_EQ(s.values().size(), entries[i].values.size());
    for (std::size_t k = 0; k < s.values().size(); ++k) {
      EXPECT_EQ(s.values()[k].key(), entries[i].values[k].first);
      EXPECT_EQ(s.values()[k].value(), entries[i].values[k].second);
    }
  }
}

TEST_F(FastDdsInterop, PublishToFastDdsReceiveLatency) {
  // One sample in flight at a time: publish, wait for its arrival, record the latency. Printed
  // (not asserted: the machine is shared); every sample must arrive.
  constexpr int kSamples = 300;
  PublisherConfig c;
  c.domain_id = kDomain;
  c.odometry_topic = "/interop/latency_odometry";  // ctest may run the other tests in parallel
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  FastDdsReader<nav_msgs::msg::dds_::Odometry_PubSubType> reader("rt/interop/latency_odometry");
  ASSERT_TRUE(reader.ok());
  ASSERT_TRUE(reader.wait_for_writer(20s));
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kOdometry, 1, 20s));
  std::vector<double> latency_ms;
  for (int i = 0; i < kSamples; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_TRUE(pub->publish_odometry(make_message(i)));
    nav_msgs::msg::dds_::Odometry_ o;
    ASSERT_TRUE(reader.take(o, 10s)) << "sample " << i;
    latency_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    EXPECT_EQ(from_ros_time(o.header().stamp().sec(), o.header().stamp().nanosec()),
              make_message(i).stamp_ns);
  }
  std::sort(latency_ms.begin(), latency_ms.end());
  const auto pct = [&](double p) {
    return latency_ms[static_cast<std::size_t>(p * static_cast<double>(latency_ms.size() - 1))];
  };
  std::printf(
      "Cyclone -> Fast DDS nav_msgs/Odometry latency over %d samples: p50 %.3f ms, "
      "p99 %.3f ms, max %.3f ms\n",
      kSamples, pct(0.5), pct(0.99), latency_ms.back());
}

// ros_discovery_info as a ROS 2 node on rmw_fastrtps reads it (transient local, so a reader that
// comes later still gets the sample): liod's participant GID, node /liod, its writers' GIDs.
TEST_F(FastDdsInterop, RosDiscoveryInfoNamesNodeLiodWithItsWriters) {
  PublisherConfig c;
  c.domain_id = kDomain;
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  const auto ours = pub->participant_gid();
  FastDdsReader<rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_PubSubType> reader(
      "ros_discovery_info", true, true);
  ASSERT_TRUE(reader.ok());
  ASSERT_TRUE(reader.wait_for_writer(20s));
  // Other tests of this executable (parallel processes, the same domain) publish theirs too.
  rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_ info;
  bool found = false;
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (!found && std::chrono::steady_clock::now() < deadline) {
    if (!reader.take(info, 10s)) break;
    found = std::equal(ours.begin(), ours.end(), info.gid().data().begin());
  }
  ASSERT_TRUE(found) << "no ros_discovery_info sample with liod's participant GID";
  ASSERT_EQ(info.node_entities_info_seq().size(), 1U);
  const auto& node = info.node_entities_info_seq()[0];
  EXPECT_EQ(std::string(node.node_name().c_str()), "liod");
  EXPECT_EQ(std::string(node.node_namespace().c_str()), "/");
  EXPECT_TRUE(node.reader_gid_seq().empty());
  // odometry, IMU-rate odometry, tf, tf_static, diagnostics: writers of liod's participant (GUID
  // prefix).
  ASSERT_EQ(node.writer_gid_seq().size(), 5U);
  for (const auto& w : node.writer_gid_seq()) {
    EXPECT_TRUE(std::equal(ours.begin(), ours.begin() + 12, w.data().begin()));
    EXPECT_FALSE(std::equal(ours.begin(), ours.end(), w.data().begin()));
  }
}

}  // namespace
}  // namespace liod::publish
