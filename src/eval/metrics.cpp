#include "liod/eval/metrics.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "liod/types/stamp.hpp"

namespace liod::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadToDeg = 180.0 / std::numbers::pi;
/// Minimum number of point pairs for a well-posed 3D alignment.
constexpr std::size_t kMinAlignmentPairs = 3;
/// The KITTI segment-length unit [m] and the "nice" mantissas of the shorter sets.
constexpr double kKittiLengthUnit_m = 100.0;
constexpr std::array<double, 4> kNiceMantissas = {1.0, 2.0, 2.5, 5.0};

/// Rotation angle of a unit quaternion [rad], in [0, pi]; accurate for small angles.
double rotation_angle(const Eigen::Quaterniond& q) {
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

std::string span_text(std::span<const StampedPose> poses) {
  if (poses.empty()) return "empty";
  std::array<char, 96> buffer{};
  std::snprintf(buffer.data(), buffer.size(), "[%.3f, %.3f] s", to_seconds(poses.front().stamp_ns),
                to_seconds(poses.back().stamp_ns));
  return std::string(buffer.data());
}

}  // namespace

StampedPose Alignment::apply(const StampedPose& T_est_body) const {
  StampedPose out;
  out.stamp_ns = T_est_body.stamp_ns;
  out.q = (Eigen::Quaterniond(R_gt_est) * T_est_body.q).normalized();
  out.p = apply(T_est_body.p);
  return out;
}

Eigen::Isometry3d Alignment::T_gt_est() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_gt_est;
  T.translation() = t_gt_est;
  return T;
}

Association associate(std::span<const StampedPose> gt, std::span<const StampedPose> est,
                      double max_dt_s) {
  Association out;
  out.num_est = est.size();
  out.gt.reserve(est.size());
  out.est.reserve(est.size());
  const StampNs max_dt_ns = from_seconds(std::max(max_dt_s, 0.0));
  for (const StampedPose& e : est) {
    if (gt.empty() || e.stamp_ns < gt.front().stamp_ns || e.stamp_ns > gt.back().stamp_ns) {
      ++out.num_outside;
      continue;
    }
    const auto it =
        std::lower_bound(gt.begin(), gt.end(), e.stamp_ns,
                         [](const StampedPose& p, StampNs t) { return p.stamp_ns < t; });
    StampNs nearest_ns = it->stamp_ns - e.stamp_ns;
    if (it != gt.begin()) nearest_ns = std::min(nearest_ns, e.stamp_ns - (it - 1)->stamp_ns);
    if (nearest_ns > max_dt_ns) {
      ++out.num_in_gap;
      continue;
    }
    StampedPose g;
    if (!interpolate_at(gt, e.stamp_ns, g)) {
      ++out.num_outside;
      continue;
    }
    out.gt.push_back(g);
    out.est.push_back(e);
  }
  return out;
}

std::expected<Alignment, std::string> umeyama(std::span<const Eigen::Vector3d> p_est,
                                              std::span<const Eigen::Vector3d> p_gt,
                                              bool with_scale) {
  if (p_est.size() != p_gt.size()) {
    return std::unexpected("umeyama: " + std::to_string(p_est.size()) + " estimate points but " +
                           std::to_string(p_gt.size()) + " ground-truth points");
  }
  const std::size_t n = p_est.size();
  if (n < kMinAlignmentPairs) {
    return std::unexpected("umeyama: needs at least 3 point pairs, got " + std::to_string(n));
  }
  const double inv_n = 1.0 / static_cast<double>(n);
  // Means mu_x (estimate) and mu_y (ground truth), eqs. (34), (35).
  Eigen::Vector3d mu_est = Eigen::Vector3d::Zero();
  Eigen::Vector3d mu_gt = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    mu_est += p_est[i];
    mu_gt += p_gt[i];
  }
  mu_est *= inv_n;
  mu_gt *= inv_n;
  // Variance sigma_x^2 (36) and covariance Sigma_xy (38).
  double var_est = 0.0;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d x = p_est[i] - mu_est;
    const Eigen::Vector3d y = p_gt[i] - mu_gt;
    var_est += x.squaredNorm();
    cov += y * x.transpose();
  }
  var_est *= inv_n;
  cov *= inv_n;
  if (!std::isfinite(var_est) || !cov.allFinite()) {
    return std::unexpected(std::string("umeyama: non-finite input points"));
  }
  // Sigma_xy = U D V^T; S = diag(1, 1, det(U) det(V)) (39), (43); R = U S V^T (40).
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  Eigen::Vector3d S = Eigen::Vector3d::Ones();
  if (U.determinant() * V.determinant() < 0.0) S.z() = -1.0;
  Alignment out;
  out.R_gt_est = U * S.asDiagonal() * V.transpose();
  if (with_scale) {
    if (!(var_est > 0.0)) {
      return std::unexpected(std::string("umeyama: the estimate points are all equal, no scale"));
    }
    // c = tr(D S) / sigma_x^2 (42).
    out.scale = svd.singularValues().dot(S) / var_est;
  }
  // t = mu_y - c R mu_x (41).
  out.t_gt_est = mu_gt - out.scale * (out.R_gt_est * mu_est);
  return out;
}

