#pragma once
/// @file point_to_plane.hpp
/// The LiDAR measurement model of the filter: point-to-plane residuals against planes fitted to
/// map neighbours, with their Jacobians (FAST-LIO2, Xu et al., arXiv 2107.06829, Sec. IV-C,
/// Eq. 12-14), and their accumulation into the normal equations H^T H, H^T r of the
/// state-dimension update.
///
/// Model. A body point p (LiDAR frame at the scan end, already deskewed) maps to the world as
///   p_w = R_e (R_il p + t_il) + p_e,   R_e = R exp(-omega D),   p_e = p_world_imu - v D,
///   D = time_offset_s - time_offset_ref_s,
/// with R, p_world_imu the IMU pose at the state's stamp. The scan end on the IMU clock is
/// t_end_lidar - time_offset, so an offset change D moves the scan end by -D: the pose there is
/// the state's pose extrapolated with the angular rate omega (IMU frame) and velocity v (world)
/// at the scan end, both frozen at their propagated values (first order in D; the change of the
/// deskew with D is neglected, it is second order for the sub-millisecond corrections the
/// estimate makes per scan). Residual r = n^T p_w + d for the plane (n, d), |n| = 1.
///
/// Jacobian rows (right perturbations; q = R_il p + t_il, Eq = exp(-omega D) q):
///   dr/dtheta   = Eq x (R^T n)                      dr/dp   = n
///   dr/dtheta_e = p x ((R_e R_il)^T n)              dr/dt_e = R_e^T n
///   dr/dD       = n^T (R Jexp(-omega D, q) (-omega) - v),  Jexp(phi, q) = d(exp(phi) q)/dphi.
///
/// Plane fit: the total-least-squares plane of the k neighbours (normal = eigenvector of the
/// smallest eigenvalue of their covariance, through their centroid). Unlike FAST-LIO2's
/// algebraic fit A n = -1 it is translation invariant and well defined for planes through the
/// world origin. A fit is valid when k neighbours were found, each within max_neighbor_distance
/// of the query and within plane_thickness of the plane, and they are not collinear.
/// Robustness (FAST-LIO2's test 1 - 0.9 |r| / sqrt(|p|) > 0.9): a correspondence is used only when
/// |r| <= residual_range_factor * sqrt(|p| / 1 m) [m], |p| the point's range.
/// Robust weighting (UpdateConfig::robust_scale = c > 0): each used correspondence enters the
/// normal equations with the Cauchy weight w = 1 / (1 + r^2 / c^2) of its residual at the
/// evaluation's state, HtH = sum w h h^T, Htr = sum w h r. The iterated update then is
/// iteratively reweighted least squares: its fixed point is a stationary point of
///   1/2 |x boxminus x^|^2_(P^-1) + (1 / lidar_meas_cov) sum rho(r_i),
///   rho(r) = c^2 / 2 ln(1 + r^2 / c^2)   (rho'(r) = w r; rho(r) -> r^2 / 2 for |r| << c),
/// so a point 3 c off its plane pulls a tenth as hard as an unweighted one, and points far off
/// it (a car that moved) hardly at all.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "liod/core/odometry_config.hpp"
#include "liod/types/executor.hpp"
#include "liod/types/nav_state.hpp"

