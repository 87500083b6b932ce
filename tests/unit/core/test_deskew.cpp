#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "liod/core/deskew.hpp"
#include "liod/core/imu_propagator.hpp"
#include "liod/sim/imu_model.hpp"
#include "liod/sim/lidar_model.hpp"
#include "liod/sim/scan_simulator.hpp"
#include "liod/sim/scene.hpp"
#include "liod/sim/trajectory.hpp"

namespace liod {
namespace {

using math::Mat3;
using math::Vec3;

constexpr double kGravity = 9.80665;

/// A closed box room: six planes n^T x + d = 0.
struct Room {
  sim::Scene scene;
  std::vector<Eigen::Vector4d> planes;
};

Room make_room() {
  Room room;
  const auto add = [&](const Vec3& c, const Vec3& u, const Vec3& v, double hu, double hv) {
    sim::Rect r;
    r.center = c;
    r.axis_u = u;
    r.axis_v = v;
    r.half_u = hu;
    r.half_v = hv;
    room.scene.add(r);
    const Vec3 n = u.cross(v).normalized();
    room.planes.emplace_back(n.x(), n.y(), n.z(), -n.dot(c));
  };
  add(Vec3(0, 0, -1.5), Vec3::UnitX(), Vec3::UnitY(), 8, 7);  // floor
  add(Vec3(0, 0, 2.5), Vec3::UnitX(), Vec3::UnitY(), 8, 7);   // ceiling
  add(Vec3(7, 0, 0.5), Vec3::UnitY(), Vec3::UnitZ(), 7, 2);
  add(Vec3(-7, 0, 0.5), Vec3::UnitY(), Vec3::UnitZ(), 7, 2);
  add(Vec3(0, 6, 0.5), Vec3::UnitX(), Vec3::UnitZ(), 8, 2);
  add(Vec3(0, -6, 0.5), Vec3::UnitX(), Vec3::UnitZ(), 8, 2);
  room.scene.build();
  return room;
}

/// Spinning (2.5 rad/s yaw plus some roll) and moving (3 m/s) through the room.
sim::Trajectory fast_sweep() {
  std::vector<Eigen::Quaterniond> q;
  std::vector<Vec3> p;
  for (int i = 0; i < 24; ++i) {
    const double t = 0.05 * i;
    q.emplace_back(Eigen::AngleAxisd(2.5 * t, Vec3::UnitZ()) *
                   Eigen::AngleAxisd(0.3 * std::sin(3.0 * t), Vec3::UnitX()));
    p.emplace_back(-1.5 + 3.0 * t, 0.5 * std::sin(2.0 * t), 0.2 * t);
  }
  return sim::Trajectory::from_control_poses(0, 50'000'000, q, p);
}

double max_plane_distance(const Room& room, const std::vector<Vec3>& world_points) {
  double worst = 0.0;
  for (const Vec3& x : world_points) {
    double best = 1e300;
    for (const Eigen::Vector4d& pl : room.planes) {
      best = std::min(best, std::abs(pl.head<3>().dot(x) + pl(3)));
    }
    worst = std::max(worst, best);
  }
  return worst;
}

struct Fixture {
  Room room = make_room();
  sim::Trajectory traj = fast_sweep();
  Eigen::Isometry3d T_imu_lidar = Eigen::Isometry3d::Identity();
  double imu_clock_offset_s = 0.004;  // IMU clock ahead of the LiDAR (true) clock
  sim::ImuSimulation imu;
  LidarScan scan;
  ImuPropagator propagator{ImuNoiseConfig{}};

  Fixture() {
    T_imu_lidar.linear() =
        (Eigen::AngleAxisd(0.1, Vec3::UnitY()) * Eigen::AngleAxisd(-0.2, Vec3::UnitZ()))
            .toRotationMatrix();
    T_imu_lidar.translation() = Vec3(0.1, -0.05, 0.08);
    sim::ImuModel model;
    model.rate_hz = 500.0;
    model.gyro_noise_density = 0.0;
    model.accel_noise_density = 0.0;
    model.gyro_bias_random_walk = 0.0;
    model.accel_bias_random_walk = 0.0;
    model.gravity_mps2 = kGravity;
    model.clock_offset_s = imu_clock_offset_s;
    imu = sim::simulate_imu(traj, model, 3);

    sim::ScanSimConfig sc;
    std::string err;
    EXPECT_TRUE(sim::make_lidar_model("VLP-16", "", sc.model, err)) << err;
    sc.model.range_resolution_m = 1e-6;
    sc.noise.range_sigma_m = 0.0;
    sc.T_imu_lidar = T_imu_lidar;
    sc.first_sweep_ns = traj.start_ns() + 300'000'000;
    const sim::ScanSimulator simulator(room.scene, traj, sc);
    scan = simulator.sweep(1);
  }

