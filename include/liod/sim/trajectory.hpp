#pragma once
/// @file trajectory.hpp
/// Smooth ground-truth motion: a uniform cumulative cubic B-spline on SO(3) x R^3, so position,
/// velocity, acceleration, orientation and angular rate are exactly consistent with each other
/// (C2 in position, C2 in rotation), which is what a simulated IMU needs.
/// Reference: Sommer et al., "Efficient Derivative Computation for Cumulative B-Splines on Lie
/// Groups", CVPR 2020 (arXiv 1911.08860).

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "liod/core/pose.hpp"
#include "liod/core/stamp.hpp"

namespace liod::sim {

/// Kinematics of the body (IMU) frame in the world frame at one instant.
struct KinematicState {
  StampNs stamp_ns = 0;
  Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();      ///< [m]
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();      ///< [m/s]
  Eigen::Vector3d a_world = Eigen::Vector3d::Zero();      ///< [m/s^2], kinematic (no gravity)
  Eigen::Vector3d omega_body = Eigen::Vector3d::Zero();   ///< angular rate in the body frame [rad/s]
  Eigen::Vector3d alpha_body = Eigen::Vector3d::Zero();   ///< angular acceleration, body [rad/s^2]

  StampedPose pose() const { return StampedPose{stamp_ns, q_world_body, p_world}; }
};

class Trajectory {
 public:
  Trajectory() = default;

  /// Spline through uniformly spaced control poses: control pose i sits at knot t0 + i*dt. The
  /// valid time range is [t0 + dt, t0 + (n-2) dt] (a cubic B-spline needs 4 control points per
  /// segment). Rotations of neighbouring control poses must differ by less than pi.
  static Trajectory from_control_poses(StampNs t0_ns, StampNs dt_ns,
                                       std::vector<Eigen::Quaterniond> rotations,
                                       std::vector<Eigen::Vector3d> positions);

  /// Smooth spline approximating sampled poses (real ground truth from TUM/KITTI/EuRoC files),
  /// with knots every dt_ns over the samples' time span. The samples are resampled to the knot
  /// grid (slerp/linear) and used as control poses, which low-pass filters measurement noise;
  /// the result is the ground truth from then on. Needs at least two samples.
  static Trajectory fit(std::span<const StampedPose> samples, StampNs dt_ns);

  /// The same motion preceded by rest_s seconds at rest at its first pose; time shifts so the
  /// rest starts at the old start time.
  Trajectory with_rest(double rest_s) const;

  /// The same motion with every pose transformed: p' = T * p (world frame change).
  Trajectory transformed(const Eigen::Isometry3d& T_new_old) const;

  StampNs start_ns() const;
  StampNs end_ns() const;
  double duration_s() const;

  /// Kinematics at t (clamped to [start_ns(), end_ns()]).
  KinematicState evaluate(StampNs t_ns) const;

 private:
  StampNs t0_ns_ = 0;
  StampNs dt_ns_ = 1;
  std::vector<Eigen::Quaterniond> rotations_;
  std::vector<Eigen::Vector3d> positions_;
};

enum class MotionKind { kDrive, kWalk, kHandheld };

bool parse_motion_kind(std::string_view name, MotionKind& out);
std::string_view motion_kind_name(MotionKind kind);

struct MotionConfig {
  MotionKind kind = MotionKind::kDrive;
  std::uint64_t seed = 1;
  double duration_s = 60.0;  ///< length of the motion (without the rest period) [s]
};

/// Procedural motions, all starting at the world origin with heading +x and the body z axis up:
///  - drive: a car (sensor ~1.8 m above ground) on a street grid, straight runs with 90 degree
///    turns, speed profile with accelerations up to ~2 m/s^2, top speed ~12 m/s, slight
///    pitch/roll from braking, accelerating and cornering;
///  - walk: a person carrying the sensor at ~1.5 m, ~1.4 m/s, with head bob (vertical ~2 Hz,
///    lateral sway ~1 Hz) and slow heading changes, inside an area of about 20 x 8 m;
///  - handheld: aggressive hand-held motion inside a 6 x 5 x 3 m room: angular-rate peaks of at
///    least 3 rad/s and acceleration peaks of at least 10 m/s^2.
Trajectory make_motion(const MotionConfig& config);

}  // namespace liod::sim
