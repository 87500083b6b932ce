// Cyclone loopback round trips: a Cyclone reader (own participant, same process, loopback-only
// config) receives exactly what DdsPublisher wrote, for every stream. Domain 71 is this
// executable's own, so the DDS tests can run in parallel.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <numbers>
#include <string>
#include <vector>

#include "diagnostic_msgs.h"
#include "liod/publish/dds_publisher.hpp"
#include "nav_msgs.h"
#include "sensor_msgs.h"
#include "tf2_msgs.h"
#include "unit/publish/cyclone_reader.hpp"

namespace liod::publish {
namespace {

using testing::CycloneReader;
using namespace std::chrono_literals;

constexpr std::uint32_t kDomain = 71;

struct ReceivedOdometry {
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;
  std::string frame_id;
  std::string child_frame_id;
  double p[3] = {};
  double q[4] = {};  // x y z w
  double v[3] = {};
  double w[3] = {};
  double pose_cov[36] = {};
  double twist_cov[36] = {};
};

ReceivedOdometry copy_odometry(const nav_msgs_msg_dds__Odometry_& o) {
  ReceivedOdometry r;
  r.sec = o.header.stamp.sec;
  r.nanosec = o.header.stamp.nanosec;
  r.frame_id = o.header.frame_id;
  r.child_frame_id = o.child_frame_id;
  const auto& pose = o.pose.pose;
  r.p[0] = pose.position.x;
  r.p[1] = pose.position.y;
  r.p[2] = pose.position.z;
  r.q[0] = pose.orientation.x;
  r.q[1] = pose.orientation.y;
  r.q[2] = pose.orientation.z;
  r.q[3] = pose.orientation.w;
  r.v[0] = o.twist.twist.linear.x;
  r.v[1] = o.twist.twist.linear.y;
  r.v[2] = o.twist.twist.linear.z;
  r.w[0] = o.twist.twist.angular.x;
  r.w[1] = o.twist.twist.angular.y;
  r.w[2] = o.twist.twist.angular.z;
  std::memcpy(r.pose_cov, o.pose.covariance, sizeof(r.pose_cov));
  std::memcpy(r.twist_cov, o.twist.covariance, sizeof(r.twist_cov));
  return r;
}

OdometryMessage sample_message(StampNs stamp_ns, double offset) {
  OdometryMessage m;
  m.stamp_ns = stamp_ns;
  m.p_odom_base_m = Eigen::Vector3d(1.25 + offset, -2.5, 3.75);
  m.q_odom_base =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3 + offset, Eigen::Vector3d(1, 2, 3).normalized()));
  m.v_base_mps = Eigen::Vector3d(0.5, -0.25, 0.125);
  m.w_base_radps = Eigen::Vector3d(-0.01, 0.02, -0.03);
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) {
      m.pose_covariance(r, c) = 10.0 * r + c + offset;  // distinct entries expose the ordering
      m.twist_covariance(r, c) = -(10.0 * r + c) - offset;
    }
  }
  return m;
}

void expect_equal(const ReceivedOdometry& r, const OdometryMessage& m, const PublisherConfig& c) {
  EXPECT_EQ(from_ros_time(r.sec, r.nanosec), m.stamp_ns);
  EXPECT_EQ(r.frame_id, c.odom_frame);
  EXPECT_EQ(r.child_frame_id, c.base_frame);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(r.p[i], m.p_odom_base_m(i));
    EXPECT_EQ(r.v[i], m.v_base_mps(i));
    EXPECT_EQ(r.w[i], m.w_base_radps(i));
  }
  EXPECT_EQ(r.q[0], m.q_odom_base.x());
  EXPECT_EQ(r.q[1], m.q_odom_base.y());
  EXPECT_EQ(r.q[2], m.q_odom_base.z());
  EXPECT_EQ(r.q[3], m.q_odom_base.w());
  for (int row = 0; row < 6; ++row) {
    for (int col = 0; col < 6; ++col) {
      EXPECT_EQ(r.pose_cov[row * 6 + col], m.pose_covariance(row, col)) << row << "," << col;
      EXPECT_EQ(r.twist_cov[row * 6 + col], m.twist_covariance(row, col)) << row << "," << col;
    }
  }
}

