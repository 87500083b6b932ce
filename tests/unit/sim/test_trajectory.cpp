#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "liod/math/so3.hpp"
#include "liod/sim/trajectory.hpp"

namespace liod::sim {
namespace {

using math::exp_quat;
using math::log_quat;

constexpr StampNs kMs = 1'000'000;

struct ControlPoses {
  std::vector<Eigen::Quaterniond> rotations;
  std::vector<Eigen::Vector3d> positions;
};

/// Random walk of control poses: neighbouring rotations differ by up to ~0.8 rad.
ControlPoses random_control_poses(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ControlPoses c;
  Eigen::Quaterniond q = exp_quat(Eigen::Vector3d(u(rng), u(rng), u(rng)));
  for (std::size_t i = 0; i < n; ++i) {
    q = q * exp_quat(0.45 * Eigen::Vector3d(u(rng), u(rng), u(rng)));
    c.rotations.push_back(i % 3 == 0 ? Eigen::Quaterniond(-q.coeffs()) : q);  // sign flips
    c.positions.push_back(Eigen::Vector3d(u(rng), u(rng), u(rng)));
  }
  return c;
}

Eigen::Vector3d rotation_difference(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return log_quat(a.conjugate() * b);  // body-frame rotation from a to b
}

/// Checks the analytic derivatives against central differences of evaluate() at t.
void expect_derivatives_match(const Trajectory& traj, StampNs t_ns, StampNs h_ns, double tol) {
  const double h = to_seconds(h_ns);
  const KinematicState s = traj.evaluate(t_ns);
  const KinematicState sp = traj.evaluate(t_ns + h_ns);
  const KinematicState sm = traj.evaluate(t_ns - h_ns);
  const Eigen::Vector3d v_fd = (sp.p_world - sm.p_world) / (2.0 * h);
  const Eigen::Vector3d a_fd = (sp.p_world - 2.0 * s.p_world + sm.p_world) / (h * h);
  const Eigen::Vector3d w_fd = rotation_difference(sm.q_world_body, sp.q_world_body) / (2.0 * h);
  // Second difference of rotations: log(R(t)^T R(t+h)) - log(R(t-h)^T R(t)) = alpha h^2 + O(h^3).
  const Eigen::Vector3d alpha_fd = (rotation_difference(s.q_world_body, sp.q_world_body) -
                                    rotation_difference(sm.q_world_body, s.q_world_body)) /
                                   (h * h);
  const Eigen::Vector3d alpha_from_w = (sp.omega_body - sm.omega_body) / (2.0 * h);
  EXPECT_LT((s.v_world - v_fd).norm(), tol * (1.0 + v_fd.norm())) << "t=" << t_ns;
  EXPECT_LT((s.a_world - a_fd).norm(), tol * (1.0 + a_fd.norm())) << "t=" << t_ns;
  EXPECT_LT((s.omega_body - w_fd).norm(), tol * (1.0 + w_fd.norm())) << "t=" << t_ns;
  EXPECT_LT((s.alpha_body - alpha_fd).norm(), tol * (1.0 + alpha_fd.norm())) << "t=" << t_ns;
  EXPECT_LT((s.alpha_body - alpha_from_w).norm(), tol * (1.0 + alpha_from_w.norm()))
      << "t=" << t_ns;
}

TEST(Trajectory, DerivativesMatchFiniteDifferences) {
  const StampNs dt_ns = 100 * kMs;
  const ControlPoses c = random_control_poses(12, 7);
  const Trajectory traj = Trajectory::from_control_poses(0, dt_ns, c.rotations, c.positions);
  EXPECT_EQ(traj.start_ns(), dt_ns);
  EXPECT_EQ(traj.end_ns(), 10 * dt_ns);
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<StampNs> pick(traj.start_ns() + kMs, traj.end_ns() - kMs);
  for (int k = 0; k < 200; ++k) {
    expect_derivatives_match(traj, pick(rng), 100'000, 2e-5);  // h = 0.1 ms
  }
}

TEST(Trajectory, DerivativesAtEpochScaleStampsMatchZeroBasedOnes) {
  const StampNs dt_ns = 50 * kMs;
  const StampNs epoch_ns = 1'400'000'000'123'456'789;
  const ControlPoses c = random_control_poses(10, 11);
  const Trajectory zero = Trajectory::from_control_poses(0, dt_ns, c.rotations, c.positions);
  const Trajectory epoch = zero.shifted(epoch_ns);
  EXPECT_EQ(epoch.start_ns(), zero.start_ns() + epoch_ns);
  for (StampNs t = zero.start_ns(); t <= zero.end_ns(); t += 7'777'777) {
    const KinematicState a = zero.evaluate(t);
    const KinematicState b = epoch.evaluate(t + epoch_ns);
    EXPECT_EQ(b.stamp_ns, t + epoch_ns);
    EXPECT_LT((a.p_world - b.p_world).norm(), 1e-12);
    EXPECT_LT((a.omega_body - b.omega_body).norm(), 1e-9);
    EXPECT_LT((a.a_world - b.a_world).norm(), 1e-9);
  }
  expect_derivatives_match(epoch, epoch_ns + 123 * kMs, 100'000, 2e-5);
}

TEST(Trajectory, EvaluateClampsToValidRange) {
  const ControlPoses c = random_control_poses(8, 5);
  const Trajectory traj = Trajectory::from_control_poses(0, 100 * kMs, c.rotations, c.positions);
  const KinematicState before = traj.evaluate(traj.start_ns() - 5 * kMs * 1000);
  const KinematicState start = traj.evaluate(traj.start_ns());
  const KinematicState after = traj.evaluate(traj.end_ns() + 5 * kMs * 1000);
  const KinematicState end = traj.evaluate(traj.end_ns());
  EXPECT_EQ(before.stamp_ns, traj.start_ns());
  EXPECT_EQ(after.stamp_ns, traj.end_ns());
  EXPECT_LT((before.p_world - start.p_world).norm(), 1e-15);
  EXPECT_LT((after.p_world - end.p_world).norm(), 1e-15);
  // The end of the last segment equals the B-spline value (p_{n-3} + 4 p_{n-2} + p_{n-1}) / 6.
  const std::size_t n = c.positions.size();
  const Eigen::Vector3d expected =
      (c.positions[n - 3] + 4.0 * c.positions[n - 2] + c.positions[n - 1]) / 6.0;
  EXPECT_LT((end.p_world - expected).norm(), 1e-12);
}

TEST(Trajectory, ConstantVelocityAndConstantRateAreReproducedExactly) {
  const StampNs dt_ns = 80 * kMs;
  const double dt = to_seconds(dt_ns);
  const Eigen::Vector3d p0(1.0, -2.0, 0.5);
  const Eigen::Vector3d v(2.0, 0.5, -0.25);
  const Eigen::Vector3d axis = Eigen::Vector3d(1.0, 2.0, -0.5).normalized();
  const double rate = 1.3;  // [rad/s]
  const Eigen::Quaterniond q0 = exp_quat(Eigen::Vector3d(0.3, -0.2, 1.0));
  std::vector<Eigen::Quaterniond> rotations;
  std::vector<Eigen::Vector3d> positions;
  for (int i = 0; i < 20; ++i) {
    positions.push_back(p0 + v * (i * dt));
    rotations.push_back(q0 * exp_quat(axis * (rate * i * dt)));
  }
  const Trajectory traj = Trajectory::from_control_poses(0, dt_ns, rotations, positions);
  for (StampNs t = traj.start_ns(); t <= traj.end_ns(); t += 13 * kMs) {
    const KinematicState s = traj.evaluate(t);
    const double ts = to_seconds(t);
    EXPECT_LT((s.v_world - v).norm(), 1e-12);
    EXPECT_LT(s.a_world.norm(), 1e-10);
    EXPECT_LT((s.p_world - (p0 + v * ts)).norm(), 1e-12);
    EXPECT_LT((s.omega_body - rate * axis).norm(), 1e-12);
    EXPECT_LT(s.alpha_body.norm(), 1e-10);
    EXPECT_LT(log_quat(s.q_world_body.conjugate() * (q0 * exp_quat(axis * rate * ts))).norm(),
              1e-12);
  }
}

TEST(Trajectory, HemisphereFlipsDoNotChangeTheMotion) {
  ControlPoses c = random_control_poses(10, 21);
  const Trajectory a = Trajectory::from_control_poses(0, 100 * kMs, c.rotations, c.positions);
  for (auto& q : c.rotations) q.coeffs() = -q.coeffs();
  const Trajectory b = Trajectory::from_control_poses(0, 100 * kMs, c.rotations, c.positions);
  for (StampNs t = a.start_ns(); t <= a.end_ns(); t += 31 * kMs) {
    const KinematicState sa = a.evaluate(t);
    const KinematicState sb = b.evaluate(t);
    EXPECT_LT(log_quat(sa.q_world_body.conjugate() * sb.q_world_body).norm(), 1e-12);
    EXPECT_LT((sa.omega_body - sb.omega_body).norm(), 1e-12);
  }
}

TEST(Trajectory, BadInputDoesNotCrash) {
  const Trajectory empty;
  EXPECT_FALSE(empty.valid());
  EXPECT_EQ(empty.evaluate(5).p_world, Eigen::Vector3d::Zero());
  const Trajectory two = Trajectory::from_control_poses(
      0, 0, {Eigen::Quaterniond::Identity(), Eigen::Quaterniond::Identity()},
      {Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), Eigen::Vector3d::Ones()});
  EXPECT_TRUE(two.valid());
  EXPECT_TRUE(two.evaluate(1).p_world.allFinite());
  EXPECT_TRUE(Trajectory::fit({}, 10).evaluate(0).p_world.isZero());
  const StampedPose one{42 * kMs, Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 3)};
  const Trajectory single = Trajectory::fit(std::span<const StampedPose>(&one, 1), 10 * kMs);
  EXPECT_EQ(single.start_ns(), one.stamp_ns);
  EXPECT_LT((single.evaluate(one.stamp_ns).p_world - one.p).norm(), 1e-12);
}

/// A smooth reference motion for fit(): p(t) = A sin(w t + phi) per axis, R = exp(phi(t)).
struct SmoothMotion {
  Eigen::Vector3d amplitude{1.0, 0.6, 0.3};
  Eigen::Vector3d omega{1.3, 0.9, 2.1};  ///< [rad/s]
  StampedPose at(StampNs t_ns) const {
    const double t = to_seconds(t_ns - kEpochNs);
    StampedPose p;
    p.stamp_ns = t_ns;
    for (int i = 0; i < 3; ++i) p.p[i] = amplitude[i] * std::sin(omega[i] * t + i);
    p.q = exp_quat(Eigen::Vector3d(0.5 * std::sin(0.7 * t), 0.3 * std::cos(1.1 * t), 0.8 * t));
    return p;
  }
  /// Bound on |p''| [m/s^2].
  double max_accel() const { return amplitude.cwiseProduct(omega.cwiseProduct(omega)).norm(); }
  static constexpr StampNs kEpochNs = 1'400'000'000'000'000'000;
};

TEST(Trajectory, FitStaysCloseToSmoothSamples) {
  const SmoothMotion motion;
  std::vector<StampedPose> samples;
  // 100 Hz samples over 10 s with a little jitter, on an epoch-scale clock.
  for (StampNs t = 0; t <= 10'000 * kMs; t += 10 * kMs) {
    samples.push_back(motion.at(SmoothMotion::kEpochNs + t + (t % 3) * 1000));
  }
  const StampNs dt_ns = 50 * kMs;
  const Trajectory traj = Trajectory::fit(samples, dt_ns);
  EXPECT_EQ(traj.start_ns(), samples.front().stamp_ns);
  EXPECT_GE(traj.end_ns(), samples.back().stamp_ns);
  EXPECT_LT(traj.end_ns(), samples.back().stamp_ns + dt_ns);
  // Using samples as control points smooths by (c_{i-1} + 4 c_i + c_{i+1}) / 6: the error is
  // about dt^2 / 6 |p''| (plus the linear-interpolation error of resampling, dt_s^2/8 |p''|).
  const double dt = to_seconds(dt_ns);
  const double tol_p = 1.5 * (dt * dt / 6.0) * motion.max_accel();
  double max_p = 0.0;
  double max_r = 0.0;
  for (const StampedPose& s : samples) {
    const KinematicState k = traj.evaluate(s.stamp_ns);
    max_p = std::max(max_p, (k.p_world - s.p).norm());
    max_r = std::max(max_r, log_quat(k.q_world_body.conjugate() * s.q).norm());
  }
  std::printf("fit: max position error %.3g m (tolerance %.3g), max rotation error %.3g rad\n",
              max_p, tol_p, max_r);
  EXPECT_LT(max_p, tol_p);
  EXPECT_LT(max_r, 2e-3);
}

TEST(Trajectory, WithRestIsAtRestThenJoinsSmoothly) {
  const ControlPoses c = random_control_poses(12, 99);
  const StampNs dt_ns = 100 * kMs;
  // Start at rest as make_motion's motions do: the first three control poses coincide.
  ControlPoses d = c;
  d.rotations[1] = d.rotations[2] = d.rotations[0];
  d.positions[1] = d.positions[2] = d.positions[0];
  const Trajectory motion = Trajectory::from_control_poses(0, dt_ns, d.rotations, d.positions);
  const Trajectory rest = motion.with_rest(1.05);
  EXPECT_EQ(rest.start_ns(), motion.start_ns());
  const StampNs rest_end = rest.start_ns() + 1100 * kMs;  // rounded up to whole knots
  for (StampNs t = rest.start_ns(); t <= rest_end; t += 10 * kMs) {
    const KinematicState s = rest.evaluate(t);
    EXPECT_LT(s.v_world.norm(), 1e-12);
    EXPECT_LT(s.a_world.norm(), 1e-12);
    EXPECT_LT(s.omega_body.norm(), 1e-12);
    EXPECT_LT(s.alpha_body.norm(), 1e-12);
    EXPECT_LT((s.p_world - motion.evaluate(motion.start_ns()).p_world).norm(), 1e-12);
  }
  // This motion's own first three control poses coincide too, so it starts moving two knots later.
  EXPECT_GT(rest.evaluate(rest_end + 2 * dt_ns + 50 * kMs).v_world.norm(), 1e-3);
  // The original motion is reproduced exactly after (rest + 2) knots.
  const StampNs delay = rest_end - rest.start_ns() + 2 * dt_ns;
  for (StampNs t = motion.start_ns(); t <= motion.end_ns(); t += 37 * kMs) {
    const KinematicState a = motion.evaluate(t);
    const KinematicState b = rest.evaluate(t + delay);
    EXPECT_LT((a.p_world - b.p_world).norm(), 1e-12);
    EXPECT_LT((a.a_world - b.a_world).norm(), 1e-9);
    EXPECT_LT((a.alpha_body - b.alpha_body).norm(), 1e-9);
  }
  EXPECT_EQ(rest.end_ns(), motion.end_ns() + delay);
  // Continuity across the join (C2): values 1 ns before and after each knot agree (up to the
  // jerk of these random control poses, ~1e3 m/s^3, times 2 ns).
  for (StampNs knot = rest_end - dt_ns; knot <= rest_end + 3 * dt_ns; knot += dt_ns) {
    const KinematicState l = rest.evaluate(knot - 1);
    const KinematicState r = rest.evaluate(knot + 1);
    EXPECT_LT((l.v_world - r.v_world).norm(), 1e-6);
    EXPECT_LT((l.a_world - r.a_world).norm(), 2e-5);
    EXPECT_LT((l.omega_body - r.omega_body).norm(), 1e-6);
    EXPECT_LT((l.alpha_body - r.alpha_body).norm(), 2e-5);
  }
}

TEST(Trajectory, TransformedMapsPosesAndKeepsBodyRates) {
  const ControlPoses c = random_control_poses(9, 4);
  const Trajectory a = Trajectory::from_control_poses(0, 100 * kMs, c.rotations, c.positions);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = math::exp_so3(Eigen::Vector3d(0.2, -0.7, 1.9));
  T.translation() = Eigen::Vector3d(10.0, -3.0, 2.0);
  const Trajectory b = a.transformed(T);
  for (StampNs t = a.start_ns(); t <= a.end_ns(); t += 41 * kMs) {
    const KinematicState sa = a.evaluate(t);
    const KinematicState sb = b.evaluate(t);
    EXPECT_LT((T * sa.p_world - sb.p_world).norm(), 1e-12);
    EXPECT_LT((T.linear() * sa.v_world - sb.v_world).norm(), 1e-12);
    EXPECT_LT((sa.omega_body - sb.omega_body).norm(), 1e-12);
    EXPECT_LT(
        log_quat((Eigen::Quaterniond(T.linear()) * sa.q_world_body).conjugate() * sb.q_world_body)
            .norm(),
        1e-12);
  }
}

TEST(MotionKind, NamesRoundTrip) {
  for (MotionKind k : {MotionKind::kDrive, MotionKind::kWalk, MotionKind::kHandheld}) {
    MotionKind parsed = MotionKind::kDrive;
    ASSERT_TRUE(parse_motion_kind(motion_kind_name(k), parsed));
    EXPECT_EQ(parsed, k);
  }
  MotionKind unused = MotionKind::kWalk;
  EXPECT_FALSE(parse_motion_kind("fly", unused));
  EXPECT_EQ(unused, MotionKind::kWalk);
}

/// Peaks and bounds of a motion sampled every 10 ms.
struct MotionStats {
  Eigen::Vector3d min_p = Eigen::Vector3d::Constant(1e9);
  Eigen::Vector3d max_p = Eigen::Vector3d::Constant(-1e9);
  double max_speed = 0.0;
  double max_omega = 0.0;
  double max_accel = 0.0;
  double max_horizontal_accel = 0.0;
  double max_tilt_rad = 0.0;  ///< angle between body z and world z
  double max_yaw_rate = 0.0;
  double max_jump_p = 0.0;  ///< largest position change in 10 ms (smoothness)
};

MotionStats motion_stats(const Trajectory& traj) {
  MotionStats s;
  Eigen::Vector3d prev = traj.evaluate(traj.start_ns()).p_world;
  for (StampNs t = traj.start_ns(); t <= traj.end_ns(); t += 10 * kMs) {
    const KinematicState k = traj.evaluate(t);
    s.min_p = s.min_p.cwiseMin(k.p_world);
    s.max_p = s.max_p.cwiseMax(k.p_world);
    s.max_speed = std::max(s.max_speed, k.v_world.norm());
    s.max_omega = std::max(s.max_omega, k.omega_body.norm());
    s.max_accel = std::max(s.max_accel, k.a_world.norm());
    s.max_horizontal_accel = std::max(s.max_horizontal_accel, k.a_world.head<2>().norm());
    const Eigen::Vector3d z_body = k.q_world_body * Eigen::Vector3d::UnitZ();
    s.max_tilt_rad = std::max(s.max_tilt_rad, std::acos(std::clamp(z_body.z(), -1.0, 1.0)));
    s.max_yaw_rate = std::max(s.max_yaw_rate, std::abs((k.q_world_body * k.omega_body).z()));
    s.max_jump_p = std::max(s.max_jump_p, (k.p_world - prev).norm());
    prev = k.p_world;
  }
  return s;
}

void expect_starts_at_origin(const Trajectory& traj) {
  const KinematicState s = traj.evaluate(traj.start_ns());
  EXPECT_EQ(traj.start_ns(), 0);
  EXPECT_LT(s.p_world.norm(), 1e-9);
  EXPECT_LT(log_quat(s.q_world_body).norm(), 1e-9);
  // make_motion's motions start exactly at rest, so with_rest joins them seamlessly.
  EXPECT_LT(s.v_world.norm(), 1e-12);
  EXPECT_LT(s.a_world.norm(), 1e-9);
  EXPECT_LT(s.omega_body.norm(), 1e-12);
  // ... and then move off smoothly within the first second.
  EXPECT_GT(traj.evaluate(traj.start_ns() + kNsPerSecond).v_world.norm(), 1e-3);
}

TEST(MakeMotion, HandheldPeaksAndRoomBounds) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Trajectory traj = make_motion({MotionKind::kHandheld, seed, 60.0});
    EXPECT_NEAR(traj.duration_s(), 60.0, 1e-9);
    expect_starts_at_origin(traj);
    const MotionStats s = motion_stats(traj);
    std::printf(
        "handheld seed %llu: peak |omega| %.2f rad/s, peak |a| %.2f m/s^2, box [%.2f %.2f] x "
        "[%.2f %.2f] x [%.2f %.2f] m\n",
        static_cast<unsigned long long>(seed), s.max_omega, s.max_accel, s.min_p.x(), s.max_p.x(),
        s.min_p.y(), s.max_p.y(), s.min_p.z(), s.max_p.z());
    EXPECT_GE(s.max_omega, 3.0);
    EXPECT_GE(s.max_accel, 10.0);
    EXPECT_LE(s.max_p.x(), 2.0);
    EXPECT_GE(s.min_p.x(), -2.0);
    EXPECT_LE(s.max_p.y(), 1.5);
    EXPECT_GE(s.min_p.y(), -1.5);
    EXPECT_LE(s.max_p.z(), 0.75);
    EXPECT_GE(s.min_p.z(), -0.75);
  }
  // The peaks are reached early too, not only in long runs.
  const MotionStats short_run = motion_stats(make_motion({MotionKind::kHandheld, 5, 15.0}));
  EXPECT_GE(short_run.max_omega, 3.0);
  EXPECT_GE(short_run.max_accel, 10.0);
}

