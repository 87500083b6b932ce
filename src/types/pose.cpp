#include "liod/types/pose.hpp"

#include <algorithm>

#include "liod/math/so3.hpp"

namespace liod {

StampedPose interpolate(const StampedPose& a, const StampedPose& b, StampNs t) {
  StampedPose out;
  out.stamp_ns = t;
  const StampNs span = b.stamp_ns - a.stamp_ns;
  if (span == 0) {
    out.q = a.q;
    out.p = a.p;
    return out;
  }
  const double s = static_cast<double>(t - a.stamp_ns) / static_cast<double>(span);
  out.p = (1.0 - s) * a.p + s * b.p;
  const Eigen::Vector3d dphi = math::log_quat(a.q.conjugate() * b.q);
  out.q = (a.q * math::exp_quat(s * dphi)).normalized();
  return out;
}

bool interpolate_at(std::span<const StampedPose> trajectory, StampNs t, StampedPose& out) {
  if (trajectory.empty() || t < trajectory.front().stamp_ns || t > trajectory.back().stamp_ns) {
    return false;
  }
  const auto it = std::lower_bound(trajectory.begin(), trajectory.end(), t,
                                   [](const StampedPose& p, StampNs v) { return p.stamp_ns < v; });
  if (it->stamp_ns == t) {
    out = *it;
    return true;
  }
  out = interpolate(*(it - 1), *it, t);
  return true;
}

}  // namespace liod