TEST(RosTypeNames, GeneratedTypesCarryTheRos2DdsNames) {
  // What a ROS 2 node's reader asks for: <pkg>::msg::dds_::<Msg>_ (rosidl's DDS naming).
  EXPECT_STREQ(nav_msgs_msg_dds__Odometry__desc.m_typename, "nav_msgs::msg::dds_::Odometry_");
  EXPECT_STREQ(tf2_msgs_msg_dds__TFMessage__desc.m_typename, "tf2_msgs::msg::dds_::TFMessage_");
  EXPECT_STREQ(sensor_msgs_msg_dds__PointCloud2__desc.m_typename,
               "sensor_msgs::msg::dds_::PointCloud2_");
  EXPECT_STREQ(diagnostic_msgs_msg_dds__DiagnosticArray__desc.m_typename,
               "diagnostic_msgs::msg::dds_::DiagnosticArray_");
  EXPECT_STREQ(geometry_msgs_msg_dds__TransformStamped__desc.m_typename,
               "geometry_msgs::msg::dds_::TransformStamped_");
  EXPECT_STREQ(nav_msgs_msg_dds__Path__desc.m_typename, "nav_msgs::msg::dds_::Path_");
  EXPECT_STREQ(geometry_msgs_msg_dds__PoseStamped__desc.m_typename,
               "geometry_msgs::msg::dds_::PoseStamped_");
  EXPECT_STREQ(std_msgs_msg_dds__Header__desc.m_typename, "std_msgs::msg::dds_::Header_");
  EXPECT_STREQ(builtin_interfaces_msg_dds__Time__desc.m_typename,
               "builtin_interfaces::msg::dds_::Time_");
  // Keyless, as every ROS 2 message type.
  EXPECT_EQ(nav_msgs_msg_dds__Odometry__desc.m_nkeys, 0u);
  EXPECT_EQ(tf2_msgs_msg_dds__TFMessage__desc.m_nkeys, 0u);
}

class DdsPublisherTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { testing::use_loopback_config(); }

  static PublisherConfig config() {
    PublisherConfig c;
    c.domain_id = kDomain;
    c.publish_cloud = true;
    return c;
  }
};

TEST_F(DdsPublisherTest, OdometryArrivesWithExactValuesCovarianceAndFrames) {
  const PublisherConfig c = config();
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  EXPECT_EQ(pub->dds_topic(Stream::kOdometry), "rt/liod/odometry");
  CycloneReader<nav_msgs_msg_dds__Odometry_> reader(kDomain, &nav_msgs_msg_dds__Odometry__desc,
                                                    "rt/liod/odometry");
  ASSERT_TRUE(reader.ok());
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kOdometry, 1, 5s));
  EXPECT_EQ(pub->matched_subscribers(Stream::kOdometry), 1u);
  const OdometryMessage m =
      sample_message(StampNs{1'700'000'000} * kNsPerSecond + 123'456'789, 0.0);
  ASSERT_TRUE(pub->publish_odometry(m).has_value());
  const auto r = reader.take(copy_odometry);
  ASSERT_TRUE(r.has_value()) << "no odometry sample within the timeout";
  expect_equal(*r, m, c);
}

TEST_F(DdsPublisherTest, ImuRateOdometryHasItsOwnTopicAndCustomNamesApply) {
  PublisherConfig c = config();
  c.odometry_topic = "/robot1/odom";
  c.imu_rate_topic = "robot1/odom_fast";
  c.odom_frame = "map";
  c.base_frame = "imu_link";
  c.publish_tf_static = false;  // the base is the IMU here
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  CycloneReader<nav_msgs_msg_dds__Odometry_> scan_rate(kDomain, &nav_msgs_msg_dds__Odometry__desc,
                                                       "rt/robot1/odom");
  CycloneReader<nav_msgs_msg_dds__Odometry_> imu_rate(kDomain, &nav_msgs_msg_dds__Odometry__desc,
                                                      "rt/robot1/odom_fast");
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kOdometry, 1, 5s));
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kImuRateOdometry, 1, 5s));
  const OdometryMessage fast = sample_message(1'000, 0.5);
  const OdometryMessage slow = sample_message(2'000, 0.25);
  ASSERT_TRUE(pub->publish_imu_rate_odometry(fast).has_value());
  ASSERT_TRUE(pub->publish_odometry(slow).has_value());
  const auto a = imu_rate.take(copy_odometry);
  const auto b = scan_rate.take(copy_odometry);
  ASSERT_TRUE(a.has_value());
  ASSERT_TRUE(b.has_value());
  expect_equal(*a, fast, c);  // the first sample on each topic is the one written to it
  expect_equal(*b, slow, c);
}

TEST_F(DdsPublisherTest, TfCarriesOneTransformOdomToBase) {
  const PublisherConfig c = config();
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  CycloneReader<tf2_msgs_msg_dds__TFMessage_> reader(kDomain, &tf2_msgs_msg_dds__TFMessage__desc,
                                                     "rt/tf");
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kTf, 1, 5s));
  const OdometryMessage m = sample_message(-5, 0.125);  // negative stamp: sec -1
  ASSERT_TRUE(pub->publish_tf(m).has_value());
  struct Tf {
    std::size_t n;
    std::int32_t sec;
    std::uint32_t nanosec;
    std::string parent, child;
    double t[3], q[4];
  };
  const auto r = reader.take([](const tf2_msgs_msg_dds__TFMessage_& tf) {
    Tf out{tf.transforms._length, 0, 0, "", "", {}, {}};
    if (out.n == 0) return out;
    const auto& ts = tf.transforms._buffer[0];
    out.sec = ts.header.stamp.sec;
    out.nanosec = ts.header.stamp.nanosec;
    out.parent = ts.header.frame_id;
    out.child = ts.child_frame_id;
    const auto& tr = ts.transform;
    out.t[0] = tr.translation.x;
    out.t[1] = tr.translation.y;
    out.t[2] = tr.translation.z;
    out.q[0] = tr.rotation.x;
    out.q[1] = tr.rotation.y;
    out.q[2] = tr.rotation.z;
    out.q[3] = tr.rotation.w;
    return out;
  });
  ASSERT_TRUE(r.has_value());
  ASSERT_EQ(r->n, 1u);
  EXPECT_EQ(r->sec, -1);
  EXPECT_EQ(r->nanosec, 999'999'995u);
  EXPECT_EQ(r->parent, "odom");
  EXPECT_EQ(r->child, "base_link");
  for (int i = 0; i < 3; ++i) EXPECT_EQ(r->t[i], m.p_odom_base_m(i));
  EXPECT_EQ(r->q[0], m.q_odom_base.x());
  EXPECT_EQ(r->q[3], m.q_odom_base.w());
}

