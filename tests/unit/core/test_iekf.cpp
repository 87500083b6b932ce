#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <memory>
#include <random>
#include <unordered_map>
#include <vector>

#include "liod/core/iekf.hpp"
#include "liod/core/point_to_plane.hpp"
#include "liod/math/numeric_diff.hpp"
#include "liod/runtime/thread_executor.hpp"

namespace liod {
namespace {

using math::Mat3;
using math::Vec3;

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

/// A bounded plane patch: centre, two orthonormal in-plane axes, half extents [m].
struct Patch {
  Vec3 c;
  Vec3 u;
  Vec3 v;
  double hu;
  double hv;
};

/// Exact k-nearest neighbours within one cell (cell_m) of the query, by a voxel hash: every
/// point closer than cell_m lies in the 27 cells around the query's.
class GridMap {
 public:
  explicit GridMap(float cell_m) : cell_(cell_m) {}
  void add(const Eigen::Vector3f& p) { cells_[key(cell_of(p))].push_back(p); }
  void search(const Eigen::Vector3f& q, int k, std::vector<Eigen::Vector3f>& out,
              std::vector<float>& sq_dist) const {
    std::vector<std::pair<float, Eigen::Vector3f>> cand;
    const Eigen::Vector3i c = cell_of(q);
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (const Eigen::Vector3f& p : it->second) cand.emplace_back((p - q).squaredNorm(), p);
        }
      }
    }
    const std::size_t n = std::min(cand.size(), static_cast<std::size_t>(k));
    std::partial_sort(cand.begin(), cand.begin() + static_cast<std::ptrdiff_t>(n), cand.end(),
                      [](const auto& a, const auto& b) { return a.first < b.first; });
    out.clear();
    sq_dist.clear();
    for (std::size_t i = 0; i < n; ++i) {
      out.push_back(cand[i].second);
      sq_dist.push_back(cand[i].first);
    }
  }

 private:
  Eigen::Vector3i cell_of(const Eigen::Vector3f& p) const {
    return (p / cell_).array().floor().cast<int>();
  }
  static std::int64_t key(const Eigen::Vector3i& c) {
    return (static_cast<std::int64_t>(c.x() + 100000) << 42) ^
           (static_cast<std::int64_t>(c.y() + 100000) << 21) ^ (c.z() + 100000);
  }
  float cell_;
  std::unordered_map<std::int64_t, std::vector<Eigen::Vector3f>> cells_;
};

/// Map points on a grid of spacing_m over each patch.
GridMap make_map(const std::vector<Patch>& patches, double spacing_m) {
  GridMap map(0.5F);
  for (const Patch& p : patches) {
    for (double a = -p.hu; a <= p.hu; a += spacing_m) {
      for (double b = -p.hv; b <= p.hv; b += spacing_m)
        map.add((p.c + a * p.u + b * p.v).cast<float>());
    }
  }
  return map;
}

/// n points spread uniformly over the patches (the same count per patch), away from their edges
/// so that no point's neighbours straddle two planes.
std::vector<Vec3> sample_world(const std::vector<Patch>& patches, int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec3> out;
  for (int i = 0; i < n; ++i) {
    const Patch& p = patches[static_cast<std::size_t>(i) % patches.size()];
    out.push_back(p.c + 0.85 * u(rng) * p.hu * p.u + 0.85 * u(rng) * p.hv * p.v);
  }
  return out;
}

/// A room with a sloped ramp and a slanted wall (several non-parallel planes).
std::vector<Patch> room_patches() {
  const Vec3 X = Vec3::UnitX();
  const Vec3 Y = Vec3::UnitY();
  const Vec3 Z = Vec3::UnitZ();
  const Vec3 slant = Vec3(1, 1, 0).normalized();
  const Vec3 ramp = Vec3(1, 0, 0.4).normalized();
  return {{Vec3(0, 0, -1.5), X, Y, 6, 5},          {Vec3(0, 0, 2.0), X, Y, 6, 5},
          {Vec3(6, 0, 0.25), Y, Z, 5, 1.75},       {Vec3(-6, 0, 0.25), Y, Z, 5, 1.75},
          {Vec3(0, 5, 0.25), X, Z, 6, 1.75},       {Vec3(0, -5, 0.25), X, Z, 6, 1.75},
          {Vec3(-3, -3, 0.0), slant, Z, 1.5, 1.2}, {Vec3(2, 2, -0.6), ramp, Y, 1.5, 1.0}};
}