TEST(MakeMotion, DriveStaysOnFlatGridWithCarDynamics) {
  for (std::uint64_t seed : {1u, 2u, 3u, 4u}) {
    const Trajectory traj = make_motion({MotionKind::kDrive, seed, 60.0});
    expect_starts_at_origin(traj);
    const MotionStats s = motion_stats(traj);
    std::printf(
        "drive seed %llu: speed %.2f m/s, |a_h| %.2f m/s^2, yaw rate %.2f rad/s, tilt %.2f deg, "
        "z [%.4f %.4f] m, x [%.1f %.1f] y [%.1f %.1f] m\n",
        static_cast<unsigned long long>(seed), s.max_speed, s.max_horizontal_accel, s.max_yaw_rate,
        s.max_tilt_rad * 180.0 / M_PI, s.min_p.z(), s.max_p.z(), s.min_p.x(), s.max_p.x(),
        s.min_p.y(), s.max_p.y());
    EXPECT_LE(s.max_speed, 12.3);
    EXPECT_GE(s.max_speed, 6.0);
    EXPECT_LE(s.max_horizontal_accel, 3.0);
    EXPECT_LE(s.max_yaw_rate, 0.5);
    EXPECT_GE(s.max_tilt_rad, 0.2 * M_PI / 180.0);
    EXPECT_LE(s.max_tilt_rad, 2.0 * M_PI / 180.0);
    EXPECT_LT(std::max(std::abs(s.min_p.z()), std::abs(s.max_p.z())), 0.02);
    // The route never comes back on itself: x never decreases by more than the body sway.
    double max_x = -1e9;
    for (StampNs t = traj.start_ns(); t <= traj.end_ns(); t += 100 * kMs) {
      const double x = traj.evaluate(t).p_world.x();
      max_x = std::max(max_x, x);
      EXPECT_GT(x, max_x - 0.1);
    }
  }
  // A drive long enough to turn: heading changes by 90 degrees at least once in 60 s.
  const Trajectory traj = make_motion({MotionKind::kDrive, 1, 60.0});
  double max_heading_change = 0.0;
  for (StampNs t = traj.start_ns(); t <= traj.end_ns(); t += 100 * kMs) {
    const Eigen::Vector3d fwd = traj.evaluate(t).q_world_body * Eigen::Vector3d::UnitX();
    max_heading_change = std::max(max_heading_change, std::abs(std::atan2(fwd.y(), fwd.x())));
  }
  EXPECT_NEAR(max_heading_change, M_PI / 2.0, 0.05);
}

