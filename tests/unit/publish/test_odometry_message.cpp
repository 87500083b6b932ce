#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "liod/math/numeric_diff.hpp"
#include "liod/math/so3.hpp"
#include "liod/publish/odometry_message.hpp"

namespace liod::publish {
namespace {

using Vec12 = Eigen::Matrix<double, 12, 1>;

NavState random_state(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  NavState x;
  x.stamp_ns = 42;
  x.gravity = math::S2::create(Eigen::Vector3d(0.0, 0.0, -9.81), 9.81).value();
  Vec24 d;
  for (int i = 0; i < ErrIdx::kDim; ++i) d(i) = n(rng);
  return boxplus(x, d);
}

BaseExtrinsic random_extrinsic(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 0.5);
  BaseExtrinsic e;
  e.R_imu_base = math::exp_so3(Eigen::Vector3d(n(rng), n(rng), n(rng)));
  e.t_imu_base_m = Eigen::Vector3d(n(rng), n(rng), n(rng));
  return e;
}

Mat24 random_covariance(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 0.1);
  Mat24 A;
  for (int r = 0; r < ErrIdx::kDim; ++r) {
    for (int c = 0; c < ErrIdx::kDim; ++c) A(r, c) = n(rng);
  }
  return A * A.transpose() + 1e-4 * Mat24::Identity();
}

/// Error between two published samples in the order of odometry_jacobian()'s rows: position,
/// fixed-axis rotation log(R1 R2^T), body linear and angular velocity.
Vec12 message_minus(const OdometryMessage& a, const OdometryMessage& b) {
  Vec12 e;
  e.segment<3>(0) = a.p_odom_base_m - b.p_odom_base_m;
  e.segment<3>(3) = math::log_so3(a.q_odom_base.toRotationMatrix() *
                                  b.q_odom_base.toRotationMatrix().transpose());
  e.segment<3>(6) = a.v_base_mps - b.v_base_mps;
  e.segment<3>(9) = a.w_base_radps - b.w_base_radps;
  return e;
}

TEST(OdometryMessage, JacobianMatchesNumericDifferentiation) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const NavState x = random_state(rng);
    const BaseExtrinsic ext = random_extrinsic(rng);
    const Eigen::Vector3d gyro(0.3, -0.2, 0.9);
    const auto f = [&](const NavState& s) {
      return make_odometry_message(0, s, Mat24::Zero(), gyro, ext);
    };
    const auto plus = [](const NavState& s, const Vec24& d) { return boxplus(s, d); };
    const auto J_num = math::numeric_jacobian_manifold<ErrIdx::kDim>(f, x, plus, message_minus);
    const auto J = odometry_jacobian(x, ext);
    EXPECT_LT((J - J_num).cwiseAbs().maxCoeff(), 1e-6) << trial << "\n" << J - J_num;
  }
}

