#pragma once
/// @file deskew.hpp
/// Motion compensation of a LiDAR sweep by backward propagation through the IMU trace (FAST-LIO2,
/// Xu et al., arXiv 2107.06829, Sec. IV-B): every point is moved from the LiDAR frame at its own
/// firing time to the LiDAR frame at the scan's end time.
///
/// For a point p fired at LiDAR time t (scan.start_ns + offset_ns), the IMU time is
/// t - time_offset_s. The trace segment [t_i, t_i+1) containing it gives the IMU pose with
/// constant acceleration and rate (the propagator's model):
///   R(t) = R_i exp(omega_i s),  p(t) = p_i + v_i s + 1/2 a_i s^2,  s = t - t_i,
/// and P_end = T_il^-1 T_end^-1 T(t) T_il P (T_il = T_imu_lidar, T_end = T_world_imu at the end).
/// Times before the trace's start extrapolate the first segment, times after its end the last.

#include <Eigen/Core>
#include <expected>
#include <span>
#include <string>
#include <vector>

#include "liod/core/imu_propagator.hpp"
#include "liod/types/point.hpp"
#include "liod/types/scan.hpp"

namespace liod {

/// Pose of the IMU in world at IMU time trace.front().stamp_ns + t_rel_ns (fractional ns
/// allowed; relative so that epoch-scale stamps keep ns precision) from the trace, with the
/// segment lookup starting at `hint` (updated to the segment used): O(1) for nearby times, a
/// binary search otherwise. The trace must not be empty.
void trace_pose_at(std::span<const ImuTracePoint> trace, double t_rel_ns, std::size_t& hint,
                   math::Mat3& R_world_imu, math::Vec3& p_world_imu);

/// Writes to `out` (resized to scan.points.size(); its capacity is reused) the scan's points in
/// the LiDAR frame at scan.end_ns; every other field of a point is copied. Points need not be
/// sorted by time (sorted ones cost O(1) each). T_imu_lidar = (R_imu_lidar, t_imu_lidar);
/// time_offset_s = LiDAR clock minus IMU clock. Error (out untouched) on an empty trace.
/// Thread-safe on distinct outputs.
std::expected<void, std::string> deskew_scan(std::span<const ImuTracePoint> trace,
                                             const LidarScan& scan, const math::Mat3& R_imu_lidar,
                                             const math::Vec3& t_imu_lidar, double time_offset_s,
                                             std::vector<LidarPoint>& out);

}  // namespace liod