NavState base_state() {
  NavState x;
  x.stamp_ns = 1000;
  x.gravity = math::S2::create(Vec3(0, 0, -1), 9.81).value();
  x.R_world_imu = (Eigen::AngleAxisd(0.7, Vec3::UnitZ()) * Eigen::AngleAxisd(0.1, Vec3::UnitX()))
                      .toRotationMatrix();
  x.p_world_imu = Vec3(0.5, -0.4, 0.3);
  x.v_world = Vec3(1.0, 0.5, 0.0);
  x.R_imu_lidar = Eigen::AngleAxisd(0.2, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  x.t_imu_lidar = Vec3(0.05, -0.1, 0.12);
  return x;
}

/// Body points (LiDAR frame at scan end) of world points under the model of point_to_plane.hpp.
std::vector<Eigen::Vector3f> to_body(const NavState& truth, const ScanMotion& motion,
                                     const std::vector<Vec3>& world) {
  const double D = truth.time_offset_s - motion.time_offset_ref_s;
  const Mat3 R_e = truth.R_world_imu * math::exp_so3(-motion.omega_imu_radps * D);
  const Vec3 p_e = truth.p_world_imu - motion.v_world * D;
  std::vector<Eigen::Vector3f> out;
  for (const Vec3& w : world) {
    const Vec3 q = R_e.transpose() * (w - p_e);
    out.push_back((truth.R_imu_lidar.transpose() * (q - truth.t_imu_lidar)).cast<float>());
  }
  return out;
}

Mat24 diag_cov(double rot, double pos, double rot_ext, double pos_ext, double time) {
  Vec24 s = Vec24::Constant(1e-3);
  s.segment<3>(ErrIdx::kRot).setConstant(rot);
  s.segment<3>(ErrIdx::kPos).setConstant(pos);
  s.segment<3>(ErrIdx::kRotExt).setConstant(rot_ext);
  s.segment<3>(ErrIdx::kPosExt).setConstant(pos_ext);
  s(ErrIdx::kTimeOffset) = time;
  return s.cwiseAbs2().asDiagonal();
}

TEST(PointToPlane, JacobianRowsMatchFiniteDifferences) {
  std::mt19937_64 rng(31);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    NavState x = base_state();
    Vec24 d;
    for (int i = 0; i < ErrIdx::kDim; ++i) d(i) = 0.3 * n(rng);
    x = boxplus(x, d);
    ScanMotion motion;
    motion.omega_imu_radps = Vec3(n(rng), n(rng), n(rng));
    motion.v_world = Vec3(n(rng), n(rng), n(rng)) * 3.0;
    motion.time_offset_ref_s = x.time_offset_s - 0.02 * n(rng);  // D != 0
    Plane plane;
    plane.normal = Vec3(n(rng), n(rng), n(rng)).normalized();
    plane.d = 2.0 * n(rng);
    const Vec3 p_lidar = Vec3(n(rng), n(rng), n(rng)) * 5.0;
    Vec13 h;
    const double r = point_to_plane_residual(x, motion, plane, p_lidar, &h);
    const auto f = [&](const NavState& s) {
      return Eigen::Matrix<double, 1, 1>(point_to_plane_residual(s, motion, plane, p_lidar));
    };
    const auto plus = [](const NavState& s, const Vec24& dd) { return boxplus(s, dd); };
    const Eigen::Matrix<double, 1, 24> J_num =
        math::numeric_jacobian_manifold<ErrIdx::kDim>(f, x, plus, math::EuclideanMinus{});
    Eigen::Matrix<double, 1, 24> J = Eigen::Matrix<double, 1, 24>::Zero();
    for (int a = 0; a < HIdx::kDim; ++a) J(kHColumnToErr[a]) = h(a);
    EXPECT_LT((J - J_num).cwiseAbs().maxCoeff(), 1e-6) << trial << "\n" << J << "\n" << J_num;
    EXPECT_NEAR(r, plane.normal.dot(point_to_world(x, motion, p_lidar)) + plane.d, 1e-12);
  }
}

TEST(PointToPlane, PlaneFitAcceptsPlanesAndRejectsCornersAndLines) {
  const Vec3 n_true = Vec3(0.2, -0.3, 1.0).normalized();
  const Vec3 u = n_true.unitOrthogonal();
  const Vec3 v = n_true.cross(u);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 5; ++i) {
    pts.push_back(
        (Vec3(1, 2, 3) + 0.1 * std::cos(i) * u + 0.13 * std::sin(2.0 * i) * v).cast<float>());
  }
  Plane plane;
  ASSERT_TRUE(fit_plane(pts, 0.1, plane));
  EXPECT_GT(std::abs(plane.normal.dot(n_true)), 1.0 - 1e-9);
  EXPECT_NEAR(plane.normal.dot(Vec3(1, 2, 3)) + plane.d, 0.0, 1e-6);
  // A corner: three points on z = 0 and three on x = 0.
  const std::vector<Eigen::Vector3f> corner = {{0.4F, 0.0F, 0.0F}, {0.4F, 0.4F, 0.0F},
                                               {0.8F, 0.2F, 0.0F}, {0.0F, 0.0F, 0.4F},
                                               {0.0F, 0.4F, 0.4F}, {0.0F, 0.2F, 0.8F}};
  EXPECT_FALSE(fit_plane(corner, 0.1, plane));
  std::vector<Eigen::Vector3f> line;
  for (int i = 0; i < 5; ++i) line.push_back((Vec3(1, 2, 3) + 0.1 * i * u).cast<float>());
  EXPECT_FALSE(fit_plane(line, 0.1, plane));
  EXPECT_FALSE(fit_plane(std::span<const Eigen::Vector3f>(pts.data(), 2), 0.1, plane));
}

// The closed-form eigenpair against Eigen's iterative solver: covariances of 5-point patches
// (planar with noise, at ranges up to 300 m, as fit_plane sees them), random symmetric matrices,
// and the special cases (isotropic, a line, repeated and negative eigenvalues).
TEST(PointToPlane, ClosedFormEigenpairMatchesIterativeSolver) {
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  auto check = [](const Mat3& m, double vector_tol) {
    double smallest = 0.0;
    double middle = 0.0;
    Vec3 v;
    smallest_eigenpair(m, smallest, middle, v);
    const Eigen::SelfAdjointEigenSolver<Mat3> ref(m);
    const double scale = std::max(ref.eigenvalues().cwiseAbs().maxCoeff(), 1e-300);
    EXPECT_NEAR(smallest, ref.eigenvalues()(0), 1e-12 * scale) << m;
    EXPECT_NEAR(middle, ref.eigenvalues()(1), 1e-12 * scale) << m;
    EXPECT_NEAR(v.norm(), 1.0, 1e-12);
    // v is an eigenvector of the smallest eigenvalue whatever the multiplicity.
    EXPECT_LT((m * v - ref.eigenvalues()(0) * v).norm(), 1e-10 * scale) << m;
    if (vector_tol > 0.0) {
      EXPECT_GT(std::abs(v.dot(ref.eigenvectors().col(0))), 1.0 - vector_tol) << m;
    }
  };
  for (int trial = 0; trial < 2000; ++trial) {
    const Vec3 n = Vec3(g(rng), g(rng), g(rng)).normalized();
    const Vec3 a = n.unitOrthogonal();
    const Vec3 b = n.cross(a);
    const Vec3 origin = 300.0 * Vec3(u(rng), u(rng), u(rng));
    const double spread = 0.05 + 0.5 * std::abs(u(rng));
    const double noise = std::pow(10.0, -4.0 + 2.5 * std::abs(u(rng)));
    std::vector<Vec3> pts;
    for (int i = 0; i < 5; ++i) {
      pts.push_back(origin + spread * (u(rng) * a + u(rng) * b) + noise * g(rng) * n);
    }
    Vec3 c = Vec3::Zero();
    for (const Vec3& p : pts) c += p;
    c /= 5.0;
    Mat3 cov = Mat3::Zero();
    for (const Vec3& p : pts) cov += (p - c) * (p - c).transpose();
    check(cov, 1e-9);
    Mat3 r;
    for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = g(rng);
    check(r + r.transpose(), 0.0);
  }
  check(Mat3::Identity(), 0.0);
  check(Mat3::Zero(), 0.0);
  check(Vec3(3.0, 1.0, 2.0).asDiagonal(), 1e-12);
  const Vec3 dir = Vec3(1.0, 2.0, -0.5).normalized();
  check(dir * dir.transpose(), 0.0);  // a line: the smallest eigenvalue (0) is double
  check(Mat3::Identity() - 0.5 * dir * dir.transpose(), 1e-12);  // a double largest eigenvalue
  check(Vec3(-2.0, 0.5, 1.0).asDiagonal(), 1e-12);
}

