#pragma once
/// @file iekf.hpp
/// The iterated error-state Kalman filter update with point-to-plane measurements (FAST-LIO2,
/// Xu et al., arXiv 2107.06829, Sec. IV-C, Eq. 15-20; the on-manifold iterated update of IKFoM,
/// He et al., arXiv 2102.03804, Sec. IV-C).
///
/// Iteration j, at the iterate x_j (x_0 = the propagated prior x^, covariance P^):
///   J       = d((x_j boxplus d) boxminus x^)/dd        (nav_state.hpp: boxminus_jacobian)
///   P_j     = J^-1 P^ J^-T,     mu = -J^-1 (x_j boxminus x^)
///   S       = H^T R^-1 H,       g = H^T R^-1 r(x_j)    (R = lidar_meas_cov I)
///   dx      = mu - K (r + H mu),  K = (S + P_j^-1)^-1 H^T R^-1  (the "state-dimension" gain,
///             FAST-LIO2 Eq. 20), evaluated as
///   dx      = mu - (I + P_j S)^-1 P_j (g + S mu),
///   x_j+1   = x_j boxplus dx.
/// (S + P^-1)^-1 = (I + P S)^-1 P needs no inverse of P, so a singular prior (e.g. a zero
/// initial position variance) is fine, and the cost is O(points) for S, g plus 24x24 algebra.
/// S is accumulated as the dense 13x13 block of the only nonzero H columns (rotation, position,
/// extrinsic rotation and translation, time offset).
/// Correspondences: neighbours are searched and planes fitted at the first iteration, and again
/// at an iteration only when the iterate has moved the scan's world points by more than
/// research_displacement_m (an upper bound on their mean displacement, see
/// mean_point_displacement_bound) since the last search; otherwise the planes of the last search
/// are reused (the point-to-plane residual is re-linearised at the new iterate). A step that
/// meets the convergence test while the planes are stale by more than that bound does not end the
/// iteration: the next one re-searches (FAST-LIO2 re-searches after convergence too, Sec. IV-C).
/// research_displacement_m = 0 searches at every iteration.
/// Iteration stops when |dx_rot| < convergence_rot and |dx_pos| < convergence_pos (and, when
/// estimated, the extrinsic rotation/translation steps below the same thresholds and the time
/// offset step below 1 us) or after max_iteration iterations; then
///   P = L (I - K H) P_j L^T = L (I + P_j S)^-1 P_j L^T,  L = reset_jacobian(x_j, dx),
/// the covariance moved to the tangent space of the final estimate (IKFoM's reset).
/// Degenerate directions (solution remapping, Zhang, Kaess and Singh, ICRA 2016): a position
/// direction whose information in S is below update.degenerate_min_info and below 2 % of the
/// best-constrained direction's is projected out of S and g, so the update leaves it to the prior
/// (the IMU). IekfResult still reports the information before the projection. With robust
/// weighting (point_to_plane.hpp) S and g are the weighted sums, so the information is the
/// weighted one too.
/// The extrinsic and time-offset columns are used only when their estimation is enabled;
/// otherwise those components are treated as known: their rows and columns of P are zeroed and
/// they are never changed.

#include <Eigen/Core>
#include <span>

#include "liod/core/odometry_config.hpp"
#include "liod/core/point_to_plane.hpp"
#include "liod/types/nav_state.hpp"

namespace liod {

/// Outcome of one update.
struct IekfResult {
  int iterations = 0;             ///< iterations run (measurement evaluations)
  int searches = 0;               ///< of them, those that searched neighbours and fitted planes
  bool converged = false;         ///< the last step was below the convergence thresholds
  int valid_correspondences = 0;  ///< of the last evaluation
  double residual_rms_m = 0.0;    ///< RMS point-to-plane residual of the last evaluation [m]
  /// Smallest eigenvalue [1/m^2] of the 3x3 position block of H^T R^-1 H and its unit
  /// eigenvector (world frame): a direction the scan does not constrain when tiny (degeneracy).
  double min_info_pos = 0.0;
  math::Vec3 min_info_pos_dir = math::Vec3::UnitX();
  /// The same for the rotation block [1/rad^2]; the eigenvector is an axis in the IMU frame.
  double min_info_rot = 0.0;
  math::Vec3 min_info_rot_dir = math::Vec3::UnitX();
  /// Position directions the last iteration left to the prior (solution remapping, 0-3); when
  /// 1, it is min_info_pos_dir.
  int remapped_pos_dims = 0;
};

/// The update step. Not thread-safe (holds the measurement model's buffers); owns no thread (the
/// model's chunks run on the executor it is given).
class Iekf {
 public:
  /// Default re-search threshold [m] on the bound of the mean world-point displacement since the
  /// last neighbour search: a tenth of FAST-LIO2's default map resolution (0.5 m), so reused
  /// planes (fitted over ~0.5-1 m patches) stay the ones a new search would find.
  static constexpr double kDefaultResearchDisplacement_m = 0.05;

  /// `executor` runs the measurement model's update.num_threads chunks (PointToPlaneModel); it
  /// must outlive the filter.
  Iekf(const UpdateConfig& update, const ExtrinsicConfig& extrinsic,
       double residual_range_factor = PointToPlaneModel::kDefaultResidualRangeFactor,
       double research_displacement_m = kDefaultResearchDisplacement_m,
       Executor& executor = inline_executor());

  /// Upper bound [m] on the mean over points_lidar of |p_w(a) - p_w(b)|, the world point under
  /// states a and b (point_to_world with `motion`; first order in the time-offset change):
  ///   |dp| + |dtheta| (rbar + |t_il|) + |dt_il| + |dtheta_il| rbar
  ///        + |dD| (|v| + |omega| (rbar + |t_il|)),
  /// rbar the mean range |p| [m] of the points, dtheta = log(R_a^T R_b) [rad], dD the time-offset
  /// change [s], t_il the larger of the two extrinsic translations.
  static double mean_point_displacement_bound(const NavState& a, const NavState& b,
                                              const ScanMotion& motion, double mean_range_m);

  /// Updates x and P (the propagated state at the scan end and its covariance) with the scan's
  /// points (LiDAR frame at the scan end, deskewed). When no valid correspondence is found x and
  /// P are left unchanged and converged is false.
  IekfResult update(NavState& x, Mat24& P, const ScanMotion& motion,
                    std::span<const Eigen::Vector3f> points_lidar, const NeighborSearch& search);

  /// The measurement model (its planes of the last evaluation, for diagnostics).
  const PointToPlaneModel& model() const { return model_; }

 private:
  UpdateConfig config_;
  bool estimate_extrinsic_;
  bool estimate_time_offset_;
  double research_displacement_m_;
  PointToPlaneModel model_;
  NormalEquations normal_equations_;
};

}  // namespace liod