  /// State on the IMU clock from the ground truth at true time t_true_ns.
  NavState truth_state(StampNs t_true_ns) const {
    const sim::KinematicState k = traj.evaluate(t_true_ns);
    NavState x;
    x.stamp_ns = t_true_ns + from_seconds(imu_clock_offset_s);
    x.R_world_imu = k.q_world_body.toRotationMatrix();
    x.p_world_imu = k.p_world;
    x.v_world = k.v_world;
    x.gravity = math::S2::create(Vec3(0, 0, -1), kGravity).value();
    x.R_imu_lidar = T_imu_lidar.linear();
    x.t_imu_lidar = T_imu_lidar.translation();
    x.time_offset_s = -imu_clock_offset_s;  // LiDAR clock minus IMU clock
    return x;
  }

  /// Propagates from 20 ms before the scan start to its end (IMU clock).
  void propagate() {
    NavState x = truth_state(scan.start_ns - 20'000'000);
    Mat24 P = Mat24::Zero();
    const StampNs end_imu = scan.end_ns - from_seconds(x.time_offset_s);
    ASSERT_TRUE(propagator.propagate(x, P, imu.samples, end_imu).has_value());
  }

  /// Largest distance [m] between deskewed points and the ground truth: each raw point moved
  /// with the true poses from its firing time to the scan end.
  double max_error_to_truth(const std::vector<LidarPoint>& deskewed) const {
    const auto T_world_lidar = [&](StampNs t) {
      const sim::KinematicState k = traj.evaluate(t);
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = k.q_world_body.toRotationMatrix();
      T.translation() = k.p_world;
      return T * T_imu_lidar;
    };
    const Eigen::Isometry3d T_end_world = T_world_lidar(scan.end_ns).inverse();
    double worst = 0.0;
    for (std::size_t i = 0; i < scan.points.size(); ++i) {
      const LidarPoint& p = scan.points[i];
      const Vec3 truth =
          T_end_world * T_world_lidar(scan.start_ns + p.offset_ns) * Vec3(p.x, p.y, p.z);
      const LidarPoint& d = deskewed[i];
      worst = std::max(worst, (truth - Vec3(d.x, d.y, d.z)).norm());
    }
    return worst;
  }