TEST_F(DdsPublisherTest, CloudIsPointCloud2WithXyzIntensityFloat32BestEffort) {
  const PublisherConfig c = config();
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  CycloneReader<sensor_msgs_msg_dds__PointCloud2_> reader(
      kDomain, &sensor_msgs_msg_dds__PointCloud2__desc, "rt/liod/cloud_registered", false);
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kCloud, 1, 5s));
  const std::vector<Eigen::Vector3f> points{
      {1.0f, 2.0f, 3.0f}, {-4.5f, 0.25f, 1e-3f}, {100.0f, -200.0f, 0.0f}};
  const std::vector<float> intensity{7.0f, 0.5f, 255.0f};
  ASSERT_TRUE(pub->publish_cloud(3 * kNsPerSecond + 7, points, intensity).has_value());
  struct Cloud {
    std::uint32_t height, width, point_step, row_step;
    bool bigendian, dense;
    std::string frame;
    std::vector<std::string> names;
    std::vector<std::uint32_t> offsets;
    std::vector<std::uint8_t> types;
    std::vector<float> values;
    std::uint32_t sec, nanosec;
  };
  const auto r = reader.take([](const sensor_msgs_msg_dds__PointCloud2_& m) {
    Cloud out{m.height,
              m.width,
              m.point_step,
              m.row_step,
              m.is_bigendian,
              m.is_dense,
              m.header.frame_id,
              {},
              {},
              {},
              {},
              0,
              0};
    for (std::uint32_t i = 0; i < m.fields._length; ++i) {
      out.names.emplace_back(m.fields._buffer[i].name);
      out.offsets.push_back(m.fields._buffer[i].offset);
      out.types.push_back(m.fields._buffer[i].datatype);
      EXPECT_EQ(m.fields._buffer[i].count, 1u);
    }
    out.values.resize(m.data._length / sizeof(float));
    std::memcpy(out.values.data(), m.data._buffer, out.values.size() * sizeof(float));
    out.sec = static_cast<std::uint32_t>(m.header.stamp.sec);
    out.nanosec = m.header.stamp.nanosec;
    return out;
  });
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->height, 1u);
  EXPECT_EQ(r->width, 3u);
  EXPECT_EQ(r->point_step, 16u);
  EXPECT_EQ(r->row_step, 48u);
  EXPECT_FALSE(r->bigendian);
  EXPECT_TRUE(r->dense);
  EXPECT_EQ(r->frame, "odom");
  EXPECT_EQ(r->names, (std::vector<std::string>{"x", "y", "z", "intensity"}));
  EXPECT_EQ(r->offsets, (std::vector<std::uint32_t>{0, 4, 8, 12}));
  EXPECT_EQ(r->types, (std::vector<std::uint8_t>{7, 7, 7, 7}));  // sensor_msgs FLOAT32
  ASSERT_EQ(r->values.size(), 12u);
  for (std::size_t i = 0; i < points.size(); ++i) {
    EXPECT_EQ(r->values[4 * i + 0], points[i].x());
    EXPECT_EQ(r->values[4 * i + 1], points[i].y());
    EXPECT_EQ(r->values[4 * i + 2], points[i].z());
    EXPECT_EQ(r->values[4 * i + 3], intensity[i]);
  }
  EXPECT_EQ(r->sec, 3u);
  EXPECT_EQ(r->nanosec, 7u);
  EXPECT_FALSE(pub->publish_cloud(0, points, std::vector<float>{1.0f}).has_value());
}