TEST(MakeMotion, WalkStaysInAreaWithHeadBob) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Trajectory traj = make_motion({MotionKind::kWalk, seed, 60.0});
    expect_starts_at_origin(traj);
    const MotionStats s = motion_stats(traj);
    std::printf("walk seed %llu: speed %.2f m/s, box [%.2f %.2f] x [%.2f %.2f] x [%.3f %.3f] m\n",
                static_cast<unsigned long long>(seed), s.max_speed, s.min_p.x(), s.max_p.x(),
                s.min_p.y(), s.max_p.y(), s.min_p.z(), s.max_p.z());
    EXPECT_LE(s.max_p.x() - s.min_p.x(), 21.0);
    EXPECT_LE(s.max_p.y() - s.min_p.y(), 9.0);
    EXPECT_LE(s.max_speed, 1.8);
    // Head bob: a few centimetres of vertical motion.
    EXPECT_GT(s.max_p.z() - s.min_p.z(), 0.02);
    EXPECT_LT(s.max_p.z() - s.min_p.z(), 0.1);
    // Mean walking speed over the last 50 s is about 1.4 m/s.
    double distance = 0.0;
    Eigen::Vector3d prev = traj.evaluate(10 * kNsPerSecond).p_world;
    for (StampNs t = 10 * kNsPerSecond; t <= traj.end_ns(); t += 50 * kMs) {
      const Eigen::Vector3d p = traj.evaluate(t).p_world;
      distance += (p - prev).head<2>().norm();
      prev = p;
    }
    EXPECT_NEAR(distance / 50.0, 1.4, 0.15);
  }
}

