#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <vector>

#include "liod/types/pose.hpp"

namespace liod {
namespace {

StampedPose pose_at(StampNs t, double yaw, const Eigen::Vector3d& p) {
  StampedPose pose;
  pose.stamp_ns = t;
  pose.q = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  pose.p = p;
  return pose;
}

TEST(Pose, InterpolateIsLinearInPositionAndSlerpInRotation) {
  const StampedPose a = pose_at(1'000, 0.0, Eigen::Vector3d(0.0, 0.0, 0.0));
  const StampedPose b = pose_at(3'000, 1.0, Eigen::Vector3d(2.0, -4.0, 6.0));
  const StampedPose mid = interpolate(a, b, 2'000);
  EXPECT_EQ(mid.stamp_ns, 2'000);
  EXPECT_LT((mid.p - Eigen::Vector3d(1.0, -2.0, 3.0)).norm(), 1e-12);
  EXPECT_NEAR(mid.q.angularDistance(pose_at(0, 0.5, Eigen::Vector3d::Zero()).q), 0.0, 1e-12);
  EXPECT_NEAR(mid.q.norm(), 1.0, 1e-12);
  // The ends are the poses themselves; beyond them the geodesic continues.
  EXPECT_LT((interpolate(a, b, 3'000).p - b.p).norm(), 1e-12);
  EXPECT_NEAR(interpolate(a, b, 5'000).q.angularDistance(pose_at(0, 2.0, {}).q), 0.0, 1e-12);
}

TEST(Pose, InterpolateBetweenEqualStampsTakesTheFirst) {
  const StampedPose a = pose_at(7, 0.2, Eigen::Vector3d(1.0, 2.0, 3.0));
  const StampedPose b = pose_at(7, 0.4, Eigen::Vector3d(4.0, 5.0, 6.0));
  const StampedPose out = interpolate(a, b, 7);
  EXPECT_EQ(out.p, a.p);
  EXPECT_TRUE(out.q.isApprox(a.q));
}

TEST(Pose, InterpolateAtFindsTheBracketOrRefusesOutside) {
  const std::vector<StampedPose> trajectory = {pose_at(0, 0.0, Eigen::Vector3d(0.0, 0.0, 0.0)),
                                               pose_at(10, 0.0, Eigen::Vector3d(1.0, 0.0, 0.0)),
                                               pose_at(20, 0.0, Eigen::Vector3d(1.0, 1.0, 0.0))};
  StampedPose out;
  ASSERT_TRUE(interpolate_at(trajectory, 15, out));
  EXPECT_LT((out.p - Eigen::Vector3d(1.0, 0.5, 0.0)).norm(), 1e-12);
  ASSERT_TRUE(interpolate_at(trajectory, 10, out));
  EXPECT_EQ(out.p, trajectory[1].p);
  EXPECT_FALSE(interpolate_at(trajectory, -1, out));
  EXPECT_FALSE(interpolate_at(trajectory, 21, out));
  EXPECT_FALSE(interpolate_at({}, 0, out));
}

}  // namespace
}  // namespace liod