struct Scenario {
  std::vector<Patch> patches;
  GridMap map{0.5F};
  std::vector<Eigen::Vector3f> body;
  NavState truth;
  ScanMotion motion;
  NeighborSearch search;  ///< set by the caller once the Scenario has its final address
};

Scenario make_scenario(const std::vector<Patch>& patches, const NavState& truth,
                       const ScanMotion& motion, int n_points, std::uint64_t seed) {
  Scenario s;
  s.patches = patches;
  s.map = make_map(patches, 0.1);
  std::mt19937_64 rng(seed);
  s.truth = truth;
  s.motion = motion;
  s.body = to_body(truth, motion, sample_world(patches, n_points, rng));
  return s;
}

/// make_scenario on the heap with its search bound to its own map.
std::unique_ptr<Scenario> searchable_scenario(const std::vector<Patch>& patches,
                                              const NavState& truth, const ScanMotion& motion,
                                              int n_points, std::uint64_t seed) {
  auto s = std::make_unique<Scenario>(make_scenario(patches, truth, motion, n_points, seed));
  s->search = [map = &s->map](const Eigen::Vector3f& q, int k, std::vector<Eigen::Vector3f>& out,
                              std::vector<float>& d2) { map->search(q, k, out, d2); };
  return s;
}

UpdateConfig test_update_config() {
  UpdateConfig cfg;
  cfg.max_iteration = 10;
  cfg.convergence_rot = 1e-6;
  cfg.convergence_pos = 1e-6;
  return cfg;
}

TEST(Iekf, ConvergesFromAPerturbedPrior) {
  const NavState truth = base_state();
  ScanMotion motion;
  motion.v_world = truth.v_world;
  auto s = searchable_scenario(room_patches(), truth, motion, 1500, 41);
  Vec24 delta = Vec24::Zero();
  delta.segment<3>(ErrIdx::kRot) = Vec3(1.0, -2.0, 2.0).normalized() * 3.0 * kDegToRad;
  delta.segment<3>(ErrIdx::kPos) = Vec3(0.2, -0.15, 0.17).normalized() * 0.3;
  NavState x = boxplus(truth, delta);
  Mat24 P = diag_cov(3.0 * kDegToRad, 0.3, 0.0, 0.0, 0.0);
  Iekf iekf(test_update_config(), ExtrinsicConfig{});
  const IekfResult res = iekf.update(x, P, motion, s->body, s->search);
  const double rot_err = math::boxminus(x.R_world_imu, truth.R_world_imu).norm() / kDegToRad;
  const double pos_err = (x.p_world_imu - truth.p_world_imu).norm();
  std::cout << "iterations " << res.iterations << " converged " << res.converged << " valid "
            << res.valid_correspondences << " rms " << res.residual_rms_m << " rot err " << rot_err
            << " deg pos err " << pos_err << " m, min info pos " << res.min_info_pos << " rot "
            << res.min_info_rot << "\n";
  EXPECT_TRUE(res.converged);
  EXPECT_GT(res.valid_correspondences, 1200);
  EXPECT_LT(rot_err, 0.01);
  EXPECT_LT(pos_err, 1e-3);
  EXPECT_LT(res.residual_rms_m, 1e-3);
  // Well-constrained geometry: every direction has at least ~1/10 of the points' information.
  EXPECT_GT(res.min_info_pos, 0.05 * 1500 / 0.001);
  // The posterior is much tighter than the prior, symmetric and positive definite.
  EXPECT_LT((P.block<3, 3>(ErrIdx::kPos, ErrIdx::kPos).trace()), 1e-4);
  EXPECT_LT((P - P.transpose()).norm(), 1e-15);
  // Positive definite on the estimated components (the disabled ones have zero rows).
  const Eigen::Matrix<double, ErrIdx::kRotExt, ErrIdx::kRotExt> P_active =
      P.topLeftCorner<ErrIdx::kRotExt, ErrIdx::kRotExt>();
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<decltype(P_active)>(P_active).eigenvalues().minCoeff(),
            0.0);
  // Disabled extrinsic and time offset are never changed.
  EXPECT_EQ(x.R_imu_lidar, truth.R_imu_lidar);
  EXPECT_EQ(x.t_imu_lidar, truth.t_imu_lidar);
  EXPECT_EQ(x.time_offset_s, truth.time_offset_s);
}

