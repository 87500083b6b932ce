#pragma once
/// @file time_offset_estimator.hpp
/// Online estimate of the LiDAR-IMU time offset c = LiDAR clock minus IMU clock [s]
/// (mapping.time_offset_est_en) from the rotation the scan registration adds to the gyro
/// prediction between two updated scans.
///
/// Why not the IEKF's time-offset column (iekf.hpp): within one scan that column is a linear
/// combination of the pose columns (dr/dD = -omega . dr/dtheta - v . dr/dp, point_to_plane.hpp),
/// so the filter learns the offset only through its prior cross-covariances with position and
/// velocity; with FAST-LIO2's loose IMU noise and per-point LiDAR variance those make the offset
/// absorb translation errors: on a simulated VLP-16 walk it ran away to -0.2 ... -0.6 s from any
/// start within 15 ms of the truth. The gyro measures rotation directly, and the registered
/// rotation is what the scan constrains best, so the offset is estimated from them alone.
///
/// Model. The state before a propagation holds the registered orientation of scan a (LiDAR time
/// t_a) at IMU time t_a - D_a, and the gyro is integrated to t_b - D_b, D_a and D_b the offsets
/// the two propagations used. With the true offset c and e = D - c, the IMU samples of IMU time
/// tau belong to LiDAR time tau + c, so the propagation integrates the rate over
/// [t_a - e_a, t_b - e_b] instead of [t_a, t_b], and to first order in e
///   y = log(R_prior^T R_post) = e_b w_b - e_a dR^T w_a,
/// y the rotation the update added (body frame at the end), w_a, w_b the corrected rates at the
/// two ends (body frames) and dR the propagated rotation between them. So
///   z = D_b w_b - D_a dR^T w_a - y = c h,   h = w_b - dR^T w_a,
/// one 3-vector observation of c per scan, informative when the angular rate changes (h is the
/// rate change over the scan interval). The estimate is the robust least-squares c over the last
/// window_scans observations with a Gaussian prior (the configured offset, prior_std_s): a
/// Cauchy loss of scale meas_std_rad, solved by iteratively reweighted least squares from the
/// previous estimate at every scan, so that scans whose rotation innovation is not the timing's
/// (a poor registration at the start of the motion: 5-20 mrad where the steady state shows
/// ~0.5) lose their weight once the other scans have agreed on c. The
/// window (a fixed ring) bounds the memory and lets a slowly changing offset be followed.
/// Pure arithmetic: no clock, no I/O; no allocation after construction.

#include <Eigen/Core>
#include <cstddef>
#include <vector>

namespace liod {

struct TimeOffsetEstimatorConfig {
  double initial_s = 0.0;     ///< prior mean: the configured offset [s]
  double prior_std_s = 0.02;  ///< prior 1-sigma [s]
  /// Cauchy scale of one scan's rotation residual [rad]: a few times the steady-state residual
  /// (~0.5 mrad on simulated walks; 0.5 mrad converged slower, 4 mrad noisier).
  double meas_std_rad = 2e-3;
  std::size_t window_scans = 600;  ///< observations kept (60 s at 10 Hz)
  int iterations = 5;              ///< reweighting iterations per scan
  double max_abs_offset_s = 0.5;   ///< the estimate is kept within initial_s +- this [s]
};

class TimeOffsetEstimator {
 public:
  explicit TimeOffsetEstimator(const TimeOffsetEstimatorConfig& config = {});

  /// One scan pair (see the file comment): y the update's rotation innovation [rad], w_a, w_b
  /// the rates at the propagation's start and end [rad/s], dR the propagated rotation from start
  /// to end, D_a, D_b the offsets the start and end were placed with [s]. Non-finite input is
  /// ignored (false).
  bool add(const Eigen::Vector3d& y, const Eigen::Vector3d& w_a, const Eigen::Vector3d& w_b,
           const Eigen::Matrix3d& dR, double D_a, double D_b);

  /// The current estimate [s] and its 1-sigma [s] (nominal: meas_std_rad over the square root
  /// of the weighted information, prior included).
  [[nodiscard]] double offset_s() const { return offset_s_; }
  [[nodiscard]] double std_s() const { return std_s_; }
  /// Scans that contributed.
  [[nodiscard]] long observations() const { return observations_; }

  void reset();

 private:
  struct Observation {
    Eigen::Vector3d h = Eigen::Vector3d::Zero();
    Eigen::Vector3d z = Eigen::Vector3d::Zero();
  };
  void solve();

  TimeOffsetEstimatorConfig config_;
  std::vector<Observation> window_;  ///< ring, capacity window_scans
  std::size_t next_ = 0;             ///< ring slot of the next observation
  std::size_t size_ = 0;
  double offset_s_ = 0.0;
  double std_s_ = 0.0;
  long observations_ = 0;
};

}  // namespace liod