ErrorStats compute_stats(std::span<const double> errors) {
  ErrorStats s;
  s.count = errors.size();
  if (errors.empty()) {
    s.rmse = s.mean = s.median = s.std_dev = s.min = s.max = kNaN;
    return s;
  }
  const double n = static_cast<double>(errors.size());
  double sum = 0.0;
  double sum_sq = 0.0;
  for (double e : errors) {
    sum += e;
    sum_sq += e * e;
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  s.std_dev = std::sqrt(std::max(sum_sq / n - s.mean * s.mean, 0.0));
  std::vector<double> sorted(errors.begin(), errors.end());
  std::sort(sorted.begin(), sorted.end());
  const std::size_t mid = sorted.size() / 2;
  s.median = sorted.size() % 2 == 1 ? sorted[mid] : 0.5 * (sorted[mid - 1] + sorted[mid]);
  s.min = sorted.front();
  s.max = sorted.back();
  return s;
}

std::vector<double> cumulative_distances(std::span<const StampedPose> poses) {
  std::vector<double> out(poses.size(), 0.0);
  for (std::size_t i = 1; i < poses.size(); ++i) {
    out[i] = out[i - 1] + (poses[i].p - poses[i - 1].p).norm();
  }
  return out;
}

std::vector<double> select_segment_lengths(double path_length_m) {
  std::vector<double> lengths;
  if (!(path_length_m > 0.0) || !std::isfinite(path_length_m)) return lengths;
  double unit_m = kKittiLengthUnit_m;
  if (path_length_m < kKittiLengthsMinPath_m) {
    const double target = path_length_m / (2.0 * static_cast<double>(kNumSegmentLengths));
    const double decade = std::pow(10.0, std::floor(std::log10(target)));
    unit_m = decade;  // kNiceMantissas[0] * decade <= target always holds
    for (double mantissa : kNiceMantissas) {
      if (mantissa * decade <= target) unit_m = mantissa * decade;
    }
  }
  for (std::size_t k = 1; k <= kNumSegmentLengths; ++k) {
    lengths.push_back(static_cast<double>(k) * unit_m);
  }
  return lengths;
}

RelativeError relative_error(std::span<const StampedPose> gt, std::span<const StampedPose> est,
                             const RpeOptions& options) {
  RelativeError out;
  const std::size_t n = std::min(gt.size(), est.size());
  const std::vector<double> dist = cumulative_distances(gt.first(n));
  const double path_m = dist.empty() ? 0.0 : dist.back();
  if (options.segment_lengths_m.empty()) {
    out.lengths_m = select_segment_lengths(path_m);
    out.kitti_lengths = path_m >= kKittiLengthsMinPath_m;
  } else {
    out.lengths_m = options.segment_lengths_m;
    out.kitti_lengths = out.lengths_m == select_segment_lengths(kKittiLengthsMinPath_m);
  }
  const std::size_t step = std::max<std::size_t>(options.step_frames, 1);

  double sum_t = 0.0;
  double sum_r = 0.0;
  for (double length_m : out.lengths_m) {
    SegmentLengthError e;
    e.length_m = length_m;
    double sum_t_len = 0.0;
    double sum_r_len = 0.0;
    if (length_m > 0.0) {
      for (std::size_t i = 0; i < n; i += step) {
        const auto it = std::lower_bound(dist.begin() + static_cast<std::ptrdiff_t>(i), dist.end(),
                                         dist[i] + length_m);
        if (it == dist.end()) break;  // later starts have even less path left
        const std::size_t j = static_cast<std::size_t>(it - dist.begin());
        // E = (T_gt_i^-1 T_gt_j)^-1 (T_est_i^-1 T_est_j).
        const Eigen::Quaterniond q_gt_ij = gt[i].q.conjugate() * gt[j].q;
        const Eigen::Vector3d p_gt_ij = gt[i].q.conjugate() * (gt[j].p - gt[i].p);
        const Eigen::Quaterniond q_est_ij = est[i].q.conjugate() * est[j].q;
        const Eigen::Vector3d p_est_ij = est[i].q.conjugate() * (est[j].p - est[i].p);
        const Eigen::Quaterniond q_err = q_gt_ij.conjugate() * q_est_ij;
        const Eigen::Vector3d p_err = q_gt_ij.conjugate() * (p_est_ij - p_gt_ij);
        sum_t_len += p_err.norm() / length_m;
        sum_r_len += rotation_angle(q_err.normalized()) / length_m;
        ++e.num_segments;
      }
    }
    if (e.num_segments > 0) {
      const double count = static_cast<double>(e.num_segments);
      e.trans_pct = 100.0 * sum_t_len / count;
      e.rot_deg_per_m = kRadToDeg * sum_r_len / count;
    } else {
      e.trans_pct = e.rot_deg_per_m = kNaN;
    }
    sum_t += sum_t_len;
    sum_r += sum_r_len;
    out.num_segments += e.num_segments;
    out.per_length.push_back(e);
  }
  if (out.num_segments > 0) {
    const double count = static_cast<double>(out.num_segments);
    out.trans_pct = 100.0 * sum_t / count;
    out.rot_deg_per_m = kRadToDeg * sum_r / count;
  } else {
    out.trans_pct = out.rot_deg_per_m = kNaN;
  }
  return out;
}

std::expected<EvaluationResult, std::string> evaluate(std::span<const StampedPose> gt,
                                                      std::span<const StampedPose> est,
                                                      const EvaluationOptions& options) {
  Association assoc = associate(gt, est, options.max_dt_s);
  if (assoc.matched() < kMinAlignmentPairs) {
    return std::unexpected(
        "only " + std::to_string(assoc.matched()) + " of " + std::to_string(est.size()) +
        " estimate poses match the ground truth (need 3; ground truth " + span_text(gt) +
        ", estimate " + span_text(est) + ", " + std::to_string(assoc.num_in_gap) +
        " farther than max_dt " + std::to_string(options.max_dt_s) + " s from a gt sample)");
  }
  EvaluationResult r;
  r.num_gt = gt.size();
  r.num_est = est.size();
  r.matched = assoc.matched();
  r.num_outside = assoc.num_outside;
  r.num_in_gap = assoc.num_in_gap;

  std::vector<Eigen::Vector3d> p_est(r.matched);
  std::vector<Eigen::Vector3d> p_gt(r.matched);
  for (std::size_t i = 0; i < r.matched; ++i) {
    p_est[i] = assoc.est[i].p;
    p_gt[i] = assoc.gt[i].p;
  }
  if (options.fixed_alignment) {
    r.alignment = *options.fixed_alignment;
  } else {
    const auto alignment = umeyama(p_est, p_gt, options.align_scale);
    if (!alignment) return std::unexpected(alignment.error());
    r.alignment = *alignment;
  }

  const StampNs t0_ns = assoc.gt.front().stamp_ns;
  r.duration_s = to_seconds(assoc.gt.back().stamp_ns - t0_ns);
  const std::vector<double> dist = cumulative_distances(assoc.gt);
  r.path_length_m = dist.back();
  r.est_aligned.reserve(r.matched);
  r.ate_errors_m.reserve(r.matched);
  r.times_s.reserve(r.matched);
  for (std::size_t i = 0; i < r.matched; ++i) {
    r.est_aligned.push_back(r.alignment.apply(assoc.est[i]));
    r.ate_errors_m.push_back((r.est_aligned.back().p - assoc.gt[i].p).norm());
    r.times_s.push_back(to_seconds(assoc.gt[i].stamp_ns - t0_ns));
  }
  r.ate_m = compute_stats(r.ate_errors_m);
  r.final_drift_m = r.ate_errors_m.back();
  r.final_drift_pct = r.path_length_m > 0.0 ? 100.0 * r.final_drift_m / r.path_length_m : kNaN;

  // Anchor at the first pose: p' = R_gt0 R_est0^T (p_est - p_est0) + p_gt0 (scale from the fit).
  const Eigen::Quaterniond q_anchor = assoc.gt.front().q * assoc.est.front().q.conjugate();
  const Eigen::Vector3d p_end =
      q_anchor * (r.alignment.scale * (assoc.est.back().p - assoc.est.front().p)) +
      assoc.gt.front().p;
  r.start_aligned_end_drift_m = (p_end - assoc.gt.back().p).norm();

  r.rpe = relative_error(assoc.gt, r.est_aligned, options.rpe);
  r.gt_matched = std::move(assoc.gt);
  return r;
}

}  // namespace liod::eval