namespace liod {

/// Neighbour search in the map (world frame): the k nearest map points of `query` into `out`
/// (nearest first) and their squared distances [m^2] into `sq_dist`; fewer than k when the map
/// has fewer. With num_threads > 1 on a threaded executor it is called concurrently from several
/// threads and must be safe for that.
using NeighborSearch =
    std::function<void(const Eigen::Vector3f& query, int k, std::vector<Eigen::Vector3f>& out,
                       std::vector<float>& sq_dist)>;

/// Plane n^T x + d = 0 in world, |n| = 1, d in metres.
struct Plane {
  math::Vec3 normal = math::Vec3::UnitZ();
  double d = 0.0;
};

/// Motion at the scan end used by the time-offset column of the model (see the file comment).
struct ScanMotion {
  math::Vec3 omega_imu_radps = math::Vec3::Zero();  ///< corrected angular rate, IMU frame
  math::Vec3 v_world = math::Vec3::Zero();          ///< IMU velocity, world [m/s]
  double time_offset_ref_s = 0.0;  ///< the time offset the scan was propagated and deskewed with
};

/// Columns of a measurement Jacobian row (the only nonzero columns of H).
struct HIdx {
  static constexpr int kRot = 0;
  static constexpr int kPos = 3;
  static constexpr int kRotExt = 6;
  static constexpr int kPosExt = 9;
  static constexpr int kTimeOffset = 12;
  static constexpr int kDim = 13;
};
using Vec13 = Eigen::Matrix<double, HIdx::kDim, 1>;
using Mat13 = Eigen::Matrix<double, HIdx::kDim, HIdx::kDim>;

/// The error-state index (ErrIdx) of each HIdx column.
inline constexpr int kHColumnToErr[HIdx::kDim] = {
    ErrIdx::kRot,        ErrIdx::kRot + 1, ErrIdx::kRot + 2,    ErrIdx::kPos,
    ErrIdx::kPos + 1,    ErrIdx::kPos + 2, ErrIdx::kRotExt,     ErrIdx::kRotExt + 1,
    ErrIdx::kRotExt + 2, ErrIdx::kPosExt,  ErrIdx::kPosExt + 1, ErrIdx::kPosExt + 2,
    ErrIdx::kTimeOffset};

/// Smallest and middle eigenvalue of the symmetric 3x3 matrix m and a unit eigenvector of the
/// smallest, without a full eigen decomposition: Newton's method on the characteristic cubic for
/// the smallest root, the vector from cross products of the rows of m - root I, then the smallest
/// eigenvalue as the vector's Rayleigh quotient and the middle one from the invariants (Eigen's
/// solver only for a triple root). The vector is accurate when the smallest eigenvalue is
/// separated from the middle one (a plane); for a double smallest root it is some vector of that
/// eigenspace.
void smallest_eigenpair(const math::Mat3& m, double& smallest, double& middle, math::Vec3& vector);

/// Total-least-squares plane of `points` (see the file comment); false when fewer than 3 points,
/// collinear points or a point farther than plane_thickness_m from the plane.
bool fit_plane(std::span<const Eigen::Vector3f> points, double plane_thickness_m, Plane& out);

/// World point of body point p_lidar under x and motion (the model above).
math::Vec3 point_to_world(const NavState& x, const ScanMotion& motion, const math::Vec3& p_lidar);

/// Residual r = n^T p_w + d [m], and when h != nullptr its Jacobian row (HIdx columns).
double point_to_plane_residual(const NavState& x, const ScanMotion& motion, const Plane& plane,
                               const math::Vec3& p_lidar, Vec13* h = nullptr);

/// The Cauchy weight 1 / (1 + r^2 / scale^2) of residual r [m]; 1 when scale <= 0 (unweighted).
inline double robust_weight(double r, double scale) {
  if (!(scale > 0.0)) return 1.0;
  const double u = r / scale;
  return 1.0 / (1.0 + u * u);
}

/// Sums over the valid correspondences of one evaluation.
struct NormalEquations {
  Mat13 HtH = Mat13::Zero();     ///< sum w h h^T [1/m^2 ...] (not divided by the meas. variance)
  Vec13 Htr = Vec13::Zero();     ///< sum w h r
  int count = 0;                 ///< valid correspondences
  double sum_sq_residual = 0.0;  ///< sum r^2 [m^2] (unweighted)

