// The frames math of liod/publish/frames.hpp and odometry_message.hpp's odom origin, against
// brute force: 4x4 homogeneous matrices for the transform chains and finite differences of a
// moving base for the published velocities (the Jacobian with an odom origin is checked by
// numeric differentiation in test_odometry_message.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "liod/math/so3.hpp"
#include "liod/publish/frames.hpp"
#include "liod/publish/odometry_message.hpp"

namespace liod::publish {
namespace {

using Mat4 = Eigen::Matrix4d;

Mat4 homogeneous(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Mat4 T = Mat4::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}
Mat4 homogeneous(const RigidTransform& T) {
  return homogeneous(T.R, T.t_m);
}

RigidTransform random_transform(std::mt19937_64& rng, double scale = 1.0) {
  std::normal_distribution<double> n(0.0, 1.0);
  return {math::exp_so3(Eigen::Vector3d(n(rng), n(rng), n(rng))),
          scale * Eigen::Vector3d(n(rng), n(rng), n(rng))};
}

/// The mounting of the integration test: 0.3 / -0.1 / 0.5 m, yaw 90 deg then pitch 20 deg.
RigidTransform test_mounting() {
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(20.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitY()))
          .toRotationMatrix();
  return {R, Eigen::Vector3d(0.3, -0.1, 0.5)};
}

TEST(Frames, TransformChainsMatchHomogeneousMatrices) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform a = random_transform(rng);
    const RigidTransform b = random_transform(rng);
    EXPECT_LT((homogeneous(a * b) - homogeneous(a) * homogeneous(b)).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((homogeneous(a.inverse()) - homogeneous(a).inverse()).cwiseAbs().maxCoeff(), 1e-12);
    const Eigen::Vector3d p(0.5, -1.5, 2.0);
    EXPECT_LT((a.apply(p) - (homogeneous(a) * p.homogeneous()).head<3>()).norm(), 1e-12);
  }
}

TEST(Frames, BaseExtrinsicIsTheInverseMountingAndTheLidarChainsThroughTheImu) {
  std::mt19937_64 rng(12);
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform T_base_imu = random_transform(rng);
    const RigidTransform T_imu_lidar = random_transform(rng, 0.2);
    const BaseExtrinsic e = base_extrinsic(T_base_imu);
    // A point of the base frame, mapped into the IMU frame by T_imu_base and back by T_base_imu.
    const Eigen::Vector3d p_base(1.0, 2.0, -0.5);
    const Eigen::Vector3d p_imu = e.R_imu_base * p_base + e.t_imu_base_m;
    EXPECT_LT((T_base_imu.apply(p_imu) - p_base).norm(), 1e-12);
    // A LiDAR point: into the IMU frame, then into the base frame, one step at a time.
    const StaticFrames f = static_frames(T_base_imu, T_imu_lidar);
    const Eigen::Vector3d p_lidar(-3.0, 0.25, 4.0);
    const Eigen::Vector3d brute =
        T_base_imu.R * (T_imu_lidar.R * p_lidar + T_imu_lidar.t_m) + T_base_imu.t_m;
    EXPECT_LT((f.T_base_lidar.apply(p_lidar) - brute).norm(), 1e-12);
    EXPECT_LT((f.T_base_imu.apply(p_imu) - p_base).norm(), 1e-12);
  }
}

