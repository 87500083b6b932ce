#include "liod/core/iekf.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace liod {
namespace {
/// A position direction is left to the prior only when its information is also this small a
/// fraction of the best-constrained direction's: a small room at rest has little information
/// everywhere (and it is real), a corridor has plenty across and almost none along.
constexpr double kDegenerateRatio = 0.02;
}  // namespace
namespace {

using math::Mat3;
using math::Vec3;

/// Block-diagonal inverse of a boxminus Jacobian (identity outside the rotation and S2 blocks).
Mat24 inverse_block_diagonal(const Mat24& J) {
  Mat24 Jinv = Mat24::Identity();
  Jinv.block<3, 3>(ErrIdx::kRot, ErrIdx::kRot) =
      J.block<3, 3>(ErrIdx::kRot, ErrIdx::kRot).inverse();
  Jinv.block<2, 2>(ErrIdx::kGrav, ErrIdx::kGrav) =
      J.block<2, 2>(ErrIdx::kGrav, ErrIdx::kGrav).inverse();
  Jinv.block<3, 3>(ErrIdx::kRotExt, ErrIdx::kRotExt) =
      J.block<3, 3>(ErrIdx::kRotExt, ErrIdx::kRotExt).inverse();
  return Jinv;
}

/// The iteration also stops only when the time-offset step is below this [s].
constexpr double kConvergenceTimeOffset_s = 1e-6;

void smallest_eigen(const Mat3& M, double& value, Vec3& vector) {
  Eigen::SelfAdjointEigenSolver<Mat3> es(M);
  value = es.eigenvalues()(0);
  vector = es.eigenvectors().col(0).normalized();
}

}  // namespace

Iekf::Iekf(const UpdateConfig& update, const ExtrinsicConfig& extrinsic,
           double residual_range_factor, double research_displacement_m, Executor& executor)
    : config_(update),
      estimate_extrinsic_(extrinsic.extrinsic_est_en),
      estimate_time_offset_(extrinsic.time_offset_est_en),
      research_displacement_m_(std::max(0.0, research_displacement_m)),
      model_(update, residual_range_factor, executor) {}

double Iekf::mean_point_displacement_bound(const NavState& a, const NavState& b,
                                           const ScanMotion& motion, double mean_range_m) {
  const double t_il = std::max(a.t_imu_lidar.norm(), b.t_imu_lidar.norm());
  const double lever_m = mean_range_m + t_il;
  const double d_rot = math::boxminus(b.R_world_imu, a.R_world_imu).norm();
  const double d_rot_ext = math::boxminus(b.R_imu_lidar, a.R_imu_lidar).norm();
  const double d_offset_s = std::abs(b.time_offset_s - a.time_offset_s);
  return (b.p_world_imu - a.p_world_imu).norm() + d_rot * lever_m +
         (b.t_imu_lidar - a.t_imu_lidar).norm() + d_rot_ext * mean_range_m +
         d_offset_s * (motion.v_world.norm() + motion.omega_imu_radps.norm() * lever_m);
}