TEST_F(DdsPublisherTest, DiagnosticsCarryEveryStatusAndKeyValue) {
  const PublisherConfig c = config();
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  CycloneReader<diagnostic_msgs_msg_dds__DiagnosticArray_> reader(
      kDomain, &diagnostic_msgs_msg_dds__DiagnosticArray__desc, "rt/diagnostics");
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kDiagnostics, 1, 5s));
  std::vector<DiagnosticEntry> entries(2);
  entries[0] = {DiagnosticEntry::Level::kOk,
                "liod: estimator",
                "tracking",
                "",
                {{"map_points", "12345"}, {"degenerate", "false"}}};
  entries[1] = {DiagnosticEntry::Level::kWarn,
                "liod: lidar",
                "packets lost",
                "os-122233000444",
                {{"drops", "3"}}};
  ASSERT_TRUE(pub->publish_diagnostics(kNsPerSecond, entries).has_value());
  const auto r = reader.take([](const diagnostic_msgs_msg_dds__DiagnosticArray_& a) {
    std::vector<DiagnosticEntry> out;
    for (std::uint32_t i = 0; i < a.status._length; ++i) {
      const auto& s = a.status._buffer[i];
      DiagnosticEntry e{
          static_cast<DiagnosticEntry::Level>(s.level), s.name, s.message, s.hardware_id, {}};
      for (std::uint32_t k = 0; k < s.values._length; ++k) {
        e.values.emplace_back(s.values._buffer[k].key, s.values._buffer[k].value);
      }
      out.push_back(std::move(e));
    }
    return out;
  });
  ASSERT_TRUE(r.has_value());
  ASSERT_EQ(r->size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ((*r)[i].level, entries[i].level);
    EXPECT_EQ((*r)[i].name, entries[i].name);
    EXPECT_EQ((*r)[i].message, entries[i].message);
    EXPECT_EQ((*r)[i].hardware_id, entries[i].hardware_id);
    EXPECT_EQ((*r)[i].values, entries[i].values);
  }
}

TEST_F(DdsPublisherTest, BadConfigIsAnErrorNamingTheFieldAndValue) {
  PublisherConfig c = config();
  c.tf_topic = "/tf//static";
  auto a = DdsPublisher::create(c);
  ASSERT_FALSE(a.has_value());
  EXPECT_NE(a.error().find("tf_topic"), std::string::npos) << a.error();
  EXPECT_NE(a.error().find("/tf//static"), std::string::npos) << a.error();
  c = config();
  c.qos_depth = 0;
  auto b = DdsPublisher::create(c);
  ASSERT_FALSE(b.has_value());
  EXPECT_NE(b.error().find("qos_depth 0"), std::string::npos) << b.error();
  c = config();
  c.imu_rate_topic = "liod/odometry";  // the same as odometry_topic "/liod/odometry"
  auto e = DdsPublisher::create(c);
  ASSERT_FALSE(e.has_value());
  EXPECT_NE(e.error().find("imu_rate_topic 'liod/odometry'"), std::string::npos) << e.error();
  c = config();
  c.domain_id = 300;
  auto d = DdsPublisher::create(c);
  ASSERT_FALSE(d.has_value());
  EXPECT_NE(d.error().find("domain_id 300"), std::string::npos) << d.error();
}

