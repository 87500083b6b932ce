#include "liod/core/imu_propagator.hpp"

#include <cmath>
#include <string>

namespace liod {
namespace {

using math::Mat3;
using math::Vec3;

/// Measurements at time t [ns] from the samples (linear interpolation between the bracketing
/// samples, nearest sample held outside); k is the index of the first sample with stamp > the
/// current step's start (samples[k - 1].stamp_ns <= t_start < samples[k].stamp_ns).
struct Measured {
  Vec3 gyro;
  Vec3 accel;
  bool saturated = false;
};

Measured measure_at(std::span<const ImuSample> samples, std::size_t k, double t_ns) {
  if (k == 0)
    return {samples.front().gyro_radps, samples.front().accel_mps2, samples.front().saturated};
  if (k >= samples.size()) {
    return {samples.back().gyro_radps, samples.back().accel_mps2, samples.back().saturated};
  }
  const ImuSample& a = samples[k - 1];
  const ImuSample& b = samples[k];
  const double span_ns = static_cast<double>(b.stamp_ns - a.stamp_ns);
  const double u = (t_ns - static_cast<double>(a.stamp_ns)) / span_ns;
  return {a.gyro_radps + u * (b.gyro_radps - a.gyro_radps),
          a.accel_mps2 + u * (b.accel_mps2 - a.accel_mps2), a.saturated || b.saturated};
}

std::expected<void, std::string> check_inputs(const NavState& x, std::span<const ImuSample> samples,
                                              StampNs target_ns) {
  if (target_ns < x.stamp_ns) {
    return std::unexpected("imu_propagator: target time " + std::to_string(target_ns) +
                           " ns lies before the state time " + std::to_string(x.stamp_ns) + " ns");
  }
  if (samples.empty()) return std::unexpected("imu_propagator: no IMU samples to propagate with");
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!samples[i].gyro_radps.allFinite() || !samples[i].accel_mps2.allFinite()) {
      return std::unexpected("imu_propagator: sample " + std::to_string(i) + " (stamp " +
                             std::to_string(samples[i].stamp_ns) + " ns) is not finite");
    }
    if (i > 0 && samples[i].stamp_ns < samples[i - 1].stamp_ns) {
      return std::unexpected("imu_propagator: samples not sorted: sample " + std::to_string(i) +
                             " (stamp " + std::to_string(samples[i].stamp_ns) +
                             " ns) comes before sample " + std::to_string(i - 1) + " (" +
                             std::to_string(samples[i - 1].stamp_ns) + " ns)");
    }
  }
  return {};
}

/// Walks the steps from x.stamp_ns to target_ns; on_step(x_before, measured, dt_s, t_start_ns)
/// is called before each step, which is then applied to x. Returns the measurements of the last
/// step (or those at the start time when the interval is empty).
template <typename OnStep>
Measured walk_steps(NavState& x, std::span<const ImuSample> samples, StampNs target_ns,
                    const OnStep& on_step) {
  std::size_t k = 0;
  StampNs ta = x.stamp_ns;
  while (k < samples.size() && samples[k].stamp_ns <= ta) ++k;
  Measured last = measure_at(samples, k, static_cast<double>(ta));
  while (ta < target_ns) {
    const StampNs tb = k < samples.size() ? std::min(samples[k].stamp_ns, target_ns) : target_ns;
    const double t_mid_ns = 0.5 * (static_cast<double>(ta) + static_cast<double>(tb));
    last = measure_at(samples, k, t_mid_ns);
    const double dt_s = to_seconds(tb - ta);
    on_step(x, last, dt_s, ta);
    x = propagate_step(x, last.gyro, last.accel, dt_s);
    x.stamp_ns = tb;
    ta = tb;
    while (k < samples.size() && samples[k].stamp_ns <= ta) ++k;
  }
  return last;
}

ImuTracePoint trace_point(const NavState& x, const Measured& m) {
  const Vec3 omega = m.gyro - x.bg;
  const Vec3 acc_world = x.R_world_imu * (m.accel - x.ba) + x.gravity.vec();
  return {x.stamp_ns, x.R_world_imu, x.p_world_imu, x.v_world, acc_world, omega};
}

}  // namespace