TEST(Iekf, DefaultConvergenceTestStopsWithinATenthOfTheUncertainty) {
  // The default stop (UpdateConfig: steps below 1e-3 rad and 1e-3 m, at most 4 iterations)
  // measured against iterating to 1e-6: from priors off by the errors a propagation between scans
  // leaves (up to 1 deg and 5 cm), the estimate it stops at lies within a tenth of the
  // posterior's own standard deviation of the fully converged one, in position and rotation.
  const NavState truth = base_state();
  ScanMotion motion;
  motion.v_world = truth.v_world;
  auto s = searchable_scenario(room_patches(), truth, motion, 1500, 43);
  std::mt19937_64 rng(44);
  std::normal_distribution<double> g(0.0, 1.0);
  double worst_pos_sigmas = 0.0;
  double worst_rot_sigmas = 0.0;
  double worst_one_pos_sigmas = 0.0;
  int iterations_default = 0;
  int iterations_full = 0;
  constexpr int kTrials = 20;
  for (int trial = 0; trial < kTrials; ++trial) {
    const double scale = (trial + 1.0) / kTrials;  // 5 % .. 100 % of the largest error
    Vec24 delta = Vec24::Zero();
    delta.segment<3>(ErrIdx::kRot) = Vec3(g(rng), g(rng), g(rng)).normalized() * scale * kDegToRad;
    delta.segment<3>(ErrIdx::kPos) = Vec3(g(rng), g(rng), g(rng)).normalized() * scale * 0.05;
    const NavState prior = boxplus(truth, delta);
    const Mat24 P_prior = diag_cov(1.0 * kDegToRad, 0.05, 0.0, 0.0, 0.0);
    NavState x_def = prior;
    Mat24 P_def = P_prior;
    Iekf def(UpdateConfig{}, ExtrinsicConfig{});
    const IekfResult r_def = def.update(x_def, P_def, motion, s->body, s->search);
    NavState x_full = prior;
    Mat24 P_full = P_prior;
    Iekf full(test_update_config(), ExtrinsicConfig{});
    const IekfResult r_full = full.update(x_full, P_full, motion, s->body, s->search);
    ASSERT_TRUE(r_full.converged) << "trial " << trial;
    // One iteration only (a plain EKF update), for scale: what stopping too early leaves.
    NavState x_one = prior;
    Mat24 P_one = P_prior;
    UpdateConfig one_config;
    one_config.max_iteration = 1;
    Iekf one(one_config, ExtrinsicConfig{});
    (void)one.update(x_one, P_one, motion, s->body, s->search);
    iterations_default += r_def.iterations;
    iterations_full += r_full.iterations;
    const double sigma_pos = std::sqrt(
        Eigen::SelfAdjointEigenSolver<Mat3>(P_full.block<3, 3>(ErrIdx::kPos, ErrIdx::kPos))
            .eigenvalues()
            .minCoeff());
    const double sigma_rot = std::sqrt(
        Eigen::SelfAdjointEigenSolver<Mat3>(P_full.block<3, 3>(ErrIdx::kRot, ErrIdx::kRot))
            .eigenvalues()
            .minCoeff());
    worst_pos_sigmas =
        std::max(worst_pos_sigmas, (x_def.p_world_imu - x_full.p_world_imu).norm() / sigma_pos);
    worst_rot_sigmas = std::max(
        worst_rot_sigmas, math::boxminus(x_def.R_world_imu, x_full.R_world_imu).norm() / sigma_rot);
    worst_one_pos_sigmas =
        std::max(worst_one_pos_sigmas, (x_one.p_world_imu - x_full.p_world_imu).norm() / sigma_pos);
  }
  std::cout << "default stop against full convergence: at most " << worst_pos_sigmas
            << " sigma in position, " << worst_rot_sigmas << " sigma in rotation; iterations "
            << iterations_default << " against " << iterations_full << " over " << kTrials
            << " updates; a single iteration leaves up to " << worst_one_pos_sigmas
            << " sigma in position\n";
  EXPECT_LT(worst_pos_sigmas, 0.1);
  EXPECT_GT(worst_one_pos_sigmas, worst_pos_sigmas);
  EXPECT_LT(worst_rot_sigmas, 0.1);
  EXPECT_LT(iterations_default, iterations_full);
}

TEST(Iekf, EstimatesAPerturbedExtrinsic) {
  const NavState truth = base_state();
  ScanMotion motion;
  auto s = searchable_scenario(room_patches(), truth, motion, 1500, 42);
  NavState x = truth;
  x.R_imu_lidar =
      math::boxplus(truth.R_imu_lidar, Vec3(0.5, -1.0, 0.8).normalized() * 1.5 * kDegToRad);
  x.t_imu_lidar += Vec3(0.03, -0.02, 0.04);
  // A single scan sees T_world_imu T_imu_lidar only: a tight pose prior separates the two.
  Mat24 P = diag_cov(1e-6, 1e-6, 2.0 * kDegToRad, 0.05, 0.0);
  ExtrinsicConfig ext;
  ext.extrinsic_est_en = true;
  Iekf iekf(test_update_config(), ext);
  const IekfResult res = iekf.update(x, P, motion, s->body, s->search);
  const double rot_err = math::boxminus(x.R_imu_lidar, truth.R_imu_lidar).norm() / kDegToRad;
  const double pos_err = (x.t_imu_lidar - truth.t_imu_lidar).norm();
  std::cout << "extrinsic: iterations " << res.iterations << " rot err " << rot_err
            << " deg, pos err " << pos_err << " m\n";
  EXPECT_TRUE(res.converged);
  EXPECT_LT(rot_err, 0.01);
  EXPECT_LT(pos_err, 1e-3);
}

