#include "liod/core/deskew.hpp"

#include <algorithm>
#include <cstdint>

#include "liod/core/buffer.hpp"

namespace liod {

using math::Mat3;
using math::Vec3;

void trace_pose_at(std::span<const ImuTracePoint> trace, double t_rel_ns, std::size_t& hint,
                   Mat3& R_world_imu, Vec3& p_world_imu) {
  const std::size_t n = trace.size();
  const StampNs base_ns = trace.front().stamp_ns;
  const auto stamp = [&](std::size_t i) {
    return static_cast<double>(trace[i].stamp_ns - base_ns);
  };
  // The segment i with stamp(i) <= t < stamp(i + 1), clamped to [0, n - 1]; the last point only
  // serves when t lies at or beyond it (it repeats the last segment's rates).
  std::size_t i = std::min(hint, n - 1);
  const bool in_segment =
      (stamp(i) <= t_rel_ns || i == 0) && (i + 1 >= n || t_rel_ns < stamp(i + 1));
  if (!in_segment) {
    if (i + 1 < n && t_rel_ns >= stamp(i + 1) && (i + 2 >= n || t_rel_ns < stamp(i + 2))) {
      ++i;  // the next segment: the common case for time-sorted points
    } else {
      const auto it = std::upper_bound(trace.begin(), trace.end(), t_rel_ns,
                                       [&](double t, const ImuTracePoint& tp) {
                                         return t < static_cast<double>(tp.stamp_ns - base_ns);
                                       });
      i = it == trace.begin() ? 0 : static_cast<std::size_t>(it - trace.begin()) - 1;
    }
  }
  hint = i;
  const ImuTracePoint& seg = trace[i];
  const double s = (t_rel_ns - stamp(i)) * 1e-9;
  R_world_imu = seg.R_world_imu * math::exp_so3(seg.omega_imu_radps * s);
  p_world_imu = seg.p_world_imu + seg.v_world * s + 0.5 * s * s * seg.acc_world_mps2;
}

std::expected<void, std::string> deskew_scan(std::span<const ImuTracePoint> trace,
                                             const LidarScan& scan, const Mat3& R_imu_lidar,
                                             const Vec3& t_imu_lidar, double time_offset_s,
                                             std::vector<LidarPoint>& out) {
  if (trace.empty()) return std::unexpected("deskew: empty IMU trace");
  // Point times relative to the trace start, on the IMU clock: t_imu = t_lidar - offset.
  const double offset_ns = time_offset_s * 1e9;
  const StampNs base_ns = trace.front().stamp_ns;
  const double start_rel_ns = static_cast<double>(scan.start_ns - base_ns) - offset_ns;
  std::size_t hint = trace.size() - 1;
  Mat3 R_world_end;
  Vec3 p_world_end;
  trace_pose_at(trace, static_cast<double>(scan.end_ns - base_ns) - offset_ns, hint, R_world_end,
                p_world_end);
  // x_end_lidar = R_il^T (R_end^T (R_t (R_il x + t_il) + p_t - p_end) - t_il)
  const Mat3 R_li_end = R_imu_lidar.transpose() * R_world_end.transpose();
  reserve_scratch(out, scan.points.size());
  out.resize(scan.points.size());
  hint = 0;
  Mat3 R_world_t;
  Vec3 p_world_t;
  // Points fired together (a spinning LiDAR's column) share one transform x_end = A x + b,
  // A = R_li_end R_t R_il, b = R_li_end (R_t t_il + p_t - p_end) - R_il^T t_il.
  Mat3 A = Mat3::Identity();
  Vec3 b = Vec3::Zero();
  bool have_transform = false;
  std::int64_t transform_offset_ns = 0;
  const Vec3 t_end_lidar = R_imu_lidar.transpose() * t_imu_lidar;
  for (std::size_t k = 0; k < scan.points.size(); ++k) {
    const LidarPoint& in = scan.points[k];
    if (!have_transform || static_cast<std::int64_t>(in.offset_ns) != transform_offset_ns) {
      const double t_ns = start_rel_ns + static_cast<double>(in.offset_ns);
      trace_pose_at(trace, t_ns, hint, R_world_t, p_world_t);
      A = R_li_end * R_world_t * R_imu_lidar;
      b = R_li_end * (R_world_t * t_imu_lidar + p_world_t - p_world_end) - t_end_lidar;
      transform_offset_ns = static_cast<std::int64_t>(in.offset_ns);
      have_transform = true;
    }
    const Vec3 x_end = A * Vec3(in.x, in.y, in.z) + b;
    LidarPoint& o = out[k];
    o = in;
    o.x = static_cast<float>(x_end.x());
    o.y = static_cast<float>(x_end.y());
    o.z = static_cast<float>(x_end.z());
  }
  return {};
}

}  // namespace liod