IekfResult Iekf::update(NavState& x, Mat24& P, const ScanMotion& motion,
                        std::span<const Eigen::Vector3f> points_lidar,
                        const NeighborSearch& search) {
  IekfResult result;
  // Which H columns (and error-state components) take part.
  bool column_active[HIdx::kDim];
  for (int a = 0; a < HIdx::kDim; ++a) {
    const bool ext = a >= HIdx::kRotExt && a < HIdx::kTimeOffset;
    const bool time = a == HIdx::kTimeOffset;
    column_active[a] = (!ext || estimate_extrinsic_) && (!time || estimate_time_offset_);
  }
  Mat24 P_prior = P;
  for (int a = 0; a < HIdx::kDim; ++a) {
    if (column_active[a]) continue;
    P_prior.row(kHColumnToErr[a]).setZero();
    P_prior.col(kHColumnToErr[a]).setZero();
  }

  const NavState x_prior = x;
  NavState x_j = x;
  const double inv_meas_cov = 1.0 / std::max(config_.lidar_meas_cov, 1e-12);
  const int max_iterations = std::max(1, config_.max_iteration);
  double mean_range_m = 0.0;
  for (const Eigen::Vector3f& p : points_lidar) mean_range_m += static_cast<double>(p.norm());
  if (!points_lidar.empty()) mean_range_m /= static_cast<double>(points_lidar.size());
  // Planes fitted at `a` are stale at `b` (never with research_displacement_m_ = 0: then every
  // iteration searches anew).
  auto stale = [&](const NavState& a, const NavState& b) {
    return research_displacement_m_ > 0.0 &&
           mean_point_displacement_bound(a, b, motion, mean_range_m) > research_displacement_m_;
  };
  NavState x_searched = x;
  Mat24 S;
  Vec24 g;
  for (int it = 0; it < max_iterations; ++it) {
    const bool search_now = it == 0 || research_displacement_m_ <= 0.0 || stale(x_searched, x_j);
    if (search_now) {
      x_searched = x_j;
      ++result.searches;
    }
    model_.evaluate(x_j, motion, points_lidar, search, search_now, normal_equations_);
    const NormalEquations& ne = normal_equations_;
    result.iterations = it + 1;
    result.valid_correspondences = ne.count;
    if (ne.count == 0) break;
    result.residual_rms_m = std::sqrt(ne.sum_sq_residual / ne.count);

    S.setZero();
    g.setZero();
    for (int a = 0; a < HIdx::kDim; ++a) {
      if (!column_active[a]) continue;
      g(kHColumnToErr[a]) = ne.Htr(a) * inv_meas_cov;
      for (int b = 0; b < HIdx::kDim; ++b) {
        if (column_active[b]) S(kHColumnToErr[a], kHColumnToErr[b]) = ne.HtH(a, b) * inv_meas_cov;
      }
    }

    // Degenerate directions (solution remapping, Zhang, Kaess, Singh, ICRA 2016): position
    // directions whose scan information is below degenerate_min_info are not trusted — in a
    // featureless corridor that information is mostly noise in the fitted plane normals — so the
    // update leaves them to the prior (the IMU): S and g are projected onto the complement.
    const Mat3 S_pos = S.block<3, 3>(ErrIdx::kPos, ErrIdx::kPos);  // before projection
    int remapped = 0;
    {
      const Eigen::SelfAdjointEigenSolver<Mat3> es(S_pos);
      Mat3 keep = Mat3::Identity();
      for (int k = 0; k < 3; ++k) {
        if (es.eigenvalues()(k) < config_.degenerate_min_info &&
            es.eigenvalues()(k) < kDegenerateRatio * es.eigenvalues()(2)) {
          const math::Vec3 u = es.eigenvectors().col(k);
          keep -= u * u.transpose();
          ++remapped;
        }
      }
      if (!keep.isIdentity(0.0)) {
        Mat24 Pi = Mat24::Identity();
        Pi.block<3, 3>(ErrIdx::kPos, ErrIdx::kPos) = keep;
        S = Pi.transpose() * S * Pi;
        g = Pi.transpose() * g;
      }
    }
    const Mat24 J_inv = inverse_block_diagonal(boxminus_jacobian(x_j, x_prior));
    const Mat24 P_j = J_inv * P_prior * J_inv.transpose();
    const Vec24 mu = -J_inv * boxminus(x_j, x_prior);
    const Mat24 I_plus_PS = Mat24::Identity() + P_j * S;
    const Eigen::PartialPivLU<Mat24> lu(I_plus_PS);
    const Mat24 P_post = lu.solve(P_j);  // (I - K H) P_j = (S + P_j^-1)^-1
    Vec24 dx = mu - P_post * (g + S * mu);
    for (int a = 0; a < HIdx::kDim; ++a) {
      if (!column_active[a]) dx(kHColumnToErr[a]) = 0.0;
    }
    const NavState x_next = boxplus(x_j, dx);
    // Estimated extrinsic and time-offset steps must be small too (the pose alone may be pinned
    // by its prior while the extrinsic still moves).
    const bool converged = dx.segment<3>(ErrIdx::kRot).norm() < config_.convergence_rot &&
                           dx.segment<3>(ErrIdx::kPos).norm() < config_.convergence_pos &&
                           dx.segment<3>(ErrIdx::kRotExt).norm() < config_.convergence_rot &&
                           dx.segment<3>(ErrIdx::kPosExt).norm() < config_.convergence_pos &&
                           std::abs(dx(ErrIdx::kTimeOffset)) < kConvergenceTimeOffset_s;
    // Converged on stale planes: iterate once more with a fresh search.
    const bool final_planes = !stale(x_searched, x_next);
    if ((converged && final_planes) || it + 1 == max_iterations) {
      const Mat24 L = reset_jacobian(x_j, dx);
      const Mat24 P_new = L * P_post * L.transpose();
      P = 0.5 * (P_new + P_new.transpose());
      x = x_next;
      result.converged = converged;
      result.remapped_pos_dims = remapped;
      smallest_eigen(S_pos, result.min_info_pos, result.min_info_pos_dir);
      smallest_eigen(S.block<3, 3>(ErrIdx::kRot, ErrIdx::kRot), result.min_info_rot,
                     result.min_info_rot_dir);
      break;
    }
    x_j = x_next;
  }
  return result;
}

}  // namespace liod
