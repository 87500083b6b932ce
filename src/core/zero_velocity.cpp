/// @file zero_velocity.cpp
/// Zero-velocity detection and update (zero_velocity.hpp).

#include "liod/core/zero_velocity.hpp"

#include <Eigen/Cholesky>

namespace liod {

bool imu_stationary(std::span<const ImuSample> imu, const NavState& x, const UpdateConfig& c) {
  if (imu.size() < static_cast<std::size_t>(kMinZeroVelocitySamples)) return false;
  math::Vec3 gyro_sum = math::Vec3::Zero();
  math::Vec3 accel_sum = math::Vec3::Zero();
  math::Vec3 accel_sq = math::Vec3::Zero();
  for (const ImuSample& s : imu) {
    if (s.saturated) return false;
    gyro_sum += s.gyro_radps - x.bg;
    accel_sum += s.accel_mps2;
    accel_sq += s.accel_mps2.cwiseProduct(s.accel_mps2);
  }
  const double n = static_cast<double>(imu.size());
  const math::Vec3 accel_mean = accel_sum / n;
  const math::Vec3 accel_var =
      (accel_sq / n - accel_mean.cwiseProduct(accel_mean)).cwiseMax(0.0) * (n / (n - 1.0));
  if ((gyro_sum / n).norm() >= c.zero_velocity_gyro_max) return false;
  if (accel_var.maxCoeff() >= c.zero_velocity_accel_std * c.zero_velocity_accel_std) return false;
  const math::Vec3 a_world = x.R_world_imu * (accel_mean - x.ba) + x.gravity.vec();
  return a_world.norm() < c.zero_velocity_accel_max;
}

void zero_velocity_update(NavState& x, Mat24& P, double sigma_mps) {
  constexpr int v = ErrIdx::kVel;
  const math::Mat3 S = P.block<3, 3>(v, v) + sigma_mps * sigma_mps * math::Mat3::Identity();
  const Eigen::LDLT<math::Mat3> ldlt(S);
  // K = P H^T S^-1, with H selecting the velocity block: K^T = S^-1 P.middleRows(v).
  const Eigen::Matrix<double, 3, ErrIdx::kDim> Kt = ldlt.solve(P.middleRows<3>(v));
  const Vec24 dx = Kt.transpose() * (-x.v_world);
  // Joseph form (I - K H) P (I - K H)^T + K R K^T, symmetric and positive by construction.
  Mat24 IKH = Mat24::Identity();
  IKH.middleCols<3>(v) -= Kt.transpose();
  const Mat24 P_new = IKH * P * IKH.transpose() + sigma_mps * sigma_mps * Kt.transpose() * Kt;
  x = boxplus(x, dx);
  // The reset of the rotation blocks to the new mean (reset_jacobian) is omitted: a zero-velocity
  // step changes the attitude by micro-radians.
  P = 0.5 * (P_new + P_new.transpose());
}

}  // namespace liod
