#pragma once
/// @file frames.hpp
/// The robot's frames as liod publishes them (REP-103 / REP-105): the IMU's mounting on the base
/// (config frames.imu_in_base), the transforms of /tf_static (base -> IMU, base -> LiDAR) and the
/// bounded trajectory of nav_msgs/Path. Pure (no DDS); odometry_message.hpp has the odometry's
/// own frames (BaseExtrinsic, OdomOrigin).
///
/// Conventions: T_a_b maps points from frame b into frame a (p_a = R_a_b p_b + t_a_b), so T_a_b is
/// also the pose of frame b in frame a, which is what a tf a -> b (parent a, child b) carries.
/// The LiDAR's extrinsic mapping.extrinsic_T / extrinsic_R is T_imu_lidar (FAST-LIO2's "LiDAR in
/// the IMU frame"); the IMU frame is liod's, after imu.rotation.
/// Thread-safety: plain values and functions; PathHistory is a value owned by one thread.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <span>
#include <vector>

#include "liod/publish/odometry_message.hpp"
#include "liod/types/pose.hpp"

namespace liod::publish {

/// A rigid transform T_a_b (see the file comment).
struct RigidTransform {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_m = Eigen::Vector3d::Zero();

  /// T_a_b T_b_c = T_a_c.
  [[nodiscard]] RigidTransform operator*(const RigidTransform& o) const {
    return {R * o.R, R * o.t_m + t_m};
  }
  [[nodiscard]] RigidTransform inverse() const { return {R.transpose(), -(R.transpose() * t_m)}; }
  [[nodiscard]] Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return R * p + t_m; }
};

/// T_imu_base for the odometry (BaseExtrinsic) from the mounting T_base_imu.
BaseExtrinsic base_extrinsic(const RigidTransform& T_base_imu);

/// The transforms /tf_static carries: base -> IMU (the mounting) and base -> LiDAR
/// (T_base_lidar = T_base_imu T_imu_lidar).
struct StaticFrames {
  RigidTransform T_base_imu;
  RigidTransform T_base_lidar;
};
StaticFrames static_frames(const RigidTransform& T_base_imu, const RigidTransform& T_imu_lidar);

/// The trajectory of nav_msgs/Path, bounded: the latest `max_poses` poses that were each at least
/// `min_distance_m` from the previous one kept (the first always is; 0 keeps every pose), oldest
/// dropped. Storage for 2 x max_poses is reserved at construction and the window slides in it,
/// so add() never allocates and poses() is contiguous.
class PathHistory {
 public:
  /// max_poses >= 1 (smaller is taken as 1); min_distance_m >= 0.
  PathHistory(std::size_t max_poses, double min_distance_m);

  /// Appends the pose if it is far enough from the last kept one; true when it did.
  bool add(const StampedPose& pose);
  /// Forgets the trajectory (a new odom frame after a re-initialisation).
  void clear() { begin_ = end_ = 0; }
  /// The kept poses, oldest first (valid until the next add or clear).
  [[nodiscard]] std::span<const StampedPose> poses() const {
    return {buffer_.data() + begin_, end_ - begin_};
  }
  [[nodiscard]] std::size_t max_poses() const { return max_poses_; }

 private:
  std::size_t max_poses_;
  double min_distance_m_;
  std::vector<StampedPose> buffer_;  // 2 x max_poses_
  std::size_t begin_ = 0;
  std::size_t end_ = 0;
};

}  // namespace liod::publish
