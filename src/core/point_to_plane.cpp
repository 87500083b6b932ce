#include "liod/core/point_to_plane.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "liod/core/buffer.hpp"

namespace liod {

using math::Mat3;
using math::Vec3;

namespace {
/// Below this second-smallest covariance eigenvalue [m^2] the neighbours count as collinear.
constexpr double kMinPlanarSpread_m2 = 1e-10;
/// Newton steps of smallest_eigenpair's eigenvalue estimate: at most this many, and none once a
/// step is below kNewtonTolerance times the matrix's largest coefficient.
constexpr int kMaxNewtonSteps = 30;
constexpr double kNewtonTolerance = 1e-9;
/// smallest_eigenpair: the rows of m - smallest I count as parallel when their largest cross
/// product is below this times the longest row's squared length.
constexpr double kParallelRows = 1e-12;
/// Largest neighbour count per plane fit (neighbor_counts() are bytes).
constexpr int kMaxKnn = 255;

/// The per-evaluation constants of the model (file comment of point_to_plane.hpp), so that a
/// point costs no exponential map: with phi = -omega D, E = exp(phi), R_e = R E,
/// p_e = p_world_imu - v D, and w = Jr(phi) omega, since
/// Jexp(phi, q) (-omega) = -E [q]x Jr(phi) (-omega) = E (q x w).
struct ModelFrame {
  ModelFrame(const NavState& x, const ScanMotion& motion)
      : R(x.R_world_imu), R_il(x.R_imu_lidar), t_il(x.t_imu_lidar), v(motion.v_world) {
    const double dt_s = x.time_offset_s - motion.time_offset_ref_s;
    const Vec3 phi = -motion.omega_imu_radps * dt_s;
    E = math::exp_so3(phi);
    R_e = R * E;
    p_e = x.p_world_imu - motion.v_world * dt_s;
    w = math::right_jacobian(phi) * motion.omega_imu_radps;
  }

  Vec3 world(const Vec3& p_lidar) const { return R_e * (R_il * p_lidar + t_il) + p_e; }

  double residual(const Plane& plane, const Vec3& p_lidar, Vec13* h) const {
    const Vec3 q = R_il * p_lidar + t_il;
    const Vec3& n = plane.normal;
    const double r = n.dot(R_e * q + p_e) + plane.d;
    if (h != nullptr) {
      const Vec3 n_imu_end = R_e.transpose() * n;  // normal in the IMU frame at the scan end
      h->segment<3>(HIdx::kRot) = (E * q).cross(R.transpose() * n);
      h->segment<3>(HIdx::kPos) = n;
      h->segment<3>(HIdx::kRotExt) = p_lidar.cross(R_il.transpose() * n_imu_end);
      h->segment<3>(HIdx::kPosExt) = n_imu_end;
      (*h)(HIdx::kTimeOffset) = n_imu_end.dot(q.cross(w)) - n.dot(v);
    }
    return r;
  }

