#pragma once
/// @file imu_propagator.hpp
/// Forward propagation of the state and its error covariance through IMU samples (FAST-LIO2,
/// Xu et al., arXiv 2107.06829, Sec. IV-A; the on-manifold discrete model of IKFoM, He et al.,
/// arXiv 2102.03804, Sec. III).
///
/// Discrete model of one step of length dt [s] with measured rate w_m and specific force a_m
/// (IMU frame), noise w = (n_g, n_a, n_bg, n_ba):
///   omega = w_m - bg - n_g,   a = a_m - ba - n_a,   acc_w = R a + g        (kinematic acc, world)
///   R'  = R exp(omega dt)
///   p'  = p + v dt + 1/2 acc_w dt^2
///   v'  = v + acc_w dt
///   bg' = bg + n_bg dt,  ba' = ba + n_ba dt,  g, R_imu_lidar, t_imu_lidar, time offset constant.
/// (IKFoM's Euler step x boxplus f dt, with the 1/2 acc dt^2 position term added so that the
/// recorded trace, which deskew evaluates with constant acceleration per segment, reproduces the
/// propagated positions exactly.)
///
/// Error-state Jacobians (right perturbations, R = R^ exp(dtheta), g = g^ boxplus dg,
/// M_g = d(g^ boxplus u)/du = -[g^]x B(g^), Jr the right Jacobian of SO(3)):
///   F_th_th = exp(-omega dt),            F_th_bg = -Jr(omega dt) dt
///   F_p_th  = -1/2 R [a]x dt^2,  F_p_v = I dt,  F_p_ba = -1/2 R dt^2,  F_p_g = 1/2 M_g dt^2
///   F_v_th  = -R [a]x dt,                F_v_ba = -R dt,              F_v_g = M_g dt
///   identity on the diagonal elsewhere;
///   G_th_ng = -Jr(omega dt) dt,  G_p_na = -1/2 R dt^2,  G_v_na = -R dt,
///   G_bg_nbg = I dt,  G_ba_nba = I dt.
/// Covariance: P' = F P F^T + G Q G^T, Q = diag(gyr_cov, acc_cov, b_gyr_cov, b_acc_cov) per axis:
/// the per-sample variances of ImuNoiseConfig, so G Q G^T carries the dt^2 of FAST-LIO2's
/// Q dt^2. A step whose bracketing samples are flagged saturated uses Q * saturated_noise_scale.
///
/// Integration rule: between consecutive samples the measurements are taken as the linear
/// interpolant of the two samples evaluated at the midpoint of the step (the mean of the two for
/// a full interval, as FAST-LIO2 does). Steps break at every sample stamp and at the start and
/// target times, so the last interval is cut at the target. Before the first sample and after the
/// last one the nearest sample is held.

#include <Eigen/Core>
#include <expected>
#include <span>
#include <string>
#include <vector>

#include "liod/core/odometry_config.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/nav_state.hpp"
#include "liod/types/stamp.hpp"

