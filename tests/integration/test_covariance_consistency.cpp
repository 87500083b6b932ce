// The published odometry covariance against the true error on simulated street drives: the
// normalised estimation error squared (NEES) of the position and of the yaw, per scan, relative
// to the start (odom is anchored at the first pose, as a consumer of the odometry sees it).
//
// What it shows: (1) the filter's own covariance stays at millimetres while the true error grows
// with the distance travelled (NEES in the thousands: the filter is relative to its own map), so
// on its own it would tell robot_localization or Nav2 that the odometry never drifts; (2) with
// the drift term (publish::DriftModel) the published position sigma grows with the distance as
// the error does (their ratio stays within a factor over 20-150 m); (3) with the drift rate set
// to the relative error measured on two calibration drives, the NEES on two other drives is
// that of a consistent estimator (mean near the 3 degrees of freedom); with the shipped default
// rate it is conservative.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "liod/core/odometry.hpp"
#include "liod/math/so3.hpp"
#include "liod/publish/odometry_message.hpp"
#include "liod/sim/simulation.hpp"
#include "liod/types/pose.hpp"
#include "sim_bundles.hpp"

namespace liod {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
const Eigen::Vector3d& kLidarInImu_m = test_support::kSimLidarInImu_m;

/// One scan's true error against its published covariance.
struct ScanError {
  double distance_m = 0.0;         ///< travelled since the first pose (estimate)
  Eigen::Vector3d e_pos_m;         ///< truth - estimate, odom frame
  double e_yaw_rad = 0.0;          ///< yaw error (rotation about odom's z)
  Eigen::Matrix3d filter_pos_cov;  ///< the filter's own position covariance (J P J^T)
  double filter_yaw_var = 0.0;     ///< the filter's own yaw variance
};

/// A 30 s street drive (plus 2 s at rest) with an OS1-64 512x10 and its IMU, seeded.
std::vector<ScanError> drive(std::uint64_t seed) {
  sim::SimulationConfig c =
      test_support::sim_config(sim::SceneKind::kStreet, sim::MotionKind::kDrive, 30.0, seed);
  c.imu.gyro_bias_initial = test_support::kSimGyroBias_radps;
  c.imu.accel_bias_initial = test_support::kSimAccelBias_mps2;
  std::vector<ScanError> out;
  auto s = sim::Simulation::create(c);
  EXPECT_TRUE(s.has_value()) << s.error();
  if (!s) return out;
  const std::vector<StampedPose> gt = s->ground_truth();
  const test_support::SimulatedBundles b = test_support::simulate_bundles(*s, true);
  OdometryConfig oc;
  oc.extrinsic.extrinsic_T = kLidarInImu_m;
  auto odo = Odometry::create(oc);
  EXPECT_TRUE(odo.has_value()) << odo.error();
  if (!odo) return out;

  bool anchored = false;
  Eigen::Isometry3d T_gt_odom = Eigen::Isometry3d::Identity();  // truth's world <- odom
  publish::TravelledDistance distance;
  for (const ScanBundle& bundle : b.bundles) {
    const OdometryResult r = odo->process(bundle);
    if (!r.has_pose || r.health.status == OdometryStatus::kSkipped) continue;
    StampedPose g;
    if (!interpolate_at(gt, r.stamp_ns, g)) continue;
    Eigen::Isometry3d T_world_gt = Eigen::Isometry3d::Identity();
    T_world_gt.linear() = g.q.toRotationMatrix();
    T_world_gt.translation() = g.p;
    Eigen::Isometry3d T_odom_est = Eigen::Isometry3d::Identity();
    T_odom_est.linear() = r.state.R_world_imu;
    T_odom_est.translation() = r.state.p_world_imu;
    if (!anchored) {
      T_gt_odom = T_world_gt * T_odom_est.inverse();
      anchored = true;
    }
    distance.add(T_odom_est.translation());
    const Eigen::Isometry3d T_odom_gt = T_gt_odom.inverse() * T_world_gt;
    const publish::OdometryMessage m =
        publish::make_odometry_message(r.stamp_ns, r.state, r.covariance, Eigen::Vector3d::Zero());
    ScanError e;
    e.distance_m = distance.metres();
    e.e_pos_m = T_odom_gt.translation() - T_odom_est.translation();
    // The rotation error about the fixed odom axes (the published convention): R_gt = exp(phi) R.
    const Eigen::Vector3d phi = math::log_so3(T_odom_gt.linear() * T_odom_est.linear().transpose());
    e.e_yaw_rad = phi.z();
    e.filter_pos_cov = m.pose_covariance.block<3, 3>(0, 0);
    e.filter_yaw_var = m.pose_covariance(5, 5);
    out.push_back(e);
  }
  return out;
}

/// The published covariance of one scan: the filter's plus the drift.
struct Published {
  Eigen::Matrix3d pos_cov;
  double yaw_var;
};
Published published(const ScanError& e, const publish::DriftModel& model) {
  const publish::Mat6 d = publish::drift_covariance(model, e.distance_m);
  return {e.filter_pos_cov + d.block<3, 3>(0, 0), e.filter_yaw_var + d(5, 5)};
}

double nees_pos(const ScanError& e, const Eigen::Matrix3d& cov) {
  return e.e_pos_m.dot(cov.ldlt().solve(e.e_pos_m));
}

/// Scans that moved far enough for a drift rate to mean something.
constexpr double kMinDistance_m = 20.0;

struct Nees {
  double pos = 0.0;  ///< mean over the scans, 3 degrees of freedom
  double yaw = 0.0;  ///< mean, 1 degree of freedom
  std::size_t scans = 0;
};
Nees mean_nees(const std::vector<std::vector<ScanError>>& runs, const publish::DriftModel& model,
               bool filter_only) {
  Nees n;
  for (const auto& run : runs) {
    for (const ScanError& e : run) {
      if (e.distance_m < kMinDistance_m) continue;
      const Published p =
          filter_only ? Published{e.filter_pos_cov, e.filter_yaw_var} : published(e, model);
      n.pos += nees_pos(e, p.pos_cov);
      n.yaw += e.e_yaw_rad * e.e_yaw_rad / p.yaw_var;
      ++n.scans;
    }
  }
  if (n.scans > 0) {
    n.pos /= static_cast<double>(n.scans);
    n.yaw /= static_cast<double>(n.scans);
  }
  return n;
}

/// The drift rates that make the mean NEES equal its degrees of freedom on these runs: the
/// mean of |e|^2 / (3 d^2) and e_yaw^2 / d^2 (the filter's part is negligible next to it).
publish::DriftModel calibrate(const std::vector<std::vector<ScanError>>& runs) {
  double pos = 0.0;
  double yaw = 0.0;
  std::size_t n = 0;
  for (const auto& run : runs) {
    for (const ScanError& e : run) {
      if (e.distance_m < kMinDistance_m) continue;
      const double d2 = e.distance_m * e.distance_m;
      pos += e.e_pos_m.squaredNorm() / (3.0 * d2);
      yaw += e.e_yaw_rad * e.e_yaw_rad / d2;
      ++n;
    }
  }
  return {.translation_fraction = std::sqrt(pos / static_cast<double>(n)),
          .yaw_deg_per_m = std::sqrt(yaw / static_cast<double>(n)) * kRadToDeg};
}

const std::vector<std::vector<ScanError>>& runs() {
  static const std::vector<std::vector<ScanError>> r = [] {
    std::vector<std::vector<ScanError>> v;
    for (std::uint64_t seed : {1, 2, 3, 4}) v.push_back(drive(seed));
    return v;
  }();
  return r;
}

TEST(CovarianceConsistency, FilterCovarianceAloneIsOverconfident) {
  const auto& all = runs();
  for (const auto& run : all) ASSERT_GT(run.size(), 250U);
  const Nees n = mean_nees(all, {}, /*filter_only=*/true);
  std::printf(
      "filter covariance alone: mean NEES position %.0f (3 dof), yaw %.0f (1 dof) over %zu "
      "scans beyond %.0f m\n",
      n.pos, n.yaw, n.scans, kMinDistance_m);
  // A consistent covariance gives 3 and 1: the filter's own is far too small for a consumer.
  EXPECT_GT(n.pos, 30.0);
}

TEST(CovarianceConsistency, PositionSigmaGrowsWithDistanceAsTheErrorDoes) {
  const auto& all = runs();
  const publish::DriftModel model;  // the shipped default
  // Distance bins: RMS true error and RMS published sigma (per axis) in each.
  const std::vector<double> edges{20.0, 60.0, 100.0, 1e9};
  std::vector<double> e2(edges.size() - 1, 0.0);
  std::vector<double> s2(edges.size() - 1, 0.0);
  std::vector<std::size_t> count(edges.size() - 1, 0);
  for (const auto& run : all) {
    for (const ScanError& e : run) {
      for (std::size_t b = 0; b + 1 < edges.size(); ++b) {
        if (e.distance_m < edges[b] || e.distance_m >= edges[b + 1]) continue;
        e2[b] += e.e_pos_m.squaredNorm() / 3.0;
        s2[b] += published(e, model).pos_cov.trace() / 3.0;
        ++count[b];
      }
    }
  }
  std::vector<double> ratio;
  for (std::size_t b = 0; b < count.size(); ++b) {
    ASSERT_GT(count[b], 20U) << "bin " << b;
    const double rms_e = std::sqrt(e2[b] / static_cast<double>(count[b]));
    const double rms_s = std::sqrt(s2[b] / static_cast<double>(count[b]));
    ratio.push_back(rms_e / rms_s);
    std::printf(
        "distance %5.0f - %5.0f m: %4zu scans, RMS error per axis %.4f m, published sigma "
        "%.4f m, ratio %.3f\n",
        edges[b], std::min(edges[b + 1], 999.0), count[b], rms_e, rms_s, ratio.back());
    if (b > 0) {
      // The true error grows with the distance (a drift, not noise)...
      EXPECT_GT(rms_e, std::sqrt(e2[0] / static_cast<double>(count[0])));
    }
  }
  // ...and the published sigma grows alike: the error-to-sigma ratio stays within a factor of
  // 2.5 from the nearest to the farthest bin (the filter's own sigma alone gives a ratio that
  // grows with the error: over 10x).
  const auto [lo, hi] = std::minmax_element(ratio.begin(), ratio.end());
  EXPECT_LT(*hi / *lo, 2.5);
}

TEST(CovarianceConsistency, NeesIsConsistentWithACalibratedDriftRate) {
  const auto& all = runs();
  // Leave one drive out: the drift rate fitted on the other three, the NEES on the one left out.
  Nees mean;
  for (std::size_t k = 0; k < all.size(); ++k) {
    std::vector<std::vector<ScanError>> calibration;
    for (std::size_t j = 0; j < all.size(); ++j) {
      if (j != k) calibration.push_back(all[j]);
    }
    const publish::DriftModel fitted = calibrate(calibration);
    const Nees n = mean_nees({all[k]}, fitted, false);
    std::printf(
        "drive %zu left out: drift rate fitted on the others %.5f m/m, %.5f deg/m; its "
        "mean NEES position %.2f (3 dof), yaw %.2f (1 dof) over %zu scans\n",
        k + 1, fitted.translation_fraction, fitted.yaw_deg_per_m, n.pos, n.yaw, n.scans);
    mean.pos += n.pos / static_cast<double>(all.size());
    mean.yaw += n.yaw / static_cast<double>(all.size());
  }
  const Nees shipped = mean_nees(all, publish::DriftModel{}, false);
  std::printf(
      "held-out mean NEES position %.2f (3 dof), yaw %.2f (1 dof); shipped default "
      "%.4f m/m, %.4f deg/m: position %.3f, yaw %.3f (conservative for these drives)\n",
      mean.pos, mean.yaw, publish::DriftModel{}.translation_fraction,
      publish::DriftModel{}.yaw_deg_per_m, shipped.pos, shipped.yaw);
  // Consistent within what four drives can tell (the errors of one drive are strongly correlated
  // in time): the held-out mean within a factor of 3 of its degrees of freedom.
  EXPECT_GT(mean.pos, 3.0 / 3.0);
  EXPECT_LT(mean.pos, 3.0 * 3.0);
  EXPECT_GT(mean.yaw, 1.0 / 3.0);
  EXPECT_LT(mean.yaw, 1.0 * 3.0);
  // The shipped default errs on the safe side here (simulated drives drift less than real ones).
  EXPECT_LT(shipped.pos, mean.pos);
  EXPECT_LT(shipped.yaw, mean.yaw);
}

}  // namespace
}  // namespace liod