TEST(OdometryMessage, JacobianWithAnOdomOriginMatchesNumericDifferentiation) {
  std::mt19937_64 rng(14);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const NavState x = random_state(rng);
    const BaseExtrinsic e = random_extrinsic(rng);
    OdomOrigin o;
    o.R_odom_world = Eigen::AngleAxisd(n(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    o.p_odom_world_m = Eigen::Vector3d(n(rng), n(rng), n(rng));
    const Eigen::Vector3d gyro(0.3, -0.2, 0.9);
    const auto f = [&](const NavState& s) {
      return make_odometry_message(0, s, Mat24::Zero(), gyro, e, o);
    };
    const auto plus = [](const NavState& s, const Vec24& d) { return boxplus(s, d); };
    const auto J_num = math::numeric_jacobian_manifold<ErrIdx::kDim>(f, x, plus, message_minus);
    EXPECT_LT((odometry_jacobian(x, e, o) - J_num).cwiseAbs().maxCoeff(), 1e-6) << trial;
  }
}

TEST(OdometryMessage, CovarianceIsPropagatedThroughTheJacobian) {
  std::mt19937_64 rng(8);
  const NavState x = random_state(rng);
  const BaseExtrinsic ext = random_extrinsic(rng);
  const Mat24 P = random_covariance(rng);
  const Eigen::Vector3d gyro(0.1, 0.2, -0.3);
  const OdometryMessage msg = make_odometry_message(5, x, P, gyro, ext);
  const auto f = [&](const NavState& s) { return make_odometry_message(0, s, P, gyro, ext); };
  const auto plus = [](const NavState& s, const Vec24& d) { return boxplus(s, d); };
  const auto J = math::numeric_jacobian_manifold<ErrIdx::kDim>(f, x, plus, message_minus);
  const Eigen::Matrix<double, 12, 12> C = J * P * J.transpose();
  EXPECT_LT((msg.pose_covariance - C.topLeftCorner<6, 6>()).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((msg.twist_covariance - C.bottomRightCorner<6, 6>()).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((msg.pose_covariance - msg.pose_covariance.transpose()).norm(), 1e-12);
  EXPECT_EQ(msg.stamp_ns, 5);
}

TEST(OdometryMessage, BodyRollVarianceBecomesVarianceAboutTheRotatedOdomAxis) {
  // Yaw +90 deg: the IMU x axis points along odom y, so uncertainty about IMU x (roll) is
  // uncertainty about the fixed odom y axis. Position and velocity blocks are re-ordered only.
  NavState x;
  x.R_world_imu = math::exp_so3(Eigen::Vector3d(0.0, 0.0, std::numbers::pi / 2.0));
  x.p_world_imu = Eigen::Vector3d(1.0, 2.0, 3.0);
  x.v_world = Eigen::Vector3d(1.0, 0.0, 0.0);
  Mat24 P = Mat24::Zero();
  P(ErrIdx::kRot + 0, ErrIdx::kRot + 0) = 0.04;  // roll about IMU x [rad^2]
  P(ErrIdx::kPos + 2, ErrIdx::kPos + 2) = 0.25;  // z [m^2]
  P(ErrIdx::kBg + 2, ErrIdx::kBg + 2) = 1e-6;    // gyro bias z [(rad/s)^2]
  const OdometryMessage msg = make_odometry_message(0, x, P, Eigen::Vector3d::Zero());
  EXPECT_NEAR(msg.pose_covariance(RosCovIdx::kAng + 1, RosCovIdx::kAng + 1), 0.04, 1e-12);
  EXPECT_NEAR(msg.pose_covariance(RosCovIdx::kAng + 0, RosCovIdx::kAng + 0), 0.0, 1e-12);
  EXPECT_NEAR(msg.pose_covariance(RosCovIdx::kLin + 2, RosCovIdx::kLin + 2), 0.25, 1e-12);
  EXPECT_NEAR(msg.twist_covariance(RosCovIdx::kAng + 2, RosCovIdx::kAng + 2), 1e-6, 1e-15);
  // Moving along odom x while facing odom y: the body sees the motion along its -y axis.
  EXPECT_NEAR(msg.v_base_mps.x(), 0.0, 1e-12);
  EXPECT_NEAR(msg.v_base_mps.y(), -1.0, 1e-12);
  EXPECT_NEAR((msg.p_odom_base_m - x.p_world_imu).norm(), 0.0, 1e-12);
}

TEST(OdometryMessage, LeverArmAddsRotationalVelocityAndBiasSubtracted) {
  // Base 1 m ahead of the IMU along its x, turning at 1 rad/s about z: the base moves at 1 m/s
  // along +y in the body frame.
  NavState x;
  x.bg = Eigen::Vector3d(0.0, 0.0, 0.5);
  BaseExtrinsic ext;
  ext.t_imu_base_m = Eigen::Vector3d(1.0, 0.0, 0.0);
  const OdometryMessage msg =
      make_odometry_message(0, x, Mat24::Zero(), Eigen::Vector3d(0.0, 0.0, 1.5), ext);
  EXPECT_NEAR(msg.w_base_radps.z(), 1.0, 1e-12);
  EXPECT_NEAR(msg.v_base_mps.y(), 1.0, 1e-12);
  EXPECT_NEAR(msg.p_odom_base_m.x(), 1.0, 1e-12);
}

TEST(DriftCovariance, GrowsWithTheSquareOfTheDistanceOnPositionAndYawOnly) {
  const DriftModel m{.translation_fraction = 0.01, .yaw_deg_per_m = 0.02};
  EXPECT_TRUE(drift_covariance(m, 0.0).isZero());
  EXPECT_TRUE(drift_covariance(m, -5.0).isZero());  // no negative distance
  const Mat6 c = drift_covariance(m, 50.0);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(c(i, i), 0.5 * 0.5);  // 1 % of 50 m, squared
  const double yaw_rad = 0.02 * 50.0 * 3.14159265358979323846 / 180.0;
  EXPECT_DOUBLE_EQ(c(RosCovIdx::kAng + 2, RosCovIdx::kAng + 2), yaw_rad * yaw_rad);
  // Roll and pitch (gravity observes them) and every off-diagonal term stay zero.
  Mat6 rest = c;
  for (int i = 0; i < 3; ++i) rest(i, i) = 0.0;
  rest(5, 5) = 0.0;
  EXPECT_TRUE(rest.isZero());
}

TEST(TravelledDistance, SumsTheStepsAndRestartsOnReset) {
  TravelledDistance d;
  EXPECT_EQ(d.metres(), 0.0);
  d.add({1.0, 0.0, 0.0});  // the first position is the start, no step
  EXPECT_EQ(d.metres(), 0.0);
  d.add({4.0, 4.0, 0.0});   // 5 m
  d.add({4.0, 4.0, -2.0});  // 2 m
  d.add({4.0, 4.0, 0.0});   // back again: 2 m more, a path length, not a displacement
  EXPECT_DOUBLE_EQ(d.metres(), 9.0);
  d.reset();
  EXPECT_EQ(d.metres(), 0.0);
  d.add({100.0, 0.0, 0.0});
  EXPECT_EQ(d.metres(), 0.0);
  d.add({100.0, 3.0, 4.0});
  EXPECT_DOUBLE_EQ(d.metres(), 5.0);
}

TEST(RosTime, SplitsNanosecondsLikeRclcpp) {
  const auto t = to_ros_time(1'500'000'001);
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(t->sec, 1);
  EXPECT_EQ(t->nanosec, 500'000'001u);
  const auto neg = to_ros_time(-1);
  ASSERT_TRUE(neg.has_value());
  EXPECT_EQ(neg->sec, -1);
  EXPECT_EQ(neg->nanosec, 999'999'999u);
  EXPECT_EQ(from_ros_time(neg->sec, neg->nanosec), -1);
  const StampNs big = StampNs{1'765'000'000} * kNsPerSecond + 123;
  const auto b = to_ros_time(big);
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(from_ros_time(b->sec, b->nanosec), big);
}

TEST(RosTime, RejectsStampsBeyondInt32Seconds) {
  const auto t = to_ros_time(StampNs{3'000'000'000} * kNsPerSecond);
  ASSERT_FALSE(t.has_value());
  EXPECT_NE(t.error().find("int32"), std::string::npos) << t.error();
}

TEST(DdsTopicName, PrefixesRtAndDropsTheLeadingSlash) {
  EXPECT_EQ(to_dds_topic_name("/liod/odometry").value(), "rt/liod/odometry");
  EXPECT_EQ(to_dds_topic_name("/tf").value(), "rt/tf");
  EXPECT_EQ(to_dds_topic_name("diagnostics").value(), "rt/diagnostics");
}

TEST(DdsTopicName, RejectsInvalidRosNames) {
  for (const char* bad :
       {"", "/", "/liod//odometry", "/liod/", "/liod/1st", "/li od", "~/x", "/liod/{ns}"}) {
    const auto r = to_dds_topic_name(bad);
    ASSERT_FALSE(r.has_value()) << bad;
    EXPECT_NE(r.error().find(std::string("'") + bad + "'"), std::string::npos) << r.error();
  }
}

}  // namespace
}  // namespace liod::publish
