#pragma once
/// @file nav_state.hpp
/// The estimator's state on the manifold SO(3) x R^3 x R^3 x R^3 x R^3 x S2 x SO(3) x R^3 x R
/// and its 24-dimensional error state, after IKFoM (He et al., arXiv 2102.03804) and FAST-LIO2
/// (Xu et al., arXiv 2107.06829, Sec. III-C).
///
/// Frames: `world` is the odometry frame (z up, gravity (0, 0, -g) at initialisation, see
/// imu_initializer.hpp), `imu` the IMU body frame, `lidar` the LiDAR output frame.
/// Rotation components are perturbed on the right: R boxplus d = R exp(d) (liod/math/so3.hpp);
/// gravity is an S2 point with the boxplus of liod/math/s2.hpp; all other components are
/// Euclidean. All functions are pure and thread-safe.

#include <Eigen/Core>

#include "liod/math/s2.hpp"
#include "liod/math/so3.hpp"
#include "liod/types/stamp.hpp"

namespace liod {

/// Offsets of the error-state blocks in a Vec24 / rows and columns of a Mat24.
struct ErrIdx {
  static constexpr int kRot = 0;          ///< rotation of R_world_imu, body frame [rad] (3)
  static constexpr int kPos = 3;          ///< p_world_imu [m] (3)
  static constexpr int kVel = 6;          ///< v_world [m/s] (3)
  static constexpr int kBg = 9;           ///< gyro bias [rad/s] (3)
  static constexpr int kBa = 12;          ///< accelerometer bias [m/s^2] (3)
  static constexpr int kGrav = 15;        ///< gravity, S2 tangent [rad] (2)
  static constexpr int kRotExt = 17;      ///< rotation of R_imu_lidar, right perturbation [rad] (3)
  static constexpr int kPosExt = 20;      ///< t_imu_lidar [m] (3)
  static constexpr int kTimeOffset = 23;  ///< time offset [s] (1)
  static constexpr int kDim = 24;
};

using Vec24 = Eigen::Matrix<double, ErrIdx::kDim, 1>;
using Mat24 = Eigen::Matrix<double, ErrIdx::kDim, ErrIdx::kDim>;

/// The filter state at one instant of the IMU clock.
struct NavState {
  StampNs stamp_ns = 0;  ///< the instant the state refers to, IMU clock [ns]
  math::Mat3 R_world_imu = math::Mat3::Identity();
  math::Vec3 p_world_imu = math::Vec3::Zero();  ///< [m]
  math::Vec3 v_world = math::Vec3::Zero();      ///< velocity of the IMU in world [m/s]
  math::Vec3 bg = math::Vec3::Zero();           ///< gyro bias, IMU frame [rad/s]
  math::Vec3 ba = math::Vec3::Zero();           ///< accelerometer bias, IMU frame [m/s^2]
  /// Gravity in world [m/s^2]; its length is the configured gravity and its pole (the S2 basis
  /// anchor) the initial gravity direction, so the basis stays regular.
  math::S2 gravity;
  math::Mat3 R_imu_lidar = math::Mat3::Identity();
  math::Vec3 t_imu_lidar = math::Vec3::Zero();  ///< [m]
  double time_offset_s = 0.0;  ///< LiDAR clock minus IMU clock [s]: t_imu = t_lidar - offset
};

/// x boxplus dx (IKFoM's compound boxplus, block by block; stamp unchanged).
NavState boxplus(const NavState& x, const Vec24& dx);
/// x1 boxminus x2, so that boxplus(x2, boxminus(x1, x2)) == x1 (for rotations below pi).
Vec24 boxminus(const NavState& x1, const NavState& x2);

/// J = d((x boxplus d) boxminus x0)/d(d) at d = 0 (block diagonal): the Jacobian J^kappa of the
/// iterated update (IKFoM Sec. IV-C, FAST-LIO2 Eq. 16): rotation blocks Jr^-1(x boxminus x0),
/// gravity block the S2 boxminus Jacobian, identity elsewhere.
Mat24 boxminus_jacobian(const NavState& x, const NavState& x0);

/// J = d((x boxplus (dx + d)) boxminus (x boxplus dx))/d(d) at d = 0 (block diagonal): moves a
/// covariance from the tangent space at x to the one at x boxplus dx, P <- J P J^T (IKFoM, the
/// covariance reset). Rotation blocks Jr(dx_rot), gravity the S2 reset Jacobian, identity
/// elsewhere.
Mat24 reset_jacobian(const NavState& x, const Vec24& dx);

}  // namespace liod
