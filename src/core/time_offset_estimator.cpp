#include "liod/core/time_offset_estimator.hpp"

#include <algorithm>
#include <cmath>

namespace liod {

TimeOffsetEstimator::TimeOffsetEstimator(const TimeOffsetEstimatorConfig& config)
    : config_(config) {
  config_.window_scans = std::max<std::size_t>(1, config_.window_scans);
  config_.meas_std_rad = std::max(config_.meas_std_rad, 1e-9);
  config_.prior_std_s = std::max(config_.prior_std_s, 1e-9);
  window_.resize(config_.window_scans);
  reset();
}

void TimeOffsetEstimator::reset() {
  next_ = 0;
  size_ = 0;
  offset_s_ = config_.initial_s;
  std_s_ = config_.prior_std_s;
  observations_ = 0;
}

bool TimeOffsetEstimator::add(const Eigen::Vector3d& y, const Eigen::Vector3d& w_a,
                              const Eigen::Vector3d& w_b, const Eigen::Matrix3d& dR, double D_a,
                              double D_b) {
  const Eigen::Vector3d w_a_end = dR.transpose() * w_a;
  Observation o;
  o.h = w_b - w_a_end;
  o.z = D_b * w_b - D_a * w_a_end - y;
  if (!o.h.allFinite() || !o.z.allFinite()) return false;
  window_[next_] = o;
  next_ = (next_ + 1) % window_.size();
  size_ = std::min(size_ + 1, window_.size());
  ++observations_;
  solve();
  return true;
}

void TimeOffsetEstimator::solve() {
  // The prior's information and right-hand side, in units of 1 / meas_std_rad^2.
  const double s2 = config_.meas_std_rad * config_.meas_std_rad;
  const double prior_info = s2 / (config_.prior_std_s * config_.prior_std_s);
  double c = offset_s_;
  double info = prior_info;
  for (int it = 0; it < std::max(1, config_.iterations); ++it) {
    info = prior_info;
    double rhs = prior_info * config_.initial_s;
    for (std::size_t k = 0; k < size_; ++k) {
      const Observation& o = window_[k];
      const double r2 = (o.z - c * o.h).squaredNorm();
      const double w = 1.0 / (1.0 + r2 / s2);  // Cauchy
      info += w * o.h.squaredNorm();
      rhs += w * o.h.dot(o.z);
    }
    c = std::clamp(rhs / info, config_.initial_s - config_.max_abs_offset_s,
                   config_.initial_s + config_.max_abs_offset_s);
  }
  offset_s_ = c;
  std_s_ = config_.meas_std_rad / std::sqrt(info);
}

}  // namespace liod
