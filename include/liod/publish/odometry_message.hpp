#pragma once
/// @file odometry_message.hpp
/// What liod publishes as nav_msgs/Odometry, independent of DDS, and the pure conversions that
/// produce it: estimator state -> OdometryMessage (frames and covariance), ROS time, ROS topic ->
/// DDS topic name.
///
/// Frames: `world` is the estimator's world frame (liod/core/odometry.hpp: z up, the IMU at the
/// origin with yaw 0 at initialisation); `base` is the body frame named by
/// PublisherConfig::base_frame, rigidly attached to the IMU by T_imu_base (identity when base_link
/// is the IMU); `odom` (REP-105) is the world frame moved so that the base starts at its origin:
/// odom = the base's pose at initialisation, gravity-aligned (z up) with the base's yaw 0
/// (OdomOrigin, odom_origin()). With the base at the IMU, odom is the world frame. Every
/// re-initialisation of the estimator starts a new world frame, and with it a new odom frame, as
/// it did before base frames existed. All functions are pure and thread-safe.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <expected>
#include <string>
#include <string_view>

#include "liod/publish/publisher_config.hpp"
#include "liod/types/nav_state.hpp"
#include "liod/types/stamp.hpp"

namespace liod::publish {

using Mat6 = Eigen::Matrix<double, 6, 6>;

/// Row/column offsets of the 6x6 ROS covariances (geometry_msgs PoseWithCovariance and
/// TwistWithCovariance: x, y, z, rotation about X, about Y, about Z).
struct RosCovIdx {
  static constexpr int kLin = 0;  ///< x, y, z (3)
  static constexpr int kAng = 3;  ///< rotation / angular rate about X, Y, Z (3)
  static constexpr int kDim = 6;
};

/// One odometry sample: the pose of the base frame in the odom frame and its velocity.
struct OdometryMessage {
  StampNs stamp_ns = 0;                                             ///< header.stamp [ns]
  Eigen::Vector3d p_odom_base_m = Eigen::Vector3d::Zero();          ///< base origin in odom [m]
  Eigen::Quaterniond q_odom_base = Eigen::Quaterniond::Identity();  ///< R_odom_base, unit
  Eigen::Vector3d v_base_mps = Eigen::Vector3d::Zero();    ///< linear velocity, base frame [m/s]
  Eigen::Vector3d w_base_radps = Eigen::Vector3d::Zero();  ///< angular velocity, base frame
  /// Pose covariance, RosCovIdx order: position in odom [m^2]; rotation as a perturbation about the
  /// fixed odom axes, R = exp(dphi) R_odom_base [rad^2] (the "fixed-axis" convention of
  /// geometry_msgs/PoseWithCovariance).
  Mat6 pose_covariance = Mat6::Zero();
  /// Twist covariance, RosCovIdx order, in the base frame [(m/s)^2, (rad/s)^2].
  Mat6 twist_covariance = Mat6::Zero();
};

/// Rigid mounting of the base frame on the IMU: T_imu_base maps base points into the IMU frame.
struct BaseExtrinsic {
  Eigen::Matrix3d R_imu_base = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_imu_base_m = Eigen::Vector3d::Zero();  ///< base origin in the IMU frame [m]
};

/// T_odom_world: where the odom frame lies in the estimator's world frame (a rotation about z and
/// a translation, so odom is z up as the world is). Identity: odom = world.
struct OdomOrigin {
  Eigen::Matrix3d R_odom_world = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_odom_world_m = Eigen::Vector3d::Zero();  ///< world origin in odom [m]
};

/// The odom frame of an estimator run that started with the IMU at (R_world_imu0, p_world_imu0)
/// (Odometry::initial_state()): the base's pose then, T_world_base0 = T_world_imu0 T_imu_base,
/// with its roll and pitch taken out: origin at the base's origin, z up, x along the base's x
/// axis projected onto the horizontal (yaw = atan2(R(1,0), R(0,0)) of R_world_base0; 0 if the
/// base's x axis is vertical). T_odom_world = T_world_odom^-1.
OdomOrigin odom_origin(const Eigen::Matrix3d& R_world_imu0, const Eigen::Vector3d& p_world_imu0_m,
                       const BaseExtrinsic& extrinsic);

/// The 12 x 24 Jacobian J of (pose, twist) of the base frame with respect to the filter's error
/// state (liod/types/nav_state.hpp: right-perturbed R_world_imu, p_world_imu, v_world, gyro bias),
/// rows [dp_odom(3) dphi_odom(3) dv_base(3) dw_base(3)], so that the published covariances are the
/// diagonal 6x6 blocks of J P J^T. The first-order propagation, with
///   R_b = R R_ib, p_b = p + R t_ib, w_b = R_ib^T (gyro - bg), v_b = R_ib^T (R^T v + w x t_ib)
/// (w = gyro - bg in the IMU frame) and R = R_hat exp(dtheta), bg = bg_hat + dbg:
///   dp_b = dp - R [t_ib]x dtheta,          dphi = R dtheta,
///   dv_b = R_ib^T ([R^T v]x dtheta + R^T dv + [t_ib]x dbg),   dw_b = -R_ib^T dbg.
/// The gyro measurement noise is not part of the state and not included.
/// J does not depend on the angular rate itself. With an odom origin other than the world's, the
/// pose rows are rotated by R_odom_world (position and the fixed-axis rotation perturbation are
/// both vectors in the parent frame); the twist rows are in the base frame and do not change.
Eigen::Matrix<double, 12, ErrIdx::kDim> odometry_jacobian(const NavState& state,
                                                          const BaseExtrinsic& extrinsic = {},
                                                          const OdomOrigin& origin = {});

/// Builds the published sample from the filter state and covariance (Mat24 in ErrIdx order):
/// pose T_odom_base = T_odom_world T_world_imu T_imu_base, velocity in the base frame, covariances
/// J P J^T (odometry_jacobian()) split into the pose and twist blocks. `gyro_imu_radps` is the
/// latest raw gyro reading (the bias is subtracted here); `stamp_ns` is the stamp to publish
/// (the caller decides sensor or host time). For the IMU-rate output (Odometry::predict(), mean
/// only) pass the covariance of the last update: the published covariance then lags by up to one
/// scan period.
OdometryMessage make_odometry_message(StampNs stamp_ns, const NavState& state,
                                      const Mat24& covariance,
                                      const Eigen::Vector3d& gyro_imu_radps,
                                      const BaseExtrinsic& extrinsic = {},
                                      const OdomOrigin& origin = {});

/// The drift an odometry's covariance must carry for its consumers: see DriftModel
/// (publisher_config.hpp) for why and how it is set.
/// The pose covariance (RosCovIdx order, odom frame) of the drift after `distance_m` travelled:
/// diag((f d)^2, (f d)^2, (f d)^2, 0, 0, (y d)^2).
Mat6 drift_covariance(const DriftModel& model, double distance_m);

/// Distance travelled along a path of positions since the last reset (the sum of the straight
/// steps between consecutive positions) [m].
class TravelledDistance {
 public:
  void add(const Eigen::Vector3d& position_m) {
    if (have_last_) metres_ += (position_m - last_).norm();
    last_ = position_m;
    have_last_ = true;
  }
  void reset() { *this = TravelledDistance{}; }
  [[nodiscard]] double metres() const { return metres_; }

 private:
  Eigen::Vector3d last_ = Eigen::Vector3d::Zero();
  double metres_ = 0.0;
  bool have_last_ = false;
};

/// builtin_interfaces/Time from ns: sec = floor(ns / 1e9), 0 <= nanosec < 1e9 (as rclcpp).
struct RosTime {
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;
};
/// Error when the seconds do not fit int32 (before 1901 or after 2038-01-19 on the Unix epoch).
std::expected<RosTime, std::string> to_ros_time(StampNs stamp_ns);
/// Inverse of to_ros_time().
constexpr StampNs from_ros_time(std::int32_t sec, std::uint32_t nanosec) {
  return static_cast<StampNs>(sec) * kNsPerSecond + static_cast<StampNs>(nanosec);
}

/// ROS 2 topic -> DDS topic: "rt/" + the fully qualified name without its leading slash
/// ("/liod/odometry" -> "rt/liod/odometry"; a relative "tf" is taken in the root namespace).
/// Validates the ROS name rules (tokens of [A-Za-z0-9_] not starting with a digit, separated by
/// single slashes, no trailing slash, no '~' or substitutions); errors quote the name.
std::expected<std::string, std::string> to_dds_topic_name(std::string_view ros_topic);

}  // namespace liod::publish
