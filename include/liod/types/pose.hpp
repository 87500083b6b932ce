#pragma once
/// @file pose.hpp

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>

#include "liod/types/stamp.hpp"

namespace liod {

/// A rigid transform T_a_b (maps points from frame b to frame a) at a time.
struct StampedPose {
  StampNs stamp_ns = 0;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  ///< rotation R_a_b, unit norm
  Eigen::Vector3d p = Eigen::Vector3d::Zero();            ///< translation t_a_b [m]

  Eigen::Isometry3d isometry() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.toRotationMatrix();
    T.translation() = p;
    return T;
  }
};

/// Pose at time t between a and b (a.stamp_ns <= t <= b.stamp_ns): linear in position, slerp in
/// rotation. Outside [a, b] it extrapolates along the same geodesic.
StampedPose interpolate(const StampedPose& a, const StampedPose& b, StampNs t);

/// Pose at time t from a trajectory sorted by stamp; false when t lies outside it.
bool interpolate_at(std::span<const StampedPose> trajectory, StampNs t, StampedPose& out);

}  // namespace liod