TEST_F(DdsPublisherTest, DisabledStreamsAreNoOps) {
  PublisherConfig c = config();
  c.publish_tf = false;
  c.publish_cloud = false;
  c.publish_imu_rate = false;
  c.publish_diagnostics = false;
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  EXPECT_TRUE(pub->publish_tf(sample_message(1, 0.0)).has_value());
  EXPECT_TRUE(pub->publish_imu_rate_odometry(sample_message(1, 0.0)).has_value());
  EXPECT_TRUE(pub->publish_cloud(1, {}).has_value());
  EXPECT_TRUE(pub->publish_diagnostics(1, {}).has_value());
  EXPECT_TRUE(pub->dds_topic(Stream::kTf).empty());
  EXPECT_EQ(pub->matched_subscribers(Stream::kCloud), 0u);
  EXPECT_FALSE(pub->wait_for_subscribers(Stream::kTf, 1, 1ms));
}

TEST_F(DdsPublisherTest, TfStaticReachesALateJoinerWithBothMountings) {
  PublisherConfig c = config();
  c.imu_frame = "imu_test";
  c.lidar_frame = "lidar_test";
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  // Base -> IMU: 90 deg yaw and a lever arm; IMU -> LiDAR: 10 cm up, rolled 180 deg.
  RigidTransform T_base_imu{
      Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
      Eigen::Vector3d(0.3, -0.1, 0.5)};
  RigidTransform T_imu_lidar{
      Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix(),
      Eigen::Vector3d(0.0, 0.0, 0.1)};
  const StaticFrames frames = static_frames(T_base_imu, T_imu_lidar);
  ASSERT_TRUE(pub->publish_tf_static(from_ros_time(7, 5), frames).has_value());
  // Written before any reader exists: only a transient-local reader joining later gets it.
  CycloneReader<tf2_msgs_msg_dds__TFMessage_> reader(kDomain, &tf2_msgs_msg_dds__TFMessage__desc,
                                                     "rt/tf_static", true, 1,
                                                     /*transient_local=*/true);
  ASSERT_TRUE(reader.ok());
  struct Got {
    std::string parent[2], child[2];
    Eigen::Vector3d t[2];
    Eigen::Quaterniond q[2];
    std::int32_t sec = 0;
    std::uint32_t n = 0;
  };
  const auto got = reader.take([](const tf2_msgs_msg_dds__TFMessage_& m) {
    Got g;
    g.n = m.transforms._length;
    for (std::uint32_t i = 0; i < std::min<std::uint32_t>(m.transforms._length, 2); ++i) {
      const auto& ts = m.transforms._buffer[i];
      g.parent[i] = ts.header.frame_id;
      g.child[i] = ts.child_frame_id;
      g.t[i] = {ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z};
      g.q[i] = Eigen::Quaterniond(ts.transform.rotation.w, ts.transform.rotation.x,
                                  ts.transform.rotation.y, ts.transform.rotation.z);
      g.sec = ts.header.stamp.sec;
    }
    return g;
  });
  ASSERT_TRUE(got.has_value()) << "a late-joining transient-local reader got no /tf_static";
  ASSERT_EQ(got->n, 2u);
  EXPECT_EQ(got->sec, 7);
  EXPECT_EQ(got->parent[0], "base_link");
  EXPECT_EQ(got->child[0], "imu_test");
  EXPECT_EQ(got->parent[1], "base_link");
  EXPECT_EQ(got->child[1], "lidar_test");
  EXPECT_LT((got->t[0] - Eigen::Vector3d(0.3, -0.1, 0.5)).norm(), 1e-15);
  EXPECT_LT((got->q[0].toRotationMatrix() - T_base_imu.R).norm(), 1e-12);
  // The LiDAR 10 cm above the IMU along the IMU's z, which is the base's z.
  EXPECT_LT((got->t[1] - Eigen::Vector3d(0.3, -0.1, 0.6)).norm(), 1e-12);
  EXPECT_LT((got->q[1].toRotationMatrix() - T_base_imu.R * T_imu_lidar.R).norm(), 1e-12);
}

