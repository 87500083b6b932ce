// LiDAR models and sweep simulation: beam tables, firing timing, exact geometry, determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <set>

#include "liod/sim/lidar_model.hpp"
#include "liod/sim/scan_simulator.hpp"
#include "liod/sim/scene.hpp"
#include "liod/sim/trajectory.hpp"

namespace liod::sim {
namespace {

constexpr StampNs kT0 = 1'700'000'000LL * kNsPerSecond;

LidarModel model(const std::string& name, const std::string& mode = "") {
  LidarModel m;
  std::string err;
  EXPECT_TRUE(make_lidar_model(name, mode, m, err)) << err;
  return m;
}

// A closed room of six large faces around the origin, plus a pillar: every ray hits something.
Scene room_scene() {
  Scene s;
  auto rect = [&](Eigen::Vector3d c, Eigen::Vector3d u, Eigen::Vector3d v, double hu, double hv) {
    s.add(Rect{c, u.normalized(), v.normalized(), hu, hv, Material{0.6F}});
  };
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d Y = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d Z = Eigen::Vector3d::UnitZ();
  rect({0, 0, -1.5}, X, Y, 30, 30);  // floor
  rect({0, 0, 4.0}, X, Y, 30, 30);   // ceiling
  rect({12, 0, 0}, Y, Z, 30, 10);
  rect({-9, 0, 0}, Y, Z, 30, 10);
  rect({0, 7, 0}, X, Z, 30, 10);
  rect({0, -8, 0}, X, Z, 30, 10);
  s.add(Cylinder{{4.0, 2.0, -1.5}, Z, 0.4, 5.5, Material{0.3F}});
  s.add(Box{
      Eigen::Isometry3d(Eigen::Translation3d(-4.0, -3.0, -1.0)), {0.8, 0.5, 0.5}, Material{0.9F}});
  s.build();
  return s;
}

// Smooth motion with rotation and translation (knots every 0.1 s).
Trajectory moving_trajectory(double speed_mps, double yaw_rate_radps, double seconds) {
  std::vector<Eigen::Quaterniond> q;
  std::vector<Eigen::Vector3d> p;
  const int n = static_cast<int>(seconds / 0.1) + 4;
  for (int i = 0; i < n; ++i) {
    const double t = 0.1 * (i - 1);
    q.emplace_back(Eigen::AngleAxisd(yaw_rate_radps * t, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(0.05 * std::sin(t), Eigen::Vector3d::UnitX()));
    p.emplace_back(speed_mps * t * 0.5 - 2.0, 0.3 * std::sin(t), 0.1 * std::cos(2 * t));
  }
  return Trajectory::from_control_poses(kT0 - kNsPerSecond / 10, kNsPerSecond / 10, q, p);
}

TEST(LidarModel, TablesAndRings) {
  for (const std::string& name : lidar_model_names()) {
    LidarModel m = model(name);
    EXPECT_EQ(m.name, name);
    if (m.pattern != LidarPattern::kSpinning) continue;
    ASSERT_EQ(m.ring_of_beam.size(), m.beams.size());
    std::set<std::uint16_t> rings(m.ring_of_beam.begin(), m.ring_of_beam.end());
    EXPECT_EQ(rings.size(), m.beams.size()) << name << ": rings are a permutation";
    // Ring order is elevation order.
    for (std::size_t a = 0; a < m.beams.size(); ++a) {
      for (std::size_t b = 0; b < m.beams.size(); ++b) {
        if (m.ring_of_beam[a] < m.ring_of_beam[b]) {
          EXPECT_LE(m.beams[a].elevation_rad, m.beams[b].elevation_rad) << name;
        }
      }
    }
  }
  EXPECT_EQ(model("OS1-64", "1024x10").num_beams(), 64U);
  EXPECT_EQ(model("OS1-128", "2048x10").num_beams(), 128U);
  EXPECT_EQ(model("VLP-16").num_beams(), 16U);
  EXPECT_EQ(model("HDL-32E").num_beams(), 32U);
  // VLP-16: lasers 2.304 us apart, 55.296 us per sequence; laser 0 at -15 deg, laser 1 at +1 deg.
  const LidarModel v = model("VLP-16");
  EXPECT_DOUBLE_EQ(v.group_period_ns, 55296.0);
  EXPECT_EQ(v.beams[5].time_offset_ns, 5U * 2304U);
  EXPECT_NEAR(v.beams[0].elevation_rad * 180.0 / std::numbers::pi, -15.0, 1e-12);
  EXPECT_NEAR(v.beams[1].elevation_rad * 180.0 / std::numbers::pi, 1.0, 1e-12);
  // VLP-32C fires in pairs.
  const LidarModel c = model("VLP-32C");
  EXPECT_EQ(c.beams[2].time_offset_ns, c.beams[3].time_offset_ns);
  EXPECT_EQ(c.beams[3].time_offset_ns, 2304U);
  // HDL-32E: 1.152 us per laser, 46.08 us per sequence.
  const LidarModel h = model("HDL-32E", "20");
  EXPECT_DOUBLE_EQ(h.group_period_ns, 46080.0);
  EXPECT_EQ(h.beams[31].time_offset_ns, 31U * 1152U);
  EXPECT_DOUBLE_EQ(h.frame_rate_hz, 20.0);
  // Ouster 1024x10: one column every 1/10240 s.
  EXPECT_NEAR(model("OS1-64", "1024x10").group_period_ns, 1e9 / 10240.0, 1e-9);
  EXPECT_EQ(model("OS1-64", "2048x10").groups_per_sweep, 2048);
}

TEST(LidarModel, RejectsUnknownNamesAndModes) {
  LidarModel m;
  std::string err;
  EXPECT_FALSE(make_lidar_model("OS9-64", "", m, err));
  EXPECT_NE(err.find("OS9-64"), std::string::npos);
  EXPECT_FALSE(make_lidar_model("OS1-64", "2048x20", m, err));
  EXPECT_NE(err.find("2048x20"), std::string::npos);
  EXPECT_FALSE(make_lidar_model("VLP-16", "50", m, err));
  EXPECT_FALSE(make_lidar_model("VLP-16", "abc", m, err));
  EXPECT_TRUE(make_lidar_model("VLP-16", "1200rpm", m, err)) << err;
  EXPECT_DOUBLE_EQ(m.frame_rate_hz, 20.0);
}

// Field by field (LidarPoint has padding bytes, so memcmp is not a valid comparison).
bool same_points(const LidarScan& a, const LidarScan& b) {
  if (a.points.size() != b.points.size() || a.start_ns != b.start_ns || a.end_ns != b.end_ns) {
    return false;
  }
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    const LidarPoint& p = a.points[i];
    const LidarPoint& q = b.points[i];
    if (p.x != q.x || p.y != q.y || p.z != q.z || p.intensity != q.intensity ||
        p.offset_ns != q.offset_ns || p.ring != q.ring) {
      return false;
    }
  }
  return true;
}

struct SweepCase {
  std::string name;
  std::string mode;
};

class SweepTest : public ::testing::TestWithParam<SweepCase> {};

// Noiseless sweep from a moving, rotating platform: every point, mapped to the world with the
// pose at its own firing time, lies on a scene surface. This checks per-point time stamps, the
// extrinsic and the internal frames together.
TEST_P(SweepTest, PointsLieOnSurfacesAtTheirOwnTime) {
  const Scene scene = room_scene();
  const Trajectory traj = moving_trajectory(3.0, 1.5, 2.0);
  ScanSimConfig cfg;
  cfg.model = model(GetParam().name, GetParam().mode);
  cfg.model.range_resolution_m = 1e-9;  // no quantisation
  cfg.noise.range_sigma_m = 0.0;
  cfg.noise.dropout_probability = 0.0;
  cfg.T_imu_lidar = Eigen::Translation3d(0.1, -0.05, 0.2) *
                    Eigen::AngleAxisd(0.1, Eigen::Vector3d(1, 2, 3).normalized());
  cfg.first_sweep_ns = traj.start_ns() + 1000;
  const ScanSimulator sim(scene, traj, cfg);
  ASSERT_GE(sim.num_sweeps(), 3U);
  SweepStats stats;
  const LidarScan scan = sim.sweep(2, &stats);
  ASSERT_GT(scan.points.size(), 1000U);
  EXPECT_EQ(stats.returns, scan.points.size());
  EXPECT_GE(scan.start_ns, sim.sweep_start_ns(2));
  // A Velodyne firing sequence that starts in the sweep may finish after the next one starts.
  EXPECT_LT(scan.end_ns, sim.sweep_start_ns(3) + static_cast<StampNs>(cfg.model.group_period_ns));

  double worst = 0.0;
  std::uint32_t prev = 0;
  for (const LidarPoint& p : scan.points) {
    ASSERT_GE(p.offset_ns, prev) << "times are monotonic within the sweep";
    prev = p.offset_ns;
    const StampNs t = scan.start_ns + p.offset_ns;
    ASSERT_LE(t, scan.end_ns);
    const KinematicState s = traj.evaluate(t);
    Eigen::Isometry3d T_world_imu = Eigen::Isometry3d::Identity();
    T_world_imu.linear() = s.q_world_body.toRotationMatrix();
    T_world_imu.translation() = s.p_world;
    const Eigen::Isometry3d T_world_lidar = T_world_imu * cfg.T_imu_lidar;
    const Eigen::Vector3d p_l(p.x, p.y, p.z);
    const Eigen::Vector3d p_w = T_world_lidar * p_l;
    // Cast a short ray along the line of sight that starts 5 cm before the point: the surface
    // must be exactly at the point (float32 coordinates: ~1e-7 relative error).
    const Eigen::Vector3d o = T_world_lidar.translation();
    const Eigen::Vector3d d = (p_w - o).normalized();
    Hit hit;
    ASSERT_TRUE(scene.intersect(Ray{p_w - 0.05 * d, d}, 1e-9, 0.1, hit))
        << "no surface at the point, t+" << p.offset_ns << " ns, ring " << p.ring;
    const double err = std::abs(hit.distance - 0.05);
    const double tol = 1e-6 + 2e-7 * p_l.norm() / std::max(std::abs(hit.normal.dot(d)), 0.05);
    worst = std::max(worst, err);
    ASSERT_LT(err, tol) << "point at t+" << p.offset_ns << " ns, ring " << p.ring;
  }
  RecordProperty("worst_error_m", std::to_string(worst));
}

INSTANTIATE_TEST_SUITE_P(Models, SweepTest,
                         ::testing::Values(SweepCase{"OS1-64", "512x10"},
                                           SweepCase{"OS1-128", "1024x20"}, SweepCase{"VLP-16", ""},
                                           SweepCase{"VLP-32C", "10"}, SweepCase{"HDL-32E", ""},
                                           SweepCase{"Mid-360", ""}),
                         [](const auto& param_info) {
                           std::string n = param_info.param.name;
                           n.erase(std::remove(n.begin(), n.end(), '-'), n.end());
                           return n;
                         });

// Static sensor in a closed room: every ray returns, and times follow the firing model exactly.
TEST(ScanSimulator, FiringTimesMatchTheModel) {
  const Scene scene = room_scene();
  const Trajectory traj = moving_trajectory(0.0, 0.0, 1.5);
  for (const std::string name : {"OS1-64", "VLP-16", "HDL-32E"}) {
    ScanSimConfig cfg;
    cfg.model = model(name);
    cfg.noise.dropout_probability = 0.0;
    cfg.first_sweep_ns = traj.start_ns();
    const ScanSimulator sim(scene, traj, cfg);
    const LidarModel& m = cfg.model;
    const LidarScan scan = sim.sweep(1);
    const StampNs sweep_start = sim.sweep_start_ns(1);
    // Inverse ring map.
    std::vector<std::size_t> beam_of_ring(m.beams.size());
    for (std::size_t b = 0; b < m.beams.size(); ++b) beam_of_ring[m.ring_of_beam[b]] = b;
    std::size_t groups = 0;
    for (const LidarPoint& p : scan.points) {
      const StampNs t = scan.start_ns + p.offset_ns - m.beams[beam_of_ring[p.ring]].time_offset_ns;
      // The group time is on the global firing grid: k * period from the first sweep.
      const double k = static_cast<double>(t - cfg.first_sweep_ns) / m.group_period_ns;
      ASSERT_NEAR(k, std::round(k), 1.0 / m.group_period_ns) << name;
      groups = std::max(groups, static_cast<std::size_t>(std::llround(k)));
      ASSERT_GE(t, sweep_start) << name;
      ASSERT_LT(t, sim.sweep_start_ns(2)) << name;
    }
    if (m.groups_per_sweep > 0) {
      // All rays return in a closed room (dropout 0): columns x beams points.
      EXPECT_EQ(scan.points.size(), static_cast<std::size_t>(m.groups_per_sweep) * m.beams.size());
    } else {
      // One revolution of firing groups, give or take one.
      const double expected = 1e9 / m.frame_rate_hz / m.group_period_ns;
      EXPECT_NEAR(static_cast<double>(scan.points.size()) / static_cast<double>(m.beams.size()),
                  expected, 1.0)
          << name;
    }
  }
}

TEST(ScanSimulator, LivoxPattern) {
  const Scene scene = room_scene();
  const Trajectory traj = moving_trajectory(0.0, 0.0, 1.5);
  ScanSimConfig cfg;
  cfg.model = model("Mid-360");
  cfg.noise.dropout_probability = 0.0;
  cfg.first_sweep_ns = traj.start_ns();
  const ScanSimulator sim(scene, traj, cfg);
  const LidarScan a = sim.sweep(0);
  const LidarScan b = sim.sweep(1);
  EXPECT_EQ(a.points.size(), 20000U);  // 200k points/s at 10 Hz, closed room
  std::set<std::uint16_t> lines;
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    const LidarPoint& p = a.points[i];
    lines.insert(p.ring);
    EXPECT_EQ(p.offset_ns, static_cast<std::uint32_t>(i * 5000)) << i;  // 5 us apart
    const double el = std::atan2(p.z, std::hypot(p.x, p.y));
    EXPECT_GE(el, cfg.model.fov_min_elevation_rad - 1e-5);
    EXPECT_LE(el, cfg.model.fov_max_elevation_rad + 1e-5);
  }
  EXPECT_EQ(lines, (std::set<std::uint16_t>{0, 1, 2, 3}));
  // Non-repetitive: the next sweep's directions differ from this one's.
  std::size_t same = 0;
  for (std::size_t i = 0; i < std::min(a.points.size(), b.points.size()); ++i) {
    if (std::abs(a.points[i].x - b.points[i].x) < 1e-3F &&
        std::abs(a.points[i].y - b.points[i].y) < 1e-3F) {
      ++same;
    }
  }
  EXPECT_LT(same, a.points.size() / 100);
}

TEST(ScanSimulator, NoiseDropoutAndDeterminism) {
  const Scene scene = room_scene();
  const Trajectory traj = moving_trajectory(2.0, 0.5, 1.5);
  ScanSimConfig cfg;
  cfg.model = model("VLP-16");
  cfg.noise.range_sigma_m = 0.02;
  cfg.noise.dropout_probability = 0.25;
  cfg.first_sweep_ns = traj.start_ns();
  cfg.seed = 7;
  const ScanSimulator s1(scene, traj, cfg);
  const ScanSimulator s2(scene, traj, cfg);
  SweepStats st;
  const LidarScan a = s1.sweep(3, &st);
  const LidarScan b = s2.sweep(3);
  EXPECT_TRUE(same_points(a, b));
  // Dropout fraction within 4 sigma of the binomial.
  const double n = static_cast<double>(st.rays);
  const double frac = static_cast<double>(st.dropped_noise) / n;
  EXPECT_NEAR(frac, 0.25, 4.0 * std::sqrt(0.25 * 0.75 / n));
  cfg.seed = 8;
  const ScanSimulator s3(scene, traj, cfg);
  const LidarScan c = s3.sweep(3);
  EXPECT_FALSE(same_points(a, c));

  // Range noise: compare against a noiseless twin ray by ray (same dropout pattern needs
  // dropout 0).
  cfg.noise.dropout_probability = 0.0;
  cfg.model.range_resolution_m = 1e-9;
  const LidarScan noisy = ScanSimulator(scene, traj, cfg).sweep(1);
  cfg.noise.range_sigma_m = 0.0;
  const LidarScan clean = ScanSimulator(scene, traj, cfg).sweep(1);
  ASSERT_EQ(noisy.points.size(), clean.points.size());
  double sum2 = 0.0;
  for (std::size_t i = 0; i < clean.points.size(); ++i) {
    const Eigen::Vector3f pn(noisy.points[i].x, noisy.points[i].y, noisy.points[i].z);
    const Eigen::Vector3f pc(clean.points[i].x, clean.points[i].y, clean.points[i].z);
    const double dr = pn.norm() - pc.norm();
    sum2 += dr * dr;
  }
  const double sigma = std::sqrt(sum2 / static_cast<double>(clean.points.size()));
  EXPECT_NEAR(sigma, 0.02, 0.02 * 0.05);
}

TEST(ScanSimulator, IntensityFollowsReflectivity) {
  const Scene scene = room_scene();
  const Trajectory traj = moving_trajectory(0.0, 0.0, 1.5);
  ScanSimConfig cfg;
  cfg.model = model("OS1-64", "512x10");
  cfg.noise.dropout_probability = 0.0;
  cfg.first_sweep_ns = traj.start_ns();
  const LidarScan scan = ScanSimulator(scene, traj, cfg).sweep(0);
  float max_i = 0.0F;
  for (const LidarPoint& p : scan.points) {
    EXPECT_GE(p.intensity, 0.0F);
    EXPECT_LE(p.intensity, 255.0F);
    max_i = std::max(max_i, p.intensity);
  }
  // The 0.9-reflectivity box is seen nearly head-on by some ray.
  EXPECT_GT(max_i, 0.6F * 255.0F);
}

}  // namespace
}  // namespace liod::sim