NavState propagate_step(const NavState& x, const Vec3& gyro_radps, const Vec3& accel_mps2,
                        double dt_s, const Vec12& noise) {
  const Vec3 omega = gyro_radps - x.bg - noise.segment<3>(NoiseIdx::kGyr);
  const Vec3 a = accel_mps2 - x.ba - noise.segment<3>(NoiseIdx::kAcc);
  const Vec3 acc_world = x.R_world_imu * a + x.gravity.vec();
  NavState out = x;
  out.R_world_imu = math::boxplus(x.R_world_imu, omega * dt_s);
  out.p_world_imu = x.p_world_imu + x.v_world * dt_s + 0.5 * dt_s * dt_s * acc_world;
  out.v_world = x.v_world + acc_world * dt_s;
  out.bg = x.bg + noise.segment<3>(NoiseIdx::kBgRw) * dt_s;
  out.ba = x.ba + noise.segment<3>(NoiseIdx::kBaRw) * dt_s;
  return out;
}

void propagate_step_jacobians(const NavState& x, const Vec3& gyro_radps, const Vec3& accel_mps2,
                              double dt_s, Mat24& F, Mat24x12& G) {
  const Vec3 omega = gyro_radps - x.bg;
  const Vec3 a = accel_mps2 - x.ba;
  const Mat3& R = x.R_world_imu;
  const Mat3 Jr_dt = math::right_jacobian(omega * dt_s) * dt_s;
  const Mat3 R_a_hat = R * math::hat(a);
  const math::Mat32 M_g = math::boxplus_jacobian(x.gravity);
  const double half_dt2 = 0.5 * dt_s * dt_s;

  F.setIdentity();
  F.block<3, 3>(ErrIdx::kRot, ErrIdx::kRot) = math::exp_so3(-omega * dt_s);
  F.block<3, 3>(ErrIdx::kRot, ErrIdx::kBg) = -Jr_dt;
  F.block<3, 3>(ErrIdx::kPos, ErrIdx::kRot) = -half_dt2 * R_a_hat;
  F.block<3, 3>(ErrIdx::kPos, ErrIdx::kVel) = Mat3::Identity() * dt_s;
  F.block<3, 3>(ErrIdx::kPos, ErrIdx::kBa) = -half_dt2 * R;
  F.block<3, 2>(ErrIdx::kPos, ErrIdx::kGrav) = half_dt2 * M_g;
  F.block<3, 3>(ErrIdx::kVel, ErrIdx::kRot) = -dt_s * R_a_hat;
  F.block<3, 3>(ErrIdx::kVel, ErrIdx::kBa) = -dt_s * R;
  F.block<3, 2>(ErrIdx::kVel, ErrIdx::kGrav) = dt_s * M_g;

  G.setZero();
  G.block<3, 3>(ErrIdx::kRot, NoiseIdx::kGyr) = -Jr_dt;
  G.block<3, 3>(ErrIdx::kPos, NoiseIdx::kAcc) = -half_dt2 * R;
  G.block<3, 3>(ErrIdx::kVel, NoiseIdx::kAcc) = -dt_s * R;
  G.block<3, 3>(ErrIdx::kBg, NoiseIdx::kBgRw) = Mat3::Identity() * dt_s;
  G.block<3, 3>(ErrIdx::kBa, NoiseIdx::kBaRw) = Mat3::Identity() * dt_s;
}

void propagate_covariance(const Mat24& F, const Mat24x12& G, const Vec12& q_diag, Mat24& P) {
  constexpr int kRows = ErrIdx::kVel + 3;   // rotation, position, velocity: F's non-identity rows
  constexpr int kCols = ErrIdx::kGrav + 2;  // ... their nonzero columns, up to gravity
  constexpr int kRest = ErrIdx::kDim - kRows;
  const auto F_top = F.topLeftCorner<kRows, kCols>();
  Mat24 FP;  // F P
  FP.topRows<kRows>().noalias() = F_top * P.topRows<kCols>();
  FP.bottomRows<kRest>() = P.bottomRows<kRest>();
  Mat24 P_new;  // F P F^T
  P_new.leftCols<kRows>().noalias() = FP.leftCols<kCols>() * F_top.transpose();
  P_new.rightCols<kRest>() = FP.rightCols<kRest>();
  P_new.noalias() += G * q_diag.asDiagonal() * G.transpose();
  P = 0.5 * (P_new + P_new.transpose());
}

