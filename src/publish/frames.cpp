#include "liod/publish/frames.hpp"

#include <algorithm>

namespace liod::publish {

BaseExtrinsic base_extrinsic(const RigidTransform& T_base_imu) {
  const RigidTransform T_imu_base = T_base_imu.inverse();
  BaseExtrinsic e;
  e.R_imu_base = T_imu_base.R;
  e.t_imu_base_m = T_imu_base.t_m;
  return e;
}

StaticFrames static_frames(const RigidTransform& T_base_imu, const RigidTransform& T_imu_lidar) {
  return {T_base_imu, T_base_imu * T_imu_lidar};
}

PathHistory::PathHistory(std::size_t max_poses, double min_distance_m)
    : max_poses_(std::max<std::size_t>(max_poses, 1)),
      min_distance_m_(std::max(min_distance_m, 0.0)),
      buffer_(2 * max_poses_) {}

bool PathHistory::add(const StampedPose& pose) {
  if (end_ > begin_ && (pose.p - buffer_[end_ - 1].p).norm() < min_distance_m_) return false;
  if (end_ == buffer_.size()) {
    // The window reached the end of the storage: move the newest max_poses - 1 to its front.
    std::copy(buffer_.begin() + static_cast<std::ptrdiff_t>(end_ - (max_poses_ - 1)),
              buffer_.begin() + static_cast<std::ptrdiff_t>(end_), buffer_.begin());
    begin_ = 0;
    end_ = max_poses_ - 1;
  }
  buffer_[end_++] = pose;
  if (end_ - begin_ > max_poses_) ++begin_;
  return true;
}

}  // namespace liod::publish