namespace liod {

/// Offsets of the process-noise blocks.
struct NoiseIdx {
  static constexpr int kGyr = 0;   ///< gyro white noise n_g [rad/s]
  static constexpr int kAcc = 3;   ///< accelerometer white noise n_a [m/s^2]
  static constexpr int kBgRw = 6;  ///< gyro bias random walk n_bg [rad/s^2]
  static constexpr int kBaRw = 9;  ///< accelerometer bias random walk n_ba [m/s^3]
  static constexpr int kDim = 12;
};

using Vec12 = Eigen::Matrix<double, NoiseIdx::kDim, 1>;
using Mat24x12 = Eigen::Matrix<double, ErrIdx::kDim, NoiseIdx::kDim>;

/// One step of the discrete model above (stamp not changed), with process noise `noise`.
NavState propagate_step(const NavState& x, const math::Vec3& gyro_radps,
                        const math::Vec3& accel_mps2, double dt_s,
                        const Vec12& noise = Vec12::Zero());

/// F = d(step(x boxplus d) boxminus step(x))/dd and G = d(step(x, w) boxminus step(x, 0))/dw at
/// zero, the analytic expressions listed at the top of this file.
void propagate_step_jacobians(const NavState& x, const math::Vec3& gyro_radps,
                              const math::Vec3& accel_mps2, double dt_s, Mat24& F, Mat24x12& G);

/// P <- F P F^T + G diag(q) G^T for the F of propagate_step_jacobians, using its structure: F
/// differs from the identity only in its first 9 rows (rotation, position, velocity), and there
/// only in the first 17 columns (those and the biases and gravity), so F P F^T costs two
/// 9x17x24 products instead of two dense 24x24x24 ones. The result is symmetrised.
void propagate_covariance(const Mat24& F, const Mat24x12& G, const Vec12& q_diag, Mat24& P);

/// The IMU motion over one propagation, for deskewing: point i holds the state at stamp_ns and
/// the corrected rate/acceleration that are constant until point i + 1 (the last point repeats
/// the last segment's values, for extrapolation).
struct ImuTracePoint {
  StampNs stamp_ns = 0;  ///< IMU clock [ns]
  math::Mat3 R_world_imu = math::Mat3::Identity();
  math::Vec3 p_world_imu = math::Vec3::Zero();      ///< [m]
  math::Vec3 v_world = math::Vec3::Zero();          ///< [m/s]
  math::Vec3 acc_world_mps2 = math::Vec3::Zero();   ///< R (a_m - ba) + g, kinematic, world
  math::Vec3 omega_imu_radps = math::Vec3::Zero();  ///< w_m - bg, IMU frame
};

/// Propagates a NavState and its covariance through IMU samples.
/// Not thread-safe (holds the trace buffer); one instance per estimator. After warm-up (the trace
/// buffer has grown to the longest propagation) propagate() does not allocate.
class ImuPropagator {
 public:
  explicit ImuPropagator(const ImuNoiseConfig& config);

  /// Propagates x (and P, the error-state covariance at x) from x.stamp_ns to target_ns (both IMU
  /// clock). `samples` sorted by stamp, covering the interval: the last sample at or before
  /// x.stamp_ns, all samples inside, and preferably the first one at or after target_ns (missing
  /// ends are held). Records trace(). Errors (state untouched): target before the state, no
  /// samples, unsorted or non-finite samples.
  std::expected<void, std::string> propagate(NavState& x, Mat24& P,
                                             std::span<const ImuSample> samples, StampNs target_ns);

  /// LiDAR-only prediction (no IMU): constant velocity v_world and constant angular rate
  /// omega_imu_radps (IMU frame) from x.stamp_ns to target_ns,
  ///   R' = R exp(omega dt),  p' = p + v dt,  v, biases, gravity, extrinsic unchanged,
  ///   F = identity except F_th_th = exp(-omega dt), F_p_v = I dt;
  ///   P' = F P F^T + Q, Q the white-acceleration noise of LidarOnlyConfig (rotation
  ///   angular_accel_std^2 dt^3 / 3, position accel_std^2 dt^3 / 3, velocity accel_std^2 dt,
  ///   position-velocity accel_std^2 dt^2 / 2).
  /// Records a two-point trace of that motion (zero acceleration), which deskews the sweep by
  /// the same constant-velocity motion. Error (state untouched): target before the state.
  std::expected<void, std::string> propagate_constant_velocity(NavState& x, Mat24& P,
                                                               const math::Vec3& omega_imu_radps,
                                                               StampNs target_ns,
                                                               const LidarOnlyConfig& noise);

  /// The mean only (no covariance, no trace): the high-rate output between scans. Same rules and
  /// errors as propagate(). Pure, thread-safe.
  static std::expected<void, std::string> propagate_mean(NavState& x,
                                                         std::span<const ImuSample> samples,
                                                         StampNs target_ns);

  /// The trace of the last successful propagate(): points at x.stamp_ns, every sample stamp in
  /// between and target_ns.
  std::span<const ImuTracePoint> trace() const { return trace_; }

  const ImuNoiseConfig& config() const { return config_; }

 private:
  ImuNoiseConfig config_;
  std::vector<ImuTracePoint> trace_;
};

}  // namespace liod