TEST(Iekf, EstimatesTheTimeOffsetOnlyWhenEnabled) {
  NavState truth = base_state();
  ScanMotion motion;
  motion.omega_imu_radps = Vec3(0.5, -0.3, 1.5);
  motion.v_world = Vec3(3.0, 1.0, 0.2);
  motion.time_offset_ref_s = 0.0;
  truth.time_offset_s = 0.006;  // the scan really ended 6 ms earlier on the IMU clock
  auto s = searchable_scenario(room_patches(), truth, motion, 1500, 43);
  NavState prior = truth;
  prior.time_offset_s = 0.0;
  const Mat24 P0 = diag_cov(1e-6, 1e-6, 0.0, 0.0, 0.01);
  {
    NavState x = prior;
    Mat24 P = P0;
    ExtrinsicConfig ext;
    ext.time_offset_est_en = true;
    Iekf iekf(test_update_config(), ext);
    const IekfResult res = iekf.update(x, P, motion, s->body, s->search);
    std::cout << "time offset: estimated " << x.time_offset_s << " s (true 0.006)\n";
    EXPECT_TRUE(res.converged);
    EXPECT_NEAR(x.time_offset_s, 0.006, 1e-5);
    EXPECT_LT(P(ErrIdx::kTimeOffset, ErrIdx::kTimeOffset),
              0.01 * P0(ErrIdx::kTimeOffset, ErrIdx::kTimeOffset));
  }
  {
    NavState x = prior;
    Mat24 P = P0;
    Iekf iekf(test_update_config(), ExtrinsicConfig{});
    iekf.update(x, P, motion, s->body, s->search);
    EXPECT_EQ(x.time_offset_s, 0.0);
    EXPECT_EQ(P(ErrIdx::kTimeOffset, ErrIdx::kTimeOffset), 0.0);
  }
}

/// Two parallel walls and a floor, along x.
std::vector<Patch> corridor_patches() {
  const Vec3 X = Vec3::UnitX();
  const Vec3 Y = Vec3::UnitY();
  const Vec3 Z = Vec3::UnitZ();
  return {{Vec3(0, 0, -1.5), X, Y, 20, 2},
          {Vec3(0, 2, 0.0), X, Z, 20, 1.5},
          {Vec3(0, -2, 0.0), X, Z, 20, 1.5}};
}

TEST(Iekf, CorridorIsDegenerateAlongItsAxis) {
  const std::vector<Patch> corridor = corridor_patches();
  NavState truth = base_state();
  truth.p_world_imu = Vec3(0.0, 0.3, 0.0);
  ScanMotion motion;
  auto s = searchable_scenario(corridor, truth, motion, 1500, 44);
  NavState x = truth;
  x.p_world_imu += Vec3(0.0, 0.05, -0.05);
  Mat24 P = diag_cov(1e-3, 0.1, 0.0, 0.0, 0.0);
  Iekf iekf(test_update_config(), ExtrinsicConfig{});
  const IekfResult res = iekf.update(x, P, motion, s->body, s->search);
  std::cout << "corridor: min info pos " << res.min_info_pos << " along "
            << res.min_info_pos_dir.transpose() << "\n";
  EXPECT_GT(res.valid_correspondences, 1200);
  EXPECT_LT(res.min_info_pos, 1.0);  // vs ~5e5 per constrained direction
  EXPECT_GT(std::abs(res.min_info_pos_dir.x()), 0.999);
  // The constrained directions are corrected, and the unconstrained axis keeps its prior variance.
  EXPECT_LT(std::abs(x.p_world_imu.y() - truth.p_world_imu.y()), 1e-3);
  EXPECT_LT(std::abs(x.p_world_imu.z() - truth.p_world_imu.z()), 1e-3);
  EXPECT_GT(P(ErrIdx::kPos, ErrIdx::kPos), 0.5 * 0.01);
}

// Two chunks on a pool thread and the caller (tools/test runs this under ThreadSanitizer: the
// search runs concurrently); the same two chunks on the inline executor give the same bits.
TEST(Iekf, TwoThreadsGiveTheSameUpdate) {
  const NavState truth = base_state();
  ScanMotion motion;
  auto s = searchable_scenario(room_patches(), truth, motion, 800, 45);
  Vec24 delta = Vec24::Zero();
  delta.segment<3>(ErrIdx::kPos) = Vec3(0.05, 0.02, -0.03);
  UpdateConfig cfg = test_update_config();
  NavState x1 = boxplus(truth, delta);
  NavState x2 = x1;
  Mat24 P1 = diag_cov(0.01, 0.1, 0.0, 0.0, 0.0);
  Mat24 P2 = P1;
  Iekf single(cfg, ExtrinsicConfig{});
  cfg.num_threads = 2;
  runtime::ThreadExecutor pool({.pool_threads = 1, .background_lane = false});
  Iekf dual(cfg, ExtrinsicConfig{}, PointToPlaneModel::kDefaultResidualRangeFactor,
            Iekf::kDefaultResearchDisplacement_m, pool);
  Iekf dual_inline(cfg, ExtrinsicConfig{});
  const IekfResult r1 = single.update(x1, P1, motion, s->body, s->search);
  const IekfResult r2 = dual.update(x2, P2, motion, s->body, s->search);
  EXPECT_EQ(r1.valid_correspondences, r2.valid_correspondences);
  EXPECT_EQ(r1.iterations, r2.iterations);
  EXPECT_LT(boxminus(x1, x2).norm(), 1e-9);
  EXPECT_LT((P1 - P2).norm(), 1e-12);
  // Repeated runs are bit-identical.
  NavState x3 = boxplus(truth, delta);
  Mat24 P3 = diag_cov(0.01, 0.1, 0.0, 0.0, 0.0);
  dual.update(x3, P3, motion, s->body, s->search);
  EXPECT_EQ(boxminus(x3, x2).norm(), 0.0);
  NavState x4 = boxplus(truth, delta);
  Mat24 P4 = diag_cov(0.01, 0.1, 0.0, 0.0, 0.0);
  const IekfResult r4 = dual_inline.update(x4, P4, motion, s->body, s->search);
  EXPECT_EQ(r4.iterations, r2.iterations);
  EXPECT_EQ(boxminus(x4, x2).norm(), 0.0);
  EXPECT_EQ(P4, P2);
}