  /// Deskewed (LiDAR frame at scan end) points mapped to world with the true end pose.
  std::vector<Vec3> to_world(const std::vector<LidarPoint>& pts) const {
    const sim::KinematicState k = traj.evaluate(scan.end_ns);
    Eigen::Isometry3d T_world_imu = Eigen::Isometry3d::Identity();
    T_world_imu.linear() = k.q_world_body.toRotationMatrix();
    T_world_imu.translation() = k.p_world;
    std::vector<Vec3> out;
    for (const LidarPoint& p : pts) out.push_back(T_world_imu * T_imu_lidar * Vec3(p.x, p.y, p.z));
    return out;
  }
};

TEST(Deskew, RestoresPlanesOfAFastSweep) {
  Fixture f;
  ASSERT_GT(f.scan.points.size(), 10000U);
  f.propagate();
  std::vector<LidarPoint> deskewed;
  ASSERT_TRUE(deskew_scan(f.propagator.trace(), f.scan, f.T_imu_lidar.linear(),
                          f.T_imu_lidar.translation(), -f.imu_clock_offset_s, deskewed)
                  .has_value());
  ASSERT_EQ(deskewed.size(), f.scan.points.size());
  const double err_deskewed = max_plane_distance(f.room, f.to_world(deskewed));
  const double err_raw = max_plane_distance(f.room, f.to_world(f.scan.points));
  std::cout << "max point-to-plane distance: raw " << err_raw << " m, deskewed " << err_deskewed
            << " m\n";
  EXPECT_LT(err_deskewed, 0.01);
  EXPECT_GT(err_raw, 0.3);
  EXPECT_LT(f.max_error_to_truth(deskewed), 1e-3);
  // Other fields are carried over.
  EXPECT_EQ(deskewed[100].offset_ns, f.scan.points[100].offset_ns);
  EXPECT_EQ(deskewed[100].ring, f.scan.points[100].ring);
}

TEST(Deskew, HonoursTheTimeOffset) {
  Fixture f;
  f.propagate();
  std::vector<LidarPoint> right;
  std::vector<LidarPoint> wrong;
  const Mat3 R = f.T_imu_lidar.linear();
  const Vec3 t = f.T_imu_lidar.translation();
  ASSERT_TRUE(
      deskew_scan(f.propagator.trace(), f.scan, R, t, -f.imu_clock_offset_s, right).has_value());
  ASSERT_TRUE(deskew_scan(f.propagator.trace(), f.scan, R, t, 0.0, wrong).has_value());
  const double err_right = f.max_error_to_truth(right);
  const double err_wrong = f.max_error_to_truth(wrong);
  std::cout << "max error to the true deskew: offset honoured " << err_right
            << " m, offset ignored " << err_wrong << " m\n";
  // Ignoring the 4 ms offset shifts the point times and the end time alike, so only the change of
  // the motion over 4 ms shows (millimetres here); honouring it removes that entirely.
  EXPECT_LT(err_right, 1e-3);
  EXPECT_GT(err_wrong, 3e-3);
  EXPECT_GT(err_wrong, 30.0 * err_right);
}

TEST(Deskew, UnsortedPointsGiveTheSameResult) {
  Fixture f;
  f.propagate();
  const Mat3 R = f.T_imu_lidar.linear();
  const Vec3 t = f.T_imu_lidar.translation();
  std::vector<LidarPoint> sorted_out;
  ASSERT_TRUE(deskew_scan(f.propagator.trace(), f.scan, R, t, -f.imu_clock_offset_s, sorted_out)
                  .has_value());
  LidarScan shuffled = f.scan;
  std::vector<std::size_t> order(shuffled.points.size());
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(5);
  std::shuffle(order.begin(), order.end(), rng);
  for (std::size_t i = 0; i < order.size(); ++i) shuffled.points[i] = f.scan.points[order[i]];
  std::vector<LidarPoint> shuffled_out;
  ASSERT_TRUE(deskew_scan(f.propagator.trace(), shuffled, R, t, -f.imu_clock_offset_s, shuffled_out)
                  .has_value());
  float worst = 0.0F;
  for (std::size_t i = 0; i < order.size(); ++i) {
    const LidarPoint& a = shuffled_out[i];
    const LidarPoint& b = sorted_out[order[i]];
    worst = std::max({worst, std::abs(a.x - b.x), std::abs(a.y - b.y), std::abs(a.z - b.z)});
  }
  EXPECT_EQ(worst, 0.0F);
}

TEST(Deskew, PointAtTheScanEndIsUnchangedAndEmptyTraceIsAnError) {
  Fixture f;
  f.propagate();
  LidarScan one;
  one.start_ns = f.scan.start_ns;
  one.end_ns = f.scan.end_ns;
  one.points.push_back(
      LidarPoint{1.0F, 2.0F, 3.0F, 0.0F, static_cast<std::uint32_t>(one.end_ns - one.start_ns), 0});
  std::vector<LidarPoint> out;
  ASSERT_TRUE(deskew_scan(f.propagator.trace(), one, f.T_imu_lidar.linear(),
                          f.T_imu_lidar.translation(), -f.imu_clock_offset_s, out)
                  .has_value());
  EXPECT_NEAR(out[0].x, 1.0F, 1e-5F);
  EXPECT_NEAR(out[0].y, 2.0F, 1e-5F);
  EXPECT_NEAR(out[0].z, 3.0F, 1e-5F);
  std::vector<LidarPoint> untouched(3);
  EXPECT_FALSE(deskew_scan({}, one, Mat3::Identity(), Vec3::Zero(), 0.0, untouched).has_value());
  EXPECT_EQ(untouched.size(), 3U);
}

}  // namespace
}  // namespace liod
