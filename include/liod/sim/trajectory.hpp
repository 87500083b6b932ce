#pragma once
/// @file trajectory.hpp
/// Smooth ground-truth motion: a uniform cumulative cubic B-spline on SO(3) x R^3, so position,
/// velocity, acceleration, orientation and angular rate are exactly consistent with each other
/// (C2 in position, C2 in rotation), which is what a simulated IMU needs.
/// Reference: Sommer et al., "Efficient Derivative Computation for Cumulative B-Splines on Lie
/// Groups", CVPR 2020 (arXiv 1911.08860).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "liod/types/pose.hpp"
#include "liod/types/stamp.hpp"

namespace liod::sim {

/// Kinematics of the body (IMU) frame in the world frame at one instant.
struct KinematicState {
  StampNs stamp_ns = 0;
  Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();     ///< [m]
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();     ///< [m/s]
  Eigen::Vector3d a_world = Eigen::Vector3d::Zero();     ///< [m/s^2], kinematic (no gravity)
  Eigen::Vector3d omega_body = Eigen::Vector3d::Zero();  ///< angular rate in the body frame [rad/s]
  Eigen::Vector3d alpha_body = Eigen::Vector3d::Zero();  ///< angular acceleration, body [rad/s^2]

  StampedPose pose() const { return StampedPose{stamp_ns, q_world_body, p_world}; }
};

class Trajectory {
 public:
  Trajectory() = default;

  /// Spline through uniformly spaced control poses: control pose i sits at knot t0 + i*dt. The
  /// valid time range is [t0 + dt, t0 + (n-2) dt] (a cubic B-spline needs 4 control points per
  /// segment). Rotations of neighbouring control poses must differ by less than pi; quaternions
  /// are normalised and flipped into the hemisphere of their predecessor. Bad input does not
  /// crash: the longer list is truncated to the shorter, fewer than 4 poses are padded by
  /// repeating the last one, dt_ns < 1 is taken as 1; no poses gives an invalid (empty) spline.
  static Trajectory from_control_poses(StampNs t0_ns, StampNs dt_ns,
                                       std::vector<Eigen::Quaterniond> rotations,
                                       std::vector<Eigen::Vector3d> positions);

  /// Smooth spline approximating sampled poses (real ground truth from TUM/KITTI/EuRoC files),
  /// with knots every dt_ns over the samples' time span. The samples are resampled to the knot
  /// grid (slerp/linear) and used as control poses, which low-pass filters measurement noise;
  /// the result is the ground truth from then on. The valid range starts at the first sample and
  /// ends at or after the last; knots outside the samples' span extrapolate along the geodesic
  /// through the end pose and the pose one knot inside it. Needs at least two samples (one gives
  /// a spline at rest at that pose, none an empty one); unsorted samples are sorted by stamp.
  static Trajectory fit(std::span<const StampedPose> samples, StampNs dt_ns);

  /// The same motion preceded by rest_s seconds at rest at its first pose; time shifts so the
  /// rest starts at the old start time. Implemented by prepending ceil(rest_s / dt) + 2 copies of
  /// the first control pose: the spline is exactly at rest (zero v, a, omega, alpha) for
  /// ceil(rest_s / dt) knots, then blends C2-smoothly into the original motion within two knots;
  /// from the old start pose on, the original motion is reproduced exactly, delayed by
  /// (ceil(rest_s / dt) + 2) knots. The rest pose is the first control pose, which equals the
  /// first pose when the motion starts at rest (as make_motion's do). rest_s <= 0: unchanged.
  Trajectory with_rest(double rest_s) const;

  /// The same motion with every pose transformed: p' = T * p (world frame change). Exact: the
  /// spline is left-invariant, so body-frame rates are unchanged.
  Trajectory transformed(const Eigen::Isometry3d& T_new_old) const;

  /// The same motion with every time shifted by offset_ns (e.g. onto an epoch-scale clock).
  Trajectory shifted(StampNs offset_ns) const;

  StampNs start_ns() const;
  StampNs end_ns() const;
  double duration_s() const;

  /// Knot spacing [ns].
  StampNs knot_spacing_ns() const { return dt_ns_; }
  /// True when the spline has at least one segment (default-constructed ones have none).
  bool valid() const { return rotations_.size() >= kOrder; }

  /// Kinematics at t (clamped to [start_ns(), end_ns()]). Velocity, acceleration, angular rate
  /// and angular acceleration are the spline's analytic derivatives (Sommer et al. 2020, Sec. 4;
  /// Kim et al. 1995). A default-constructed trajectory returns identity at rest at t_ns.
  /// Thread-safe (const, no caches).
  KinematicState evaluate(StampNs t_ns) const;

 private:
  static constexpr std::size_t kOrder = 4;  ///< cubic: 4 control points per segment

  StampNs t0_ns_ = 0;
  StampNs dt_ns_ = 1;
  std::vector<Eigen::Quaterniond> rotations_;
  std::vector<Eigen::Vector3d> positions_;
  /// rotation_deltas_[j] = log(R_{j-1}^T R_j) for j >= 1 (entry 0 unused) [rad].
  std::vector<Eigen::Vector3d> rotation_deltas_;
};

enum class MotionKind { kDrive, kWalk, kHandheld, kHighway };

bool parse_motion_kind(std::string_view name, MotionKind& out);
std::string_view motion_kind_name(MotionKind kind);

struct MotionConfig {
  MotionKind kind = MotionKind::kDrive;
  std::uint64_t seed = 1;
  double duration_s = 60.0;  ///< length of the motion (without the rest period) [s]
  /// Cruise speed [m/s]: drive's top speed on the straights (it still slows for the turns and
  /// reaches it only where the run is long enough), highway's cruise speed, walk's mean speed.
  /// 0 (or not finite): the kind's default (drive 9-12, highway 27, walk 1.3-1.5). Handheld
  /// ignores it.
  double speed_mps = 0.0;
};

/// Procedural motions, all starting at the world origin with heading +x and the body z axis up:
///  - drive: a car (sensor ~1.8 m above ground) on a street grid, straight runs with 90 degree
///    turns, speed profile with accelerations up to ~2 m/s^2, top speed ~12 m/s, slight
///    pitch/roll from braking, accelerating and cornering;
///  - walk: a person carrying the sensor at ~1.5 m, ~1.4 m/s, with head bob (vertical ~2 Hz,
///    lateral sway ~1 Hz) and slow heading changes, inside an area of about 20 x 8 m;
///  - handheld: aggressive hand-held motion inside a 6 x 5 x 3 m room: angular-rate peaks of at
///    least 3 rad/s and acceleration peaks of at least 10 m/s^2;
///  - highway: accelerates from rest (peak 2.5 m/s^2) to the cruise speed, then cruises on long
///    straights (200-600 m) and gentle curves (3-10 degrees over 250-500 m), body motion as drive.
/// Details: the drive's heading is always +x or +-y (each turn to +-y is followed by one back to
/// +x), so the route never crosses itself; its sensor z stays within a few mm of 0 (ground is
/// 1.8 m below). The walk loops over a closed course through the origin (y on one side of it).
/// The handheld motion stays in a 4 x 3 x 1.5 m box centred on the origin. Every motion starts
/// at t = 0 ns exactly at rest at the identity pose and moves off smoothly (fade-in), so
/// with_rest() joins it seamlessly. Knots every 50 ms (25 ms for handheld). Same config, same
/// trajectory. A non-positive or non-finite duration is taken as 1 s.
Trajectory make_motion(const MotionConfig& config);

}  // namespace liod::sim
