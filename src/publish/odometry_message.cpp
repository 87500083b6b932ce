#include "liod/publish/odometry_message.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include "liod/math/so3.hpp"

namespace liod::publish {

namespace {

/// Rows of the Jacobian of odometry_jacobian().
struct OdomRow {
  static constexpr int kPos = 0;
  static constexpr int kRot = 3;
  static constexpr int kVel = 6;
  static constexpr int kAngVel = 9;
  static constexpr int kDim = 12;
};

bool is_token_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
}

}  // namespace

Mat6 drift_covariance(const DriftModel& model, double distance_m) {
  constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
  const double d = std::max(distance_m, 0.0);
  const double sigma_pos_m = model.translation_fraction * d;
  const double sigma_yaw_rad = model.yaw_deg_per_m * kDegToRad * d;
  Mat6 c = Mat6::Zero();
  for (int i = 0; i < 3; ++i)
    c(RosCovIdx::kLin + i, RosCovIdx::kLin + i) = sigma_pos_m * sigma_pos_m;
  c(RosCovIdx::kAng + 2, RosCovIdx::kAng + 2) = sigma_yaw_rad * sigma_yaw_rad;
  return c;
}

OdomOrigin odom_origin(const Eigen::Matrix3d& R_world_imu0, const Eigen::Vector3d& p_world_imu0_m,
                       const BaseExtrinsic& extrinsic) {
  const Eigen::Matrix3d R_world_base0 = R_world_imu0 * extrinsic.R_imu_base;
  const Eigen::Vector3d p_world_base0 = p_world_imu0_m + R_world_imu0 * extrinsic.t_imu_base_m;
  const double yaw = std::atan2(R_world_base0(1, 0), R_world_base0(0, 0));
  OdomOrigin o;
  o.R_odom_world = Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  o.p_odom_world_m = -(o.R_odom_world * p_world_base0);
  return o;
}

Eigen::Matrix<double, 12, ErrIdx::kDim> odometry_jacobian(const NavState& state,
                                                          const BaseExtrinsic& extrinsic,
                                                          const OdomOrigin& origin) {
  const Eigen::Matrix3d& R = state.R_world_imu;
  const Eigen::Matrix3d R_base_imu = extrinsic.R_imu_base.transpose();
  const Eigen::Vector3d& t = extrinsic.t_imu_base_m;
  const Eigen::Vector3d v_imu = R.transpose() * state.v_world;

  Eigen::Matrix<double, OdomRow::kDim, ErrIdx::kDim> J;
  J.setZero();
  const Eigen::Matrix3d& R_ow = origin.R_odom_world;
  J.block<3, 3>(OdomRow::kPos, ErrIdx::kPos) = R_ow;
  J.block<3, 3>(OdomRow::kPos, ErrIdx::kRot) = -R_ow * R * math::hat(t);
  J.block<3, 3>(OdomRow::kRot, ErrIdx::kRot) = R_ow * R;
  J.block<3, 3>(OdomRow::kVel, ErrIdx::kRot) = R_base_imu * math::hat(v_imu);
  J.block<3, 3>(OdomRow::kVel, ErrIdx::kVel) = R_base_imu * R.transpose();
  J.block<3, 3>(OdomRow::kVel, ErrIdx::kBg) = R_base_imu * math::hat(t);
  J.block<3, 3>(OdomRow::kAngVel, ErrIdx::kBg) = -R_base_imu;
  return J;
}

OdometryMessage make_odometry_message(StampNs stamp_ns, const NavState& state,
                                      const Mat24& covariance,
                                      const Eigen::Vector3d& gyro_imu_radps,
                                      const BaseExtrinsic& extrinsic, const OdomOrigin& origin) {
  const Eigen::Matrix3d& R = state.R_world_imu;
  const Eigen::Matrix3d R_base_imu = extrinsic.R_imu_base.transpose();
  const Eigen::Vector3d w_imu = gyro_imu_radps - state.bg;

  OdometryMessage msg;
  msg.stamp_ns = stamp_ns;
  const Eigen::Matrix3d& R_ow = origin.R_odom_world;
  msg.p_odom_base_m =
      R_ow * (state.p_world_imu + R * extrinsic.t_imu_base_m) + origin.p_odom_world_m;
  msg.q_odom_base = Eigen::Quaterniond(R_ow * R * extrinsic.R_imu_base).normalized();
  msg.v_base_mps =
      R_base_imu * (R.transpose() * state.v_world + w_imu.cross(extrinsic.t_imu_base_m));
  msg.w_base_radps = R_base_imu * w_imu;

  const auto J = odometry_jacobian(state, extrinsic, origin);
  const Eigen::Matrix<double, 12, 12> C = J * covariance * J.transpose();
  msg.pose_covariance = C.block<6, 6>(OdomRow::kPos, OdomRow::kPos);
  msg.twist_covariance = C.block<6, 6>(OdomRow::kVel, OdomRow::kVel);
  return msg;
}

std::expected<RosTime, std::string> to_ros_time(StampNs stamp_ns) {
  StampNs sec = stamp_ns / kNsPerSecond;
  StampNs rem = stamp_ns % kNsPerSecond;
  if (rem < 0) {
    rem += kNsPerSecond;
    --sec;
  }
  if (sec < std::numeric_limits<std::int32_t>::min() ||
      sec > std::numeric_limits<std::int32_t>::max()) {
    return std::unexpected("stamp " + std::to_string(stamp_ns) +
                           " ns does not fit builtin_interfaces/Time (int32 seconds)");
  }
  return RosTime{static_cast<std::int32_t>(sec), static_cast<std::uint32_t>(rem)};
}

std::expected<std::string, std::string> to_dds_topic_name(std::string_view ros_topic) {
  const auto fail = [&](const char* why) {
    return std::unexpected("ROS topic name '" + std::string(ros_topic) + "' is invalid: " + why);
  };
  std::string_view name = ros_topic;
  if (!name.empty() && name.front() == '/') name.remove_prefix(1);
  if (name.empty()) return fail("empty");
  if (name.back() == '/') return fail("ends with '/'");
  bool token_start = true;
  for (const char c : name) {
    if (c == '/') {
      if (token_start) return fail("empty token ('//')");
      token_start = true;
      continue;
    }
    if (!is_token_char(c)) return fail("only letters, digits, '_' and '/' are allowed");
    if (token_start && std::isdigit(static_cast<unsigned char>(c)) != 0) {
      return fail("a token starts with a digit");
    }
    token_start = false;
  }
  return "rt/" + std::string(name);
}

}  // namespace liod::publish