TEST_F(DdsPublisherTest, PathCarriesEveryPoseInOdomAndRejectsMoreThanItsBound) {
  PublisherConfig c = config();
  c.publish_path = true;
  c.path_max_poses = 3;
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  CycloneReader<nav_msgs_msg_dds__Path_> reader(kDomain, &nav_msgs_msg_dds__Path__desc,
                                                "rt/liod/path");
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kPath, 1, 5s));
  std::vector<StampedPose> poses(3);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    poses[i].stamp_ns = from_ros_time(10 + static_cast<std::int32_t>(i), 1);
    poses[i].p = Eigen::Vector3d(1.0 * static_cast<double>(i), 2.0, -3.0);
    poses[i].q = Eigen::Quaterniond(
        Eigen::AngleAxisd(0.1 * static_cast<double>(i), Eigen::Vector3d::UnitZ()));
  }
  ASSERT_TRUE(pub->publish_path(from_ros_time(20, 0), poses).has_value());
  const auto got = reader.take([&](const nav_msgs_msg_dds__Path_& m) {
    EXPECT_STREQ(m.header.frame_id, "odom");
    EXPECT_EQ(m.header.stamp.sec, 20);
    std::vector<StampedPose> out;
    for (std::uint32_t i = 0; i < m.poses._length; ++i) {
      const auto& ps = m.poses._buffer[i];
      EXPECT_STREQ(ps.header.frame_id, "odom");
      StampedPose p;
      p.stamp_ns = from_ros_time(ps.header.stamp.sec, ps.header.stamp.nanosec);
      p.p = {ps.pose.position.x, ps.pose.position.y, ps.pose.position.z};
      p.q = Eigen::Quaterniond(ps.pose.orientation.w, ps.pose.orientation.x, ps.pose.orientation.y,
                               ps.pose.orientation.z);
      out.push_back(p);
    }
    return out;
  });
  ASSERT_TRUE(got.has_value());
  ASSERT_EQ(got->size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ((*got)[i].stamp_ns, poses[i].stamp_ns);
    EXPECT_EQ((*got)[i].p, poses[i].p);
    EXPECT_EQ((*got)[i].q.coeffs(), poses[i].q.coeffs());
  }
  poses.push_back(poses.back());
  const auto too_many = pub->publish_path(1, poses);
  ASSERT_FALSE(too_many.has_value());
  EXPECT_NE(too_many.error().find("path_max_poses 3"), std::string::npos) << too_many.error();
}

TEST_F(DdsPublisherTest, BodyCloudIsInTheBaseFrameOnItsOwnTopic) {
  PublisherConfig c = config();
  c.publish_cloud_body = true;
  c.base_frame = "robot_base";
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  CycloneReader<sensor_msgs_msg_dds__PointCloud2_> body(
      kDomain, &sensor_msgs_msg_dds__PointCloud2__desc, "rt/liod/cloud_body", false, 4);
  CycloneReader<sensor_msgs_msg_dds__PointCloud2_> odom(
      kDomain, &sensor_msgs_msg_dds__PointCloud2__desc, "rt/liod/cloud_registered", false, 4);
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kCloudBody, 1, 5s));
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kCloud, 1, 5s));
  const std::vector<Eigen::Vector3f> pts{{1.0f, 2.0f, 3.0f}, {-4.0f, 5.0f, 0.5f}};
  ASSERT_TRUE(pub->publish_cloud_body(from_ros_time(3, 0), pts).has_value());
  ASSERT_TRUE(pub->publish_cloud(from_ros_time(3, 0), pts).has_value());
  const auto frame = [](const sensor_msgs_msg_dds__PointCloud2_& m) {
    return std::string(m.header.frame_id) + "/" + std::to_string(m.width);
  };
  EXPECT_EQ(body.take(frame).value_or("none"), "robot_base/2");
  EXPECT_EQ(odom.take(frame).value_or("none"), "odom/2");
}

TEST_F(DdsPublisherTest, TfStaticNeedsThreeDistinctFrames) {
  PublisherConfig c = config();
  c.imu_frame = c.base_frame;
  const auto bad = DdsPublisher::create(c);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().find("imu_frame 'base_link'"), std::string::npos) << bad.error();
  c.publish_tf_static = false;  // e.g. the URDF has the frames: nothing to check
  EXPECT_TRUE(DdsPublisher::create(c).has_value());
}

}  // namespace
}  // namespace liod::publish