ImuPropagator::ImuPropagator(const ImuNoiseConfig& config) : config_(config) {}

std::expected<void, std::string> ImuPropagator::propagate(NavState& x, Mat24& P,
                                                          std::span<const ImuSample> samples,
                                                          StampNs target_ns) {
  if (auto ok = check_inputs(x, samples, target_ns); !ok) return ok;
  trace_.clear();
  Vec12 q_diag;
  q_diag << Vec3::Constant(config_.gyr_cov), Vec3::Constant(config_.acc_cov),
      Vec3::Constant(config_.b_gyr_cov), Vec3::Constant(config_.b_acc_cov);
  Mat24 F;
  Mat24x12 G;
  const Measured last = walk_steps(
      x, samples, target_ns, [&](const NavState& xb, const Measured& m, double dt_s, StampNs) {
        trace_.push_back(trace_point(xb, m));
        propagate_step_jacobians(xb, m.gyro, m.accel, dt_s, F, G);
        const double scale = m.saturated ? config_.saturated_noise_scale : 1.0;
        propagate_covariance(F, G, scale * q_diag, P);
      });
  trace_.push_back(trace_point(x, last));
  return {};
}

std::expected<void, std::string> ImuPropagator::propagate_constant_velocity(
    NavState& x, Mat24& P, const Vec3& omega_imu_radps, StampNs target_ns,
    const LidarOnlyConfig& noise) {
  if (target_ns < x.stamp_ns) {
    return std::unexpected("imu_propagator: target time " + std::to_string(target_ns) +
                           " ns lies before the state time " + std::to_string(x.stamp_ns) + " ns");
  }
  trace_.clear();
  const double dt = to_seconds(target_ns - x.stamp_ns);
  trace_.push_back(
      {x.stamp_ns, x.R_world_imu, x.p_world_imu, x.v_world, Vec3::Zero(), omega_imu_radps});
  Mat24 F = Mat24::Identity();
  F.block<3, 3>(ErrIdx::kRot, ErrIdx::kRot) = math::exp_so3(-omega_imu_radps * dt);
  F.block<3, 3>(ErrIdx::kPos, ErrIdx::kVel) = Mat3::Identity() * dt;
  const double qa = noise.accel_std * noise.accel_std;
  const double qw = noise.angular_accel_std * noise.angular_accel_std;
  const double dt2 = dt * dt;
  const double dt3 = dt2 * dt;
  Mat24 P_new = F * P * F.transpose();
  P_new.block<3, 3>(ErrIdx::kRot, ErrIdx::kRot) += Mat3::Identity() * (qw * dt3 / 3.0);
  P_new.block<3, 3>(ErrIdx::kPos, ErrIdx::kPos) += Mat3::Identity() * (qa * dt3 / 3.0);
  P_new.block<3, 3>(ErrIdx::kVel, ErrIdx::kVel) += Mat3::Identity() * (qa * dt);
  P_new.block<3, 3>(ErrIdx::kPos, ErrIdx::kVel) += Mat3::Identity() * (qa * dt2 / 2.0);
  P_new.block<3, 3>(ErrIdx::kVel, ErrIdx::kPos) += Mat3::Identity() * (qa * dt2 / 2.0);
  P = 0.5 * (P_new + P_new.transpose());
  x.R_world_imu = math::boxplus(x.R_world_imu, omega_imu_radps * dt);
  x.p_world_imu += x.v_world * dt;
  x.stamp_ns = target_ns;
  trace_.push_back(
      {x.stamp_ns, x.R_world_imu, x.p_world_imu, x.v_world, Vec3::Zero(), omega_imu_radps});
  return {};
}

std::expected<void, std::string> ImuPropagator::propagate_mean(NavState& x,
                                                               std::span<const ImuSample> samples,
                                                               StampNs target_ns) {
  if (auto ok = check_inputs(x, samples, target_ns); !ok) return ok;
  walk_steps(x, samples, target_ns, [](const NavState&, const Measured&, double, StampNs) {});
  return {};
}

}  // namespace liod