TEST(Iekf, ReusesPlanesUnlessTheIterateMovesFar) {
  const NavState truth = base_state();
  ScanMotion motion;
  motion.v_world = truth.v_world;
  auto s = std::make_unique<Scenario>(make_scenario(room_patches(), truth, motion, 1000, 47));
  int calls = 0;
  s->search = [map = &s->map, &calls](const Eigen::Vector3f& q, int k,
                                      std::vector<Eigen::Vector3f>& out, std::vector<float>& d2) {
    ++calls;
    map->search(q, k, out, d2);
  };
  const int n = static_cast<int>(s->body.size());
  const Mat24 P0 = diag_cov(0.05, 0.5, 0.0, 0.0, 0.0);
  for (const double offset_m : {0.01, 0.3}) {
    Vec24 delta = Vec24::Zero();
    delta.segment<3>(ErrIdx::kPos) = Vec3(1.0, -0.5, 0.7).normalized() * offset_m;
    NavState x_reuse = boxplus(truth, delta);
    NavState x_every = x_reuse;
    Mat24 P_reuse = P0;
    Mat24 P_every = P0;
    Iekf reuse(test_update_config(), ExtrinsicConfig{});
    Iekf every(test_update_config(), ExtrinsicConfig{},
               PointToPlaneModel::kDefaultResidualRangeFactor, 0.0);
    calls = 0;
    const IekfResult r_reuse = reuse.update(x_reuse, P_reuse, motion, s->body, s->search);
    EXPECT_EQ(calls, r_reuse.searches * n);
    calls = 0;
    const IekfResult r_every = every.update(x_every, P_every, motion, s->body, s->search);
    EXPECT_EQ(calls, r_every.iterations * n);
    EXPECT_EQ(r_every.searches, r_every.iterations);
    EXPECT_TRUE(r_reuse.converged);
    EXPECT_TRUE(r_every.converged);
    EXPECT_LT(r_reuse.searches, r_reuse.iterations) << "offset " << offset_m;
    if (offset_m > Iekf::kDefaultResearchDisplacement_m) {
      EXPECT_GE(r_reuse.searches, 2) << "a 0.3 m correction must refresh the planes";
    } else {
      EXPECT_EQ(r_reuse.searches, 1);
    }
    // Both reach the truth and agree with each other.
    EXPECT_LT((x_reuse.p_world_imu - truth.p_world_imu).norm(), 1e-3);
    EXPECT_LT(boxminus(x_reuse, x_every).norm(), 1e-4);
    EXPECT_LT((P_reuse - P_every).norm(), 1e-3 * P_every.norm());
  }
}

TEST(Iekf, DisplacementBoundCoversEveryPoint) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  ScanMotion motion;
  motion.v_world = Vec3(3.0, -1.0, 0.2);
  motion.omega_imu_radps = Vec3(0.3, -0.2, 0.5);
  const NavState a = base_state();
  Vec24 delta = Vec24::Zero();
  delta.segment<3>(ErrIdx::kRot) = Vec3(0.01, -0.02, 0.015);
  delta.segment<3>(ErrIdx::kPos) = Vec3(0.05, 0.02, -0.03);
  delta.segment<3>(ErrIdx::kRotExt) = Vec3(-0.004, 0.003, 0.002);
  delta.segment<3>(ErrIdx::kPosExt) = Vec3(0.01, -0.02, 0.005);
  delta(ErrIdx::kTimeOffset) = 0.002;
  const NavState b = boxplus(a, delta);
  double sum_range = 0.0;
  double sum_disp = 0.0;
  const int n = 500;
  for (int i = 0; i < n; ++i) {
    const Vec3 p = 20.0 * Vec3(g(rng), g(rng), g(rng));
    sum_range += p.norm();
    sum_disp += (point_to_world(b, motion, p) - point_to_world(a, motion, p)).norm();
  }
  const double bound = Iekf::mean_point_displacement_bound(a, b, motion, sum_range / n);
  EXPECT_GE(bound, sum_disp / n);
  EXPECT_LT(bound, 3.0 * sum_disp / n);  // not uselessly loose
}

TEST(Iekf, NoCorrespondencesLeavesTheStateUnchanged) {
  GridMap empty(0.5F);
  const NeighborSearch search = [&](const Eigen::Vector3f& q, int k,
                                    std::vector<Eigen::Vector3f>& out,
                                    std::vector<float>& d2) { empty.search(q, k, out, d2); };
  NavState x = base_state();
  const NavState x0 = x;
  Mat24 P = Mat24::Identity();
  const std::vector<Eigen::Vector3f> pts(10, Eigen::Vector3f(1, 2, 3));
  Iekf iekf(UpdateConfig{}, ExtrinsicConfig{});
  const IekfResult res = iekf.update(x, P, ScanMotion{}, pts, search);
  EXPECT_FALSE(res.converged);
  EXPECT_EQ(res.valid_correspondences, 0);
  EXPECT_EQ(boxminus(x, x0).norm(), 0.0);
  EXPECT_EQ(P, Mat24::Identity());
}

// ---------------------------------------------------------------- robust weighting, remapping

/// A scenario's search as a NeighborSearch (the Scenario must not move afterwards).
void bind_search(Scenario& s) {
  s.search = [map = &s.map](const Eigen::Vector3f& q, int k, std::vector<Eigen::Vector3f>& out,
                            std::vector<float>& d2) { map->search(q, k, out, d2); };
}