  Mat3 R;
  Mat3 R_il;
  Vec3 t_il;
  Vec3 v;
  Mat3 E;
  Mat3 R_e;
  Vec3 p_e;
  Vec3 w;
};
}  // namespace

void smallest_eigenpair(const Mat3& m, double& smallest, double& middle, Vec3& vector) {
  // An estimate of the smallest eigenvalue first: Newton's method on the characteristic
  // polynomial det(m - l I) = c0 - c1 l + c2 l^2 - l^3 from below its smallest root, where it
  // is positive, decreasing and convex, so the iterates rise monotonically to the root (for a
  // plane's covariance the first step c0 / c1 is already close).
  const double c2 = m.trace();
  const double c1 = m(0, 0) * m(1, 1) - m(0, 1) * m(0, 1) + m(0, 0) * m(2, 2) - m(0, 2) * m(0, 2) +
                    m(1, 1) * m(2, 2) - m(1, 2) * m(1, 2);
  const double c0 = m.determinant();
  const double scale = m.cwiseAbs().maxCoeff();
  // Start below every eigenvalue: at 0 when c0, c1, c2 >= 0 (then the polynomial is negative
  // for every l < 0, so no eigenvalue is: a covariance), else at the Gershgorin bound.
  // A coefficient below zero by rounding only (a line's or a plane's c0, c1 are sums of products
  // that cancel to zero, rounded differently with fused multiply-adds) still counts as >= 0.
  const double round_off = 64.0 * std::numeric_limits<double>::epsilon();
  const bool covariance =
      c0 >= -round_off * scale * scale * scale && c1 >= -round_off * scale * scale && c2 >= 0.0;
  double l = 0.0;
  if (!covariance) {
    for (int r = 0; r < 3; ++r) {
      l = std::min(l, m(r, r) - (m.row(r).cwiseAbs().sum() - std::abs(m(r, r))));
    }
  }
  for (int it = 0; it < kMaxNewtonSteps && std::isfinite(l); ++it) {
    const double f = c0 - l * (c1 - l * (c2 - l));
    const double df = -c1 + l * (2.0 * c2 - 3.0 * l);
    if (!(df < 0.0) || !(f > 0.0)) break;
    const double step = -f / df;
    l += step;
    if (step <= kNewtonTolerance * scale) break;
  }
  // The eigenvector of the smallest eigenvalue is orthogonal to the rows of m - smallest I: take
  // the best conditioned (longest) cross product of two of them.
  const Mat3 s = m - l * Mat3::Identity();
  const Vec3 c01 = s.row(0).transpose().cross(s.row(1).transpose());
  const Vec3 c02 = s.row(0).transpose().cross(s.row(2).transpose());
  const Vec3 c12 = s.row(1).transpose().cross(s.row(2).transpose());
  const double n01 = c01.squaredNorm();
  const double n02 = c02.squaredNorm();
  const double n12 = c12.squaredNorm();
  // Rows parallel to rounding (a double smallest eigenvalue: a line's covariance): the cross
  // products are rounding noise, not orthogonal to the rows (with fused multiply-adds, as on
  // aarch64, they are not even exactly zero); any unit vector orthogonal to the longest row is
  // then an eigenvector. Such a patch is below kMinPlanarSpread_m2 and no plane.
  Eigen::Index longest = 0;
  const double row_max = s.rowwise().squaredNorm().maxCoeff(&longest);
  const double n_max = std::max({n01, n02, n12});
  if (n_max > 0.0 && std::sqrt(n_max) <= kParallelRows * row_max) {
    vector = s.row(longest).transpose().unitOrthogonal();
  } else if (n01 >= n02 && n01 >= n12 && n01 > 0.0) {
    vector = c01 * (1.0 / std::sqrt(n01));
  } else if (n02 >= n12 && n02 > 0.0) {
    vector = c02 * (1.0 / std::sqrt(n02));
  } else if (n12 > 0.0) {
    vector = c12 * (1.0 / std::sqrt(n12));
  } else {
    // A triple smallest eigenvalue after rounding: fall back to the general solver.
    Eigen::SelfAdjointEigenSolver<Mat3> es;
    es.computeDirect(m);
    smallest = es.eigenvalues()(0);
    middle = es.eigenvalues()(1);
    vector = es.eigenvectors().col(0).normalized();
    return;
  }
  // The Newton estimate may carry a large relative error near a double root (a line's two zero
  // eigenvalues): take the smallest as the Rayleigh quotient of the vector (error quadratic in
  // the vector's), and the other two as the roots of l^2 - (c2 - smallest) l + (c1 - smallest
  // (c2 - smallest)), their sum and product, in the stable form (the middle one as product over
  // larger): the middle is accurate to rounding of the largest, or to about sqrt(epsilon) of it
  // when the two are nearly equal (a disc-like patch, far above the collinearity threshold).
  smallest = vector.dot(m * vector);
  const double rest = c2 - smallest;
  const double product = c1 - smallest * rest;
  const double larger = 0.5 * (rest + std::sqrt(std::max(rest * rest - 4.0 * product, 0.0)));
  middle = larger != 0.0 ? product / larger : 0.0;
  if (middle < smallest) std::swap(middle, smallest);
}

bool fit_plane(std::span<const Eigen::Vector3f> points, double plane_thickness_m, Plane& out) {
  if (points.size() < 3) return false;
  Vec3 centroid = Vec3::Zero();
  for (const Eigen::Vector3f& p : points) centroid += p.cast<double>();
  centroid /= static_cast<double>(points.size());
  Mat3 cov = Mat3::Zero();
  for (const Eigen::Vector3f& p : points) {
    const Vec3 e = p.cast<double>() - centroid;
    cov.noalias() += e * e.transpose();
  }
  double smallest = 0.0;
  double middle = 0.0;
  Vec3 normal;
  smallest_eigenpair(cov, smallest, middle, normal);
  if (middle < kMinPlanarSpread_m2) return false;
  const double d = -normal.dot(centroid);
  for (const Eigen::Vector3f& p : points) {
    if (std::abs(normal.dot(p.cast<double>()) + d) > plane_thickness_m) return false;
  }
  out.normal = normal;
  out.d = d;
  return true;
}

Vec3 point_to_world(const NavState& x, const ScanMotion& motion, const Vec3& p_lidar) {
  return ModelFrame(x, motion).world(p_lidar);
}

double point_to_plane_residual(const NavState& x, const ScanMotion& motion, const Plane& plane,
                               const Vec3& p_lidar, Vec13* h) {
  return ModelFrame(x, motion).residual(plane, p_lidar, h);
}

PointToPlaneModel::PointToPlaneModel(const UpdateConfig& config, double residual_range_factor,
                                     Executor& executor)
    : config_(config), executor_(&executor), residual_range_factor_(residual_range_factor) {
  const int n_threads = std::max(1, config_.num_threads);
  config_.num_threads = n_threads;
  config_.knn = std::clamp(config_.knn, 3, kMaxKnn);
  chunks_.resize(static_cast<std::size_t>(n_threads));
  for (ChunkBuffers& c : chunks_) {
    c.neighbors.reserve(static_cast<std::size_t>(config_.knn));
    c.sq_dist.reserve(static_cast<std::size_t>(config_.knn));
  }
}

PointToPlaneModel::~PointToPlaneModel() = default;

void PointToPlaneModel::evaluate(const NavState& x, const ScanMotion& motion,
                                 std::span<const Eigen::Vector3f> points_lidar,
                                 const NeighborSearch& search, bool search_neighbors,
                                 NormalEquations& out) {
  out.clear();
  if (search_neighbors || planes_.size() != points_lidar.size()) {
    const std::size_t n = points_lidar.size();
    reserve_scratch(planes_, n);
    reserve_scratch(plane_valid_, n);
    reserve_scratch(residuals_, n);
    reserve_scratch(search_points_, n);
    reserve_scratch(neighbors_, n * static_cast<std::size_t>(config_.knn));
    reserve_scratch(neighbor_counts_, n);
    planes_.resize(points_lidar.size());
    plane_valid_.assign(points_lidar.size(), 0);
    residuals_.resize(points_lidar.size());
    search_points_.resize(points_lidar.size());
    neighbors_.resize(points_lidar.size() * static_cast<std::size_t>(config_.knn));
    neighbor_counts_.assign(points_lidar.size(), 0);
    search_neighbors = true;
  }
  x_ = &x;
  motion_ = &motion;
  points_ = points_lidar;
  search_ = &search;
  search_neighbors_ = search_neighbors;
  const std::size_t n_chunks = chunks_.size();
  if (n_chunks == 1 || points_lidar.size() < n_chunks) {
    // Too few points to split: chunk 0 covers everything when there is a single chunk; else
    // run every chunk here (empty chunks cost nothing).
    for (std::size_t c = 0; c < n_chunks; ++c) process_chunk(c);
  } else {
    executor_->parallel_for(n_chunks, [this](std::size_t c) { process_chunk(c); });
  }
  for (const ChunkBuffers& c : chunks_) out.add(c.sums);
  x_ = nullptr;
  motion_ = nullptr;
  search_ = nullptr;
}

void PointToPlaneModel::process_chunk(std::size_t chunk) {
  ChunkBuffers& buf = chunks_[chunk];
  buf.sums.clear();
  buf.pending = 0;
  const std::size_t n = points_.size();
  const std::size_t n_chunks = chunks_.size();
  const std::size_t begin = n * chunk / n_chunks;
  const std::size_t end = n * (chunk + 1) / n_chunks;
  const double max_sq_dist = config_.max_neighbor_distance * config_.max_neighbor_distance;
  const ModelFrame frame(*x_, *motion_);
  const double robust_scale = config_.robust_scale;
  Vec13 h;
  for (std::size_t i = begin; i < end; ++i) {
    const Vec3 p_lidar = points_[i].cast<double>();
    residuals_[i] = std::numeric_limits<double>::quiet_NaN();
    if (search_neighbors_) {
      plane_valid_[i] = 0;
      const Vec3 p_world = frame.world(p_lidar);
      buf.neighbors.clear();
      buf.sq_dist.clear();
      const Eigen::Vector3f q = p_world.cast<float>();
      (*search_)(q, config_.knn, buf.neighbors, buf.sq_dist);
      const std::size_t found =
          std::min(buf.neighbors.size(), static_cast<std::size_t>(config_.knn));
      search_points_[i] = q;
      neighbor_counts_[i] = static_cast<std::uint8_t>(found);
      std::copy_n(buf.neighbors.begin(), found,
                  neighbors_.begin() +
                      static_cast<std::ptrdiff_t>(i * static_cast<std::size_t>(config_.knn)));
      if (static_cast<int>(buf.neighbors.size()) < config_.knn ||
          buf.sq_dist.size() != buf.neighbors.size()) {
        continue;
      }
      const bool near = std::all_of(buf.sq_dist.begin(), buf.sq_dist.end(), [&](float d2) {
        return static_cast<double>(d2) <= max_sq_dist;
      });
      if (!near) continue;
      if (!fit_plane(buf.neighbors, config_.plane_thickness, planes_[i])) continue;
      plane_valid_[i] = 1;
    }
    if (plane_valid_[i] == 0) continue;
    const double r = frame.residual(planes_[i], p_lidar, &h);
    if (!std::isfinite(r)) continue;
    residuals_[i] = r;
    if (std::abs(r) > residual_range_factor_ * std::sqrt(p_lidar.norm())) continue;
    // sqrt(w) on both the row and the residual: the block products give w h h^T and w h r.
    const double sqrt_w = std::sqrt(robust_weight(r, robust_scale));
    buf.rows.col(buf.pending) = sqrt_w * h;
    buf.residuals(buf.pending) = sqrt_w * r;
    if (++buf.pending == kRowBlock) buf.flush();
    buf.sums.count += 1;
    buf.sums.sum_sq_residual += r * r;
  }
  buf.flush();
  const Mat13 full = buf.sums.HtH.selfadjointView<Eigen::Upper>();
  buf.sums.HtH = full;
}

void PointToPlaneModel::ChunkBuffers::flush() {
  if (pending == 0) return;
  const auto block = rows.leftCols(pending);
  sums.HtH.selfadjointView<Eigen::Upper>().rankUpdate(block);
  sums.Htr.noalias() += block * residuals.head(pending);
  pending = 0;
}

}  // namespace liod
