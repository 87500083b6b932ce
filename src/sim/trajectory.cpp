#include "liod/sim/trajectory.hpp"

#include <algorithm>
#include <cmath>

#include "liod/math/so3.hpp"

namespace liod::sim {

namespace {

/// Cumulative basis of the uniform cubic B-spline and its first two derivatives with respect to
/// u in [0, 1], for j = 1..3 (B~_0 = 1). B~_j = sum_{k >= j} B_k with the standard uniform basis
/// B_0 = (1-u)^3/6, B_1 = (3u^3 - 6u^2 + 4)/6, B_2 = (-3u^3 + 3u^2 + 3u + 1)/6, B_3 = u^3/6
/// (Sommer et al. 2020, Eq. 5-6; Kim et al. 1995).
struct CumulativeBasis {
  Eigen::Vector3d value;  ///< B~_1..3
  Eigen::Vector3d d1;     ///< dB~/du
  Eigen::Vector3d d2;     ///< d^2B~/du^2
};

CumulativeBasis cumulative_basis(double u) {
  const double u2 = u * u;
  const double u3 = u2 * u;
  CumulativeBasis b;
  b.value = Eigen::Vector3d((5.0 + 3.0 * u - 3.0 * u2 + u3) / 6.0,
                            (1.0 + 3.0 * u + 3.0 * u2 - 2.0 * u3) / 6.0, u3 / 6.0);
  b.d1 = Eigen::Vector3d(0.5 * (1.0 - u) * (1.0 - u), 0.5 + u - u2, 0.5 * u2);
  b.d2 = Eigen::Vector3d(u - 1.0, 1.0 - 2.0 * u, u);
  return b;
}

}  // namespace

Trajectory Trajectory::from_control_poses(StampNs t0_ns, StampNs dt_ns,
                                          std::vector<Eigen::Quaterniond> rotations,
                                          std::vector<Eigen::Vector3d> positions) {
  Trajectory out;
  out.t0_ns_ = t0_ns;
  out.dt_ns_ = std::max<StampNs>(dt_ns, 1);
  const std::size_t n = std::min(rotations.size(), positions.size());
  if (n == 0) return out;
  rotations.resize(n);
  positions.resize(n);
  while (rotations.size() < kOrder) {
    rotations.push_back(rotations.back());
    positions.push_back(positions.back());
  }
  rotations.front().normalize();
  for (std::size_t i = 1; i < rotations.size(); ++i) {
    rotations[i].normalize();
    if (rotations[i].dot(rotations[i - 1]) < 0.0) rotations[i].coeffs() = -rotations[i].coeffs();
  }
  out.rotation_deltas_.assign(rotations.size(), Eigen::Vector3d::Zero());
  for (std::size_t i = 1; i < rotations.size(); ++i) {
    out.rotation_deltas_[i] = math::log_quat(rotations[i - 1].conjugate() * rotations[i]);
  }
  out.rotations_ = std::move(rotations);
  out.positions_ = std::move(positions);
  return out;
}

Trajectory Trajectory::fit(std::span<const StampedPose> samples_in, StampNs dt_ns) {
  dt_ns = std::max<StampNs>(dt_ns, 1);
  if (samples_in.empty()) return Trajectory{};
  std::vector<StampedPose> samples(samples_in.begin(), samples_in.end());
  std::stable_sort(samples.begin(), samples.end(), [](const StampedPose& a, const StampedPose& b) {
    return a.stamp_ns < b.stamp_ns;
  });
  const StampNs first_ns = samples.front().stamp_ns;
  const StampNs last_ns = samples.back().stamp_ns;
  const StampNs span_ns = last_ns - first_ns;
  // Valid range [t0 + dt, t0 + (n-2) dt] must cover [first, last]: t0 = first - dt and
  // n - 3 = ceil(span / dt) segments.
  const StampNs t0_ns = first_ns - dt_ns;
  const std::size_t segments = static_cast<std::size_t>((span_ns + dt_ns - 1) / dt_ns);
  const std::size_t n = std::max<std::size_t>(segments, 1) + 3;

  auto pose_at = [&](StampNs t) {
    StampedPose p;
    interpolate_at(samples, std::clamp(t, first_ns, last_ns), p);
    return p;
  };
  // Geodesic extrapolation beyond the ends, anchored one knot (or the whole span) inside.
  const StampNs inner_ns = std::min(dt_ns, span_ns);
  const StampedPose head = pose_at(first_ns);
  const StampedPose head_inner = pose_at(first_ns + inner_ns);
  const StampedPose tail = pose_at(last_ns);
  const StampedPose tail_inner = pose_at(last_ns - inner_ns);

  std::vector<Eigen::Quaterniond> rotations;
  std::vector<Eigen::Vector3d> positions;
  rotations.reserve(n);
  positions.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const StampNs t = t0_ns + static_cast<StampNs>(i) * dt_ns;
    StampedPose p;
    if (span_ns == 0) {
      p = head;
    } else if (t < first_ns) {
      p = interpolate(head, head_inner, t);
    } else if (t > last_ns) {
      p = interpolate(tail_inner, tail, t);
    } else {
      p = pose_at(t);
    }
    rotations.push_back(p.q);
    positions.push_back(p.p);
  }
  return from_control_poses(t0_ns, dt_ns, std::move(rotations), std::move(positions));
}