/// The room scan plus an outlier cluster: points of a surface `offset_m` in front of the +x
/// wall (a car parked against it that the map does not have), in body coordinates.
std::unique_ptr<Scenario> room_with_cluster(int n_outliers, double offset_m, std::uint64_t seed) {
  const NavState truth = base_state();
  ScanMotion motion;
  auto s = std::make_unique<Scenario>(make_scenario(room_patches(), truth, motion, 1500, seed));
  bind_search(*s);
  std::mt19937_64 rng(seed + 1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec3> cluster;
  for (int i = 0; i < n_outliers; ++i) {
    cluster.emplace_back(6.0 - offset_m, 1.5 * u(rng), 0.25 + 0.8 * u(rng));
  }
  const std::vector<Eigen::Vector3f> body = to_body(truth, motion, cluster);
  s->body.insert(s->body.end(), body.begin(), body.end());
  return s;
}

TEST(PointToPlane, WeightedNormalEquationsMatchABruteForceSum) {
  auto s = room_with_cluster(300, 0.3, 51);
  NavState x = boxplus(s->truth, (Vec24() << Vec3(0.01, -0.02, 0.01), Vec3(0.05, -0.03, 0.02),
                                  Vec24::Zero().tail<18>())
                                     .finished());
  UpdateConfig cfg = test_update_config();
  cfg.robust_scale = 0.1;
  constexpr double kFactor = 2.0;  // gates none of the cluster: the weights do the work
  PointToPlaneModel model(cfg, kFactor);
  NormalEquations ne;
  model.evaluate(x, s->motion, s->body, s->search, true, ne);
  Mat13 HtH = Mat13::Zero();
  Vec13 Htr = Vec13::Zero();
  int count = 0;
  int heavy_outliers = 0;
  for (std::size_t i = 0; i < s->body.size(); ++i) {
    if (model.plane_valid()[i] == 0) {
      EXPECT_TRUE(std::isnan(model.residuals()[i]));
      continue;
    }
    Vec13 h;
    const Vec3 p = s->body[i].cast<double>();
    const double r = point_to_plane_residual(x, s->motion, model.planes()[i], p, &h);
    EXPECT_NEAR(model.residuals()[i], r, 1e-12);
    if (std::abs(r) > kFactor * std::sqrt(p.norm())) continue;
    const double w = 1.0 / (1.0 + (r / 0.1) * (r / 0.1));
    HtH += w * h * h.transpose();
    Htr += w * h * r;
    ++count;
    if (std::abs(r) > 0.2) ++heavy_outliers;
  }
  EXPECT_EQ(ne.count, count);
  EXPECT_GT(heavy_outliers, 200);  // the cluster is in the sums, with small weights
  EXPECT_LT((ne.HtH - HtH).norm(), 1e-9 * HtH.norm());
  EXPECT_LT((ne.Htr - Htr).norm(), 1e-9 * Htr.norm());
  // Unweighted (robust_scale 0): plain sums.
  cfg.robust_scale = 0.0;
  PointToPlaneModel plain(cfg, kFactor);
  NormalEquations ne0;
  plain.evaluate(x, s->motion, s->body, s->search, true, ne0);
  EXPECT_EQ(ne0.count, count);
  EXPECT_GT(ne0.HtH.trace(), HtH.trace());
}

/// The robust cost the weighted update minimises (point_to_plane.hpp), over the rotation and
/// position of x (the other components at the prior's), with the planes of the model's last
/// search.
double robust_cost(const NavState& x, const NavState& prior, const Mat24& P_prior,
                   const Scenario& s, const PointToPlaneModel& model, double scale,
                   double meas_cov) {
  const Vec24 d = boxminus(x, prior);
  Eigen::Matrix<double, 6, 1> d6;
  d6 << d.segment<3>(ErrIdx::kRot), d.segment<3>(ErrIdx::kPos);
  Eigen::Matrix<double, 6, 6> P6;
  P6 << P_prior.block<3, 3>(ErrIdx::kRot, ErrIdx::kRot),
      P_prior.block<3, 3>(ErrIdx::kRot, ErrIdx::kPos),
      P_prior.block<3, 3>(ErrIdx::kPos, ErrIdx::kRot),
      P_prior.block<3, 3>(ErrIdx::kPos, ErrIdx::kPos);
  double f = 0.5 * d6.dot(P6.ldlt().solve(d6));
  for (std::size_t i = 0; i < s.body.size(); ++i) {
    if (model.plane_valid()[i] == 0) continue;
    const double r =
        point_to_plane_residual(x, s.motion, model.planes()[i], s.body[i].cast<double>());
    f += 0.5 * scale * scale * std::log1p((r / scale) * (r / scale)) / meas_cov;
  }
  return f;
}

TEST(Iekf, WeightedUpdateIsAStationaryPointOfTheRobustCost) {
  auto s = room_with_cluster(300, 0.3, 52);
  UpdateConfig cfg = test_update_config();
  cfg.max_iteration = 60;
  cfg.convergence_rot = 1e-9;
  cfg.convergence_pos = 1e-9;
  cfg.robust_scale = 0.1;
  Vec24 delta = Vec24::Zero();
  delta.segment<3>(ErrIdx::kRot) = Vec3(0.3, -0.2, 0.5) * kDegToRad;
  delta.segment<3>(ErrIdx::kPos) = Vec3(0.04, -0.03, 0.02);
  const NavState prior = boxplus(s->truth, delta);
  const Mat24 P_prior = diag_cov(1.0 * kDegToRad, 0.1, 0.0, 0.0, 0.0);
  NavState x = prior;
  Mat24 P = P_prior;
  // Every iteration searches (the planes then belong to the final iterate's neighbourhoods).
  Iekf iekf(cfg, ExtrinsicConfig{}, 2.0, 0.0);
  const IekfResult res = iekf.update(x, P, s->motion, s->body, s->search);
  ASSERT_TRUE(res.converged) << res.iterations;
  // Central differences of the cost along the six pose directions at the result and at the
  // prior: the gradient vanishes at the result (relative to its size at the prior).
  auto gradient = [&](const NavState& at) {
    Eigen::Matrix<double, 6, 1> g;
    for (int k = 0; k < 6; ++k) {
      Vec24 e = Vec24::Zero();
      const double step = k < 3 ? 1e-6 : 1e-6;
      e(k < 3 ? ErrIdx::kRot + k : ErrIdx::kPos + k - 3) = step;
      g(k) = (robust_cost(boxplus(at, e), prior, P_prior, *s, iekf.model(), 0.1, 0.001) -
              robust_cost(boxplus(at, -e), prior, P_prior, *s, iekf.model(), 0.1, 0.001)) /
             (2.0 * step);
    }
    return g;
  };
  const Eigen::Matrix<double, 6, 1> g_result = gradient(x);
  const Eigen::Matrix<double, 6, 1> g_prior = gradient(prior);
  std::cout << "robust cost gradient: at the prior " << g_prior.norm() << ", at the result "
            << g_result.norm() << " (" << res.iterations << " iterations)\n";
  EXPECT_LT(g_result.norm(), 1e-4 * g_prior.norm());
}

TEST(Iekf, OutlierClusterPullsThePoseOnlyWithoutWeighting) {
  // A surface 0.5 m in front of a wall, a fifth of the scan: within the (here widened) range
  // gate, so only the weights keep it from dragging the pose towards the wall.
  auto s = room_with_cluster(400, 0.5, 53);
  auto pos_error = [&](double robust_scale) {
    UpdateConfig cfg = test_update_config();
    cfg.robust_scale = robust_scale;
    NavState x = boxplus(
        s->truth,
        (Vec24() << Vec3::Zero(), Vec3(0.03, -0.02, 0.02), Vec24::Zero().tail<18>()).finished());
    Mat24 P = diag_cov(1.0 * kDegToRad, 0.1, 0.0, 0.0, 0.0);
    Iekf iekf(cfg, ExtrinsicConfig{}, 2.0);
    iekf.update(x, P, s->motion, s->body, s->search);
    return (x.p_world_imu - s->truth.p_world_imu).norm();
  };
  const double unweighted = pos_error(0.0);
  const double weighted = pos_error(0.1);
  std::cout << "outlier cluster: position error unweighted " << unweighted << " m, weighted "
            << weighted << " m\n";
  EXPECT_GT(unweighted, 0.05);
  EXPECT_LT(weighted, 0.2 * unweighted);
  EXPECT_LT(weighted, 0.02);
}

TEST(Iekf, DegenerateDirectionKeepsThePriorMean) {
  // The corridor of CorridorIsDegenerateAlongItsAxis with a sliver of an end wall: a little
  // information along the axis (below degenerate_min_info and 2 % of the rest), pointing at a
  // position 0.3 m from the prior's. Remapped, the update leaves the axis to the prior (the
  // IMU) exactly, mean and variance; with remapping off the sliver pulls it.
  std::vector<Patch> corridor = corridor_patches();
  corridor.push_back({Vec3(15, 0, 0.0), Vec3::UnitY(), Vec3::UnitZ(), 0.4, 0.4});
  NavState truth = base_state();
  truth.p_world_imu = Vec3(0.0, 0.3, 0.0);
  ScanMotion motion;
  // The map has the end wall; the scan has 1500 points on the long walls and floor and 3 on it.
  auto s = std::make_unique<Scenario>(make_scenario(corridor, truth, motion, 1500, 54));
  bind_search(*s);
  std::mt19937_64 rng(55);
  s->body = to_body(truth, motion, sample_world(corridor_patches(), 1500, rng));
  const std::vector<Eigen::Vector3f> sliver =
      to_body(truth, motion, {Vec3(15, 0.1, 0.1), Vec3(15, -0.2, 0.0), Vec3(15, 0.0, -0.2)});
  s->body.insert(s->body.end(), sliver.begin(), sliver.end());
  const NavState prior = boxplus(
      truth,
      (Vec24() << Vec3::Zero(), Vec3(0.3, 0.05, -0.05), Vec24::Zero().tail<18>()).finished());
  const Mat24 P_prior = diag_cov(1e-3, 0.1, 0.0, 0.0, 0.0);
  auto run = [&](double min_info, IekfResult& res) {
    UpdateConfig cfg = test_update_config();
    cfg.degenerate_min_info = min_info;
    NavState x = prior;
    Mat24 P = P_prior;
    Iekf iekf(cfg, ExtrinsicConfig{});
    res = iekf.update(x, P, motion, s->body, s->search);
    return std::make_pair(x, P);
  };
  IekfResult remapped;
  const auto [x_r, P_r] = run(1e4, remapped);
  std::cout << "corridor with a sliver: min info pos " << remapped.min_info_pos << " along "
            << remapped.min_info_pos_dir.transpose() << ", " << remapped.remapped_pos_dims
            << " direction(s) left to the prior\n";
  ASSERT_GT(remapped.min_info_pos, 0.0);
  ASSERT_LT(remapped.min_info_pos, 1e4);
  EXPECT_GT(std::abs(remapped.min_info_pos_dir.x()), 0.99);
  EXPECT_EQ(remapped.remapped_pos_dims, 1);
  // The prior's position along the axis is kept (to rounding), and its variance with it.
  EXPECT_NEAR(x_r.p_world_imu.x(), prior.p_world_imu.x(), 1e-9);
  EXPECT_NEAR(P_r(ErrIdx::kPos, ErrIdx::kPos), P_prior(ErrIdx::kPos, ErrIdx::kPos), 1e-9);
  // Across the axis the scan corrects it.
  EXPECT_LT(std::abs(x_r.p_world_imu.y() - truth.p_world_imu.y()), 1e-3);
  EXPECT_LT(std::abs(x_r.p_world_imu.z() - truth.p_world_imu.z()), 1e-3);
  IekfResult plain;
  const auto [x_p, P_p] = run(1e-9, plain);
  EXPECT_EQ(plain.remapped_pos_dims, 0);
  EXPECT_GT(std::abs(x_p.p_world_imu.x() - prior.p_world_imu.x()), 0.05);
  EXPECT_LT(P_p(ErrIdx::kPos, ErrIdx::kPos), 0.5 * P_prior(ErrIdx::kPos, ErrIdx::kPos));
}

}  // namespace
}  // namespace liod