TEST(MakeMotion, DeterministicPerSeed) {
  for (MotionKind kind : {MotionKind::kDrive, MotionKind::kWalk, MotionKind::kHandheld}) {
    const Trajectory a = make_motion({kind, 17, 20.0});
    const Trajectory b = make_motion({kind, 17, 20.0});
    const Trajectory c = make_motion({kind, 18, 20.0});
    double same = 0.0;
    double different = 0.0;
    for (StampNs t = a.start_ns(); t <= a.end_ns(); t += 100 * kMs) {
      same = std::max(same, (a.evaluate(t).p_world - b.evaluate(t).p_world).norm());
      different = std::max(different, (a.evaluate(t).p_world - c.evaluate(t).p_world).norm());
    }
    EXPECT_EQ(same, 0.0) << motion_kind_name(kind);
    EXPECT_GT(different, 0.1) << motion_kind_name(kind);
  }
}

TEST(MakeMotion, SmoothEverywhere) {
  // Bounded jerk and angular acceleration: no kinks anywhere, including the start and the join
  // after with_rest (a kink would show as a jerk of order v / dt^2, thousands of m/s^3). The
  // handheld bounds sit above its fastest components (0.035 m at ~2.9 Hz: ~1000 m/s^3 at most
  // summed over axes and terms; 0.05 rad at ~3.7 Hz: ~30 rad/s^2 per term).
  for (MotionKind kind : {MotionKind::kDrive, MotionKind::kWalk, MotionKind::kHandheld}) {
    const Trajectory traj = make_motion({kind, 3, 30.0}).with_rest(1.0);
    double max_jerk = 0.0;
    double max_alpha = 0.0;
    KinematicState prev = traj.evaluate(traj.start_ns());
    for (StampNs t = traj.start_ns() + 5 * kMs; t <= traj.end_ns(); t += 5 * kMs) {
      const KinematicState k = traj.evaluate(t);
      max_jerk = std::max(max_jerk, (k.a_world - prev.a_world).norm() / 5e-3);
      max_alpha = std::max(max_alpha, k.alpha_body.norm());
      prev = k;
    }
    std::printf("%s: max jerk %.1f m/s^3, max alpha %.1f rad/s^2\n",
                std::string(motion_kind_name(kind)).c_str(), max_jerk, max_alpha);
    const bool handheld = kind == MotionKind::kHandheld;
    EXPECT_LT(max_jerk, handheld ? 1000.0 : 60.0);
    EXPECT_LT(max_alpha, handheld ? 120.0 : 5.0);
  }
}

}  // namespace
}  // namespace liod::sim