TEST(Frames, OdomStartsAtTheBaseGravityAlignedWithTheBaseYawZero) {
  std::mt19937_64 rng(13);
  std::normal_distribution<double> n(0.0, 0.2);
  for (int trial = 0; trial < 20; ++trial) {
    // An initialiser's start: the IMU at the origin, roll and pitch only.
    const Eigen::Matrix3d R0 = (Eigen::AngleAxisd(n(rng), Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(n(rng), Eigen::Vector3d::UnitX()))
                                   .toRotationMatrix();
    const RigidTransform T_base_imu = trial == 0 ? test_mounting() : random_transform(rng, 0.5);
    const BaseExtrinsic e = base_extrinsic(T_base_imu);
    const OdomOrigin o = odom_origin(R0, Eigen::Vector3d::Zero(), e);
    // A rotation about z only: z stays up.
    EXPECT_LT((o.R_odom_world * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
    EXPECT_NEAR(o.R_odom_world.determinant(), 1.0, 1e-12);
    // The base's pose at the start, published through make_odometry_message.
    NavState x;
    x.R_world_imu = R0;
    const OdometryMessage m = make_odometry_message(0, x, Mat24::Zero(), x.bg, e, o);
    EXPECT_LT(m.p_odom_base_m.norm(), 1e-12) << trial;
    const Eigen::Matrix3d R_odom_base = m.q_odom_base.toRotationMatrix();
    // Its x axis projected onto the horizontal points along odom +x: yaw 0.
    EXPECT_NEAR(R_odom_base(1, 0), 0.0, 1e-12) << trial;
    EXPECT_GT(R_odom_base(0, 0), 0.0) << trial;
    // Roll and pitch are the base's own: its z axis makes the same angle with the vertical.
    const Eigen::Matrix3d R_world_base = R0 * e.R_imu_base;
    EXPECT_NEAR(R_odom_base(2, 2), R_world_base(2, 2), 1e-12);
  }
}

TEST(Frames, OdomIsTheWorldWhenTheBaseIsTheImu) {
  const Eigen::Matrix3d R0 = (Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX()))
                                 .toRotationMatrix();
  const OdomOrigin o = odom_origin(R0, Eigen::Vector3d::Zero(), BaseExtrinsic{});
  EXPECT_LT((o.R_odom_world - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT(o.p_odom_world_m.norm(), 1e-15);
}

/// A smooth IMU motion: position, attitude, and their rates (world velocity, body angular rate).
struct ImuMotion {
  static Eigen::Vector3d p(double t) {
    return {2.0 * std::sin(0.7 * t), 1.5 * std::cos(0.4 * t), 0.3 * t};
  }
  static Eigen::Matrix3d R(double t) {
    return math::exp_so3(Eigen::Vector3d(0.2 * std::sin(t), 0.1 * t, 0.8 * t));
  }
};

TEST(Frames, PublishedVelocitiesAreTheFiniteDifferencesOfTheBasePose) {
  const RigidTransform T_base_imu = test_mounting();
  const BaseExtrinsic e = base_extrinsic(T_base_imu);
  OdomOrigin o;
  o.R_odom_world = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  o.p_odom_world_m = Eigen::Vector3d(1.0, -2.0, 0.5);
  constexpr double h = 1e-5;
  for (const double t : {0.0, 0.8, 2.5}) {
    // The filter's state at t: the velocity and body rate differentiated numerically.
    NavState x;
    x.R_world_imu = ImuMotion::R(t);
    x.p_world_imu = ImuMotion::p(t);
    x.v_world = (ImuMotion::p(t + h) - ImuMotion::p(t - h)) / (2 * h);
    const Eigen::Vector3d w_imu =
        math::log_so3(ImuMotion::R(t - h).transpose() * ImuMotion::R(t + h)) / (2 * h);
    x.bg = Eigen::Vector3d(0.01, -0.02, 0.03);
    const OdometryMessage m = make_odometry_message(0, x, Mat24::Zero(), w_imu + x.bg, e, o);
    // The base's pose by brute force: T_odom_world T_world_imu T_imu_base as 4x4 matrices.
    const auto base_pose = [&](double s) {
      return Mat4(homogeneous(o.R_odom_world, o.p_odom_world_m) *
                  homogeneous(ImuMotion::R(s), ImuMotion::p(s)) *
                  homogeneous(T_base_imu).inverse());
    };
    const Mat4 T = base_pose(t);
    EXPECT_LT((m.p_odom_base_m - T.topRightCorner<3, 1>()).norm(), 1e-12);
    EXPECT_LT((m.q_odom_base.toRotationMatrix() - T.topLeftCorner<3, 3>()).norm(), 1e-12);
    const Eigen::Matrix3d R_b = T.topLeftCorner<3, 3>();
    const Eigen::Vector3d v_odom =
        (base_pose(t + h).topRightCorner<3, 1>() - base_pose(t - h).topRightCorner<3, 1>()) /
        (2 * h);
    const Eigen::Matrix3d R_minus = base_pose(t - h).topLeftCorner<3, 3>();
    const Eigen::Matrix3d R_plus = base_pose(t + h).topLeftCorner<3, 3>();
    const Eigen::Vector3d w_base = math::log_so3(R_minus.transpose() * R_plus) / (2 * h);
    EXPECT_LT((m.v_base_mps - R_b.transpose() * v_odom).norm(), 1e-6) << t;
    EXPECT_LT((m.w_base_radps - w_base).norm(), 1e-6) << t;
  }
}

TEST(PathHistory, KeepsTheLatestPosesInOrderAndDecimatesByDistance) {
  PathHistory every(3, 0.0);
  for (int i = 0; i < 10; ++i) {
    StampedPose p;
    p.stamp_ns = i;
    p.p = Eigen::Vector3d(0.01 * i, 0.0, 0.0);
    EXPECT_TRUE(every.add(p));
    const auto poses = every.poses();
    ASSERT_EQ(poses.size(), std::min(i + 1, 3));
    for (std::size_t k = 0; k < poses.size(); ++k) {
      EXPECT_EQ(poses[k].stamp_ns, i + 1 - static_cast<StampNs>(poses.size() - k));
    }
  }
  every.clear();
  EXPECT_TRUE(every.poses().empty());

  PathHistory sparse(100, 1.0);
  int kept = 0;
  for (int i = 0; i <= 40; ++i) {
    StampedPose p;
    p.stamp_ns = i;
    p.p = Eigen::Vector3d(0.25 * i, 0.0, 0.0);  // a pose every 0.25 m: every 4th is 1 m on
    kept += sparse.add(p) ? 1 : 0;
  }
  EXPECT_EQ(kept, 11);
  ASSERT_EQ(sparse.poses().size(), 11u);
  EXPECT_EQ(sparse.poses().front().stamp_ns, 0);
  EXPECT_EQ(sparse.poses().back().stamp_ns, 40);
  EXPECT_EQ(PathHistory(0, 0.0).max_poses(), 1u);
}

}  // namespace
}  // namespace liod::publish
