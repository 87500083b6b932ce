// Two passes through one simulated scene (SimulationConfig::pass, issue 17): pass B shares pass
// A's static world exactly, starts at rest at pass A's pose start_offset_s into its motion, stays
// on pass A's path, and its ground truth lies in the same (scene) frame, so that a pass-B sweep
// placed with pass B's truth lands on pass A's surfaces.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "liod/sim/simulation.hpp"

namespace liod::sim {
namespace {

SimulationConfig pass_config(SceneKind scene, MotionKind motion, double duration_s,
                             const char* lidar) {
  SimulationConfig c;
  c.seed = c.motion.seed = 11;  // one seed for the scene and the path, as liod-sim's --seed
  c.scene = scene;
  c.motion.kind = motion;
  c.motion.duration_s = duration_s;
  c.rest_s = 1.0;
  c.lidar = lidar;  // no dropouts: every ray that hits returns
  return c;
}

template <typename T>
void expect_same_primitives(std::span<const T> a, std::span<const T> b, auto key) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(key(a[i]), key(b[i])) << i;
}

void expect_same_scene(const Scene& a, const Scene& b) {
  ASSERT_EQ(a.size(), b.size());
  expect_same_primitives(a.rects(), b.rects(), [](const Rect& r) { return r.center; });
  expect_same_primitives(a.boxes(), b.boxes(),
                         [](const Box& x) { return x.T_world_box.translation(); });
  expect_same_primitives(a.cylinders(), b.cylinders(),
                         [](const Cylinder& x) { return x.base_center; });
}

/// Largest distance of pass B's positions (every 0.1 s) from pass A's path (sampled every 5 ms
/// and linearly interpolated) [m].
double max_distance_from_path(const Trajectory& a, const Trajectory& b) {
  std::vector<Eigen::Vector3d> pa;
  for (StampNs t = a.start_ns(); t <= a.end_ns(); t += from_seconds(0.005))
    pa.push_back(a.evaluate(t).p_world);
  double worst = 0.0;
  for (StampNs t = b.start_ns(); t <= b.end_ns(); t += from_seconds(0.1)) {
    const Eigen::Vector3d p = b.evaluate(t).p_world;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i + 1 < pa.size(); ++i) {
      const Eigen::Vector3d d = pa[i + 1] - pa[i];
      const double l2 = d.squaredNorm();
      const double u = l2 > 0.0 ? std::clamp((p - pa[i]).dot(d) / l2, 0.0, 1.0) : 0.0;
      best = std::min(best, (pa[i] + u * d - p).norm());
    }
    worst = std::max(worst, best);
  }
  return worst;
}

/// Of pass B's sweep k, the fraction of points that, placed in the world with pass B's truth at
/// their own firing time, lie on pass A's scene: a ray from the LiDAR's world position through
/// the point hits pass A's scene within `tol` of the point's range.
double fraction_on_scene_a(const Simulation& a, const Simulation& b, std::size_t k, double tol) {
  const LidarScan scan = b.lidar().sweep(k);
  const Eigen::Isometry3d T_il = b.config().T_imu_lidar;
  std::size_t on = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < scan.points.size(); i += 7) {
    const LidarPoint& q = scan.points[i];
    const Eigen::Isometry3d T_wl =
        b.trajectory().evaluate(scan.start_ns + q.offset_ns).pose().isometry() * T_il;
    const Eigen::Vector3d pl(q.x, q.y, q.z);
    // Ouster points carry a beam-origin offset; cast from the LiDAR origin towards the point.
    const Eigen::Vector3d origin = T_wl.translation();
    const Eigen::Vector3d target = T_wl * pl;
    const double range = (target - origin).norm();
    if (range < 1.0) continue;
    Ray ray{origin, (target - origin) / range};
    Hit hit;
    ++n;
    if (a.scene().intersect(ray, 0.05, 300.0, hit) && std::abs(hit.distance - range) < tol) ++on;
  }
  return n == 0 ? 0.0 : static_cast<double>(on) / static_cast<double>(n);
}

struct PassCase {
  SceneKind scene;
  MotionKind motion;
  double duration_s;
  double offset_s;
  bool reverse;
  const char* lidar;
  double min_start_distance_m;  ///< pass B must start at least this far from pass A's start
};