Trajectory Trajectory::with_rest(double rest_s) const {
  if (!valid() || !(rest_s > 0.0)) return *this;
  const double dt_s = to_seconds(dt_ns_);
  const auto rest_knots = static_cast<std::size_t>(std::ceil(rest_s / dt_s - 1e-9));
  const std::size_t copies = rest_knots + 2;
  std::vector<Eigen::Quaterniond> rotations(copies, rotations_.front());
  std::vector<Eigen::Vector3d> positions(copies, positions_.front());
  rotations.insert(rotations.end(), rotations_.begin(), rotations_.end());
  positions.insert(positions.end(), positions_.begin(), positions_.end());
  return from_control_poses(t0_ns_, dt_ns_, std::move(rotations), std::move(positions));
}

Trajectory Trajectory::transformed(const Eigen::Isometry3d& T_new_old) const {
  const Eigen::Quaterniond q_new_old(T_new_old.linear());
  std::vector<Eigen::Quaterniond> rotations;
  std::vector<Eigen::Vector3d> positions;
  rotations.reserve(rotations_.size());
  positions.reserve(positions_.size());
  for (std::size_t i = 0; i < rotations_.size(); ++i) {
    rotations.push_back(q_new_old * rotations_[i]);
    positions.push_back(T_new_old * positions_[i]);
  }
  return from_control_poses(t0_ns_, dt_ns_, std::move(rotations), std::move(positions));
}

Trajectory Trajectory::shifted(StampNs offset_ns) const {
  Trajectory out = *this;
  out.t0_ns_ += offset_ns;
  return out;
}

StampNs Trajectory::start_ns() const {
  return t0_ns_ + dt_ns_;
}

StampNs Trajectory::end_ns() const {
  if (!valid()) return start_ns();
  return t0_ns_ + static_cast<StampNs>(rotations_.size() - 2) * dt_ns_;
}

double Trajectory::duration_s() const {
  return to_seconds(end_ns() - start_ns());
}

KinematicState Trajectory::evaluate(StampNs t_ns) const {
  KinematicState state;
  state.stamp_ns = t_ns;
  if (!valid()) return state;
  const StampNs t = std::clamp(t_ns, start_ns(), end_ns());
  state.stamp_ns = t;
  // Segment i spans [t0 + i dt, t0 + (i+1) dt] and uses control points i-1 .. i+2. Integer
  // arithmetic on the offset from t0 keeps full precision for epoch-scale stamps.
  const StampNs rel_ns = t - t0_ns_;
  const auto last_segment = static_cast<StampNs>(rotations_.size() - 3);
  const StampNs segment = std::clamp<StampNs>(rel_ns / dt_ns_, 1, last_segment);
  const double u = static_cast<double>(rel_ns - segment * dt_ns_) / static_cast<double>(dt_ns_);
  const double dt_s = to_seconds(dt_ns_);
  const CumulativeBasis basis = cumulative_basis(u);
  const auto first = static_cast<std::size_t>(segment - 1);

  // Position in cumulative form p = p_{i-1} + sum_j B~_j (p_j - p_{j-1}); derivatives follow
  // from those of the basis.
  Eigen::Vector3d p = positions_[first];
  Eigen::Vector3d dp_du = Eigen::Vector3d::Zero();
  Eigen::Vector3d d2p_du2 = Eigen::Vector3d::Zero();
  // Rotation R = R_{i-1} prod_j A_j, A_j = exp(B~_j d_j). Body angular velocity and acceleration
  // by the recursion of Sommer et al. 2020 (Eq. 38-39):
  //   w_j = A_j^T w_{j-1} + B~_j' d_j,
  //   w'_j = A_j^T w'_{j-1} + B~_j'' d_j + B~_j' (w_j x d_j).
  Eigen::Quaterniond q = rotations_[first];
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();
  Eigen::Vector3d alpha = Eigen::Vector3d::Zero();
  for (int j = 0; j < 3; ++j) {
    const std::size_t k = first + static_cast<std::size_t>(j) + 1;
    const Eigen::Vector3d dpos = positions_[k] - positions_[k - 1];
    p += basis.value[j] * dpos;
    dp_du += basis.d1[j] * dpos;
    d2p_du2 += basis.d2[j] * dpos;

    const Eigen::Vector3d& d = rotation_deltas_[k];
    const Eigen::Quaterniond A = math::exp_quat(basis.value[j] * d);
    const Eigen::Matrix3d At = A.toRotationMatrix().transpose();
    q = q * A;
    omega = At * omega + basis.d1[j] * d;
    alpha = At * alpha + basis.d2[j] * d + basis.d1[j] * omega.cross(d);
  }
  state.q_world_body = q.normalized();
  state.p_world = p;
  state.v_world = dp_du / dt_s;
  state.a_world = d2p_du2 / (dt_s * dt_s);
  state.omega_body = omega / dt_s;
  state.alpha_body = alpha / (dt_s * dt_s);
  return state;
}

}  // namespace liod::sim