  void clear() { *this = NormalEquations{}; }
  void add(const NormalEquations& o) {
    HtH += o.HtH;
    Htr += o.Htr;
    count += o.count;
    sum_sq_residual += o.sum_sq_residual;
  }
};

/// Evaluates all points of a scan. Holds per-point planes and per-chunk buffers; not
/// thread-safe itself (one instance per estimator). It owns no thread: with num_threads > 1 the
/// points are split into num_threads contiguous chunks, run by the executor's parallel_for
/// (concurrently on a threaded one), whose sums are added in chunk order, so results are
/// deterministic for a given num_threads, on any executor. Allocation-free after warm-up.
class PointToPlaneModel {
 public:
  /// FAST-LIO2's robustness factor: |r| <= sqrt(range) / 9.
  static constexpr double kDefaultResidualRangeFactor = 1.0 / 9.0;

  /// `executor` runs the chunks; it must outlive the model.
  explicit PointToPlaneModel(const UpdateConfig& config,
                             double residual_range_factor = kDefaultResidualRangeFactor,
                             Executor& executor = inline_executor());
  ~PointToPlaneModel();
  PointToPlaneModel(const PointToPlaneModel&) = delete;
  PointToPlaneModel& operator=(const PointToPlaneModel&) = delete;

  /// Residuals and Jacobians of points_lidar under x. search_neighbors: look up neighbours and
  /// fit planes at the current world points (else reuse the planes of the last search, which
  /// must have been made for the same points). Results are summed into `out` (cleared first).
  void evaluate(const NavState& x, const ScanMotion& motion,
                std::span<const Eigen::Vector3f> points_lidar, const NeighborSearch& search,
                bool search_neighbors, NormalEquations& out);

  /// Per-point planes and validity of the last search (valid: a plane was fitted; the residual
  /// test may still have rejected the point in the last evaluation).
  std::span<const Plane> planes() const { return planes_; }
  std::span<const std::uint8_t> plane_valid() const { return plane_valid_; }
  /// Per point, its residual [m] in the last evaluation; NaN where no plane was fitted or the
  /// residual is not finite (a residual beyond the range gate is kept: the point was not used).
  std::span<const double> residuals() const { return residuals_; }

  /// Neighbour slots per point (UpdateConfig::knn, at least 3).
  int knn() const { return config_.knn; }
  /// Per point of the last search, the world point [m] (float) the neighbours were searched from.
  std::span<const Eigen::Vector3f> search_points_world() const { return search_points_; }
  /// Per point of the last search, knn() slots holding the neighbours found, nearest first
  /// (world [m]); neighbor_counts()[i] of point i's slots are filled.
  std::span<const Eigen::Vector3f> neighbors() const { return neighbors_; }
  std::span<const std::uint8_t> neighbor_counts() const { return neighbor_counts_; }

 private:
  /// Jacobian rows gathered before they are added to the normal equations as one block product
  /// (a rank-1 update per point costs several times more).
  static constexpr int kRowBlock = 64;

  struct ChunkBuffers {
    std::vector<Eigen::Vector3f> neighbors;
    std::vector<float> sq_dist;
    NormalEquations sums;
    /// sqrt(w) h of the pending points, one a column
    Eigen::Matrix<double, HIdx::kDim, kRowBlock> rows;
    Eigen::Matrix<double, kRowBlock, 1> residuals;  ///< sqrt(w) r of the pending points
    int pending = 0;                                ///< filled columns of rows
    /// Adds the pending rows to sums (upper triangle of HtH) and empties the block.
    void flush();
  };
  void process_chunk(std::size_t chunk);

  UpdateConfig config_;
  Executor* executor_;
  double residual_range_factor_;
  std::vector<Plane> planes_;
  std::vector<std::uint8_t> plane_valid_;
  std::vector<double> residuals_;
  std::vector<Eigen::Vector3f> search_points_;
  std::vector<Eigen::Vector3f> neighbors_;
  std::vector<std::uint8_t> neighbor_counts_;
  std::vector<ChunkBuffers> chunks_;

  // Inputs of the evaluation in progress (valid only inside evaluate()).
  const NavState* x_ = nullptr;
  const ScanMotion* motion_ = nullptr;
  std::span<const Eigen::Vector3f> points_;
  const NeighborSearch* search_ = nullptr;
  bool search_neighbors_ = false;
};

}  // namespace liod