void check_two_passes(const PassCase& pc) {
  SimulationConfig ca = pass_config(pc.scene, pc.motion, pc.duration_s, pc.lidar);
  SimulationConfig cb = ca;
  cb.pass.start_offset_s = pc.offset_s;
  cb.pass.reverse = pc.reverse;
  auto a = Simulation::create(ca);
  auto b = Simulation::create(cb);
  ASSERT_TRUE(a.has_value()) << a.error();
  ASSERT_TRUE(b.has_value()) << b.error();

  // The same static world.
  expect_same_scene(a->scene(), b->scene());

  // Pass A starts at the identity of the scene frame; pass B at pass A's pose offset_s into the
  // motion (after the rest, which Trajectory::with_rest makes two knots longer), turned about z
  // when reversed, and at rest.
  EXPECT_LT(a->start_pose().p.norm(), 1e-9);
  const StampNs dt = a->trajectory().knot_spacing_ns();
  const StampNs motion_start =
      a->trajectory().start_ns() +
      (static_cast<StampNs>(std::ceil(a->applied_rest_s() / to_seconds(dt) - 1e-9)) + 2) * dt;
  const StampNs t_a = motion_start + from_seconds(pc.offset_s);
  const StampedPose expect = a->trajectory().evaluate(t_a).pose();
  const StampedPose got = b->start_pose();
  EXPECT_LT((got.p - expect.p).norm(), 0.005);
  Eigen::Quaterniond q_expect = expect.q;
  if (pc.reverse)
    q_expect = q_expect * Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitZ());
  EXPECT_LT(got.q.angularDistance(q_expect), 1e-3);
  EXPECT_GT(got.p.norm(), pc.min_start_distance_m);
  const KinematicState s0 = b->trajectory().evaluate(b->trajectory().start_ns());
  EXPECT_LT(s0.v_world.norm(), 1e-3);
  EXPECT_LT(s0.omega_body.norm(), 1e-3);
  EXPECT_NEAR(b->applied_rest_s(), 1.0, 1e-9);
  EXPECT_EQ(b->ground_truth().front().p, got.p);

  // On pass A's path, never inside pass A's obstacles.
  EXPECT_LT(max_distance_from_path(a->trajectory(), b->trajectory()), 0.01);

  // A pass-B sweep placed with pass B's truth lies on pass A's surfaces (truth frames agree):
  // the sweep in the middle of pass B's motion.
  const std::size_t k = b->lidar().num_sweeps() / 2;
  EXPECT_GT(fraction_on_scene_a(*a, *b, k, 0.1), 0.97);
}

TEST(TwoPasses, StreetDriveFromHalfwaySharesTheSceneAndItsFrame) {
  check_two_passes({SceneKind::kStreet, MotionKind::kDrive, 16.0, 6.0, false, "VLP-16", 10.0});
}

TEST(TwoPasses, StreetDriveBackwardsSharesTheSceneAndItsFrame) {
  check_two_passes({SceneKind::kStreet, MotionKind::kDrive, 16.0, 12.0, true, "VLP-16", 10.0});
}

TEST(TwoPasses, HandheldRoomSharesTheSceneAndItsFrame) {
  check_two_passes({SceneKind::kRoom, MotionKind::kHandheld, 8.0, 3.0, false, "OS1-64", 0.1});
}

TEST(TwoPasses, BadPassesGiveClearErrors) {
  SimulationConfig c = pass_config(SceneKind::kStreet, MotionKind::kDrive, 5.0, "VLP-16");
  c.pass.start_offset_s = 5.0;  // at the motion's end
  auto r = Simulation::create(c);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().find("start offset"), std::string::npos) << r.error();
  c.pass.start_offset_s = 0.0;
  c.pass.reverse = true;
  r = Simulation::create(c);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().find("reverse"), std::string::npos) << r.error();
  c.pass.reverse = false;
  c.pass.start_offset_s = std::numeric_limits<double>::quiet_NaN();
  r = Simulation::create(c);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().find("start offset"), std::string::npos) << r.error();
}

}  // namespace
}  // namespace liod::sim
