#include "liod/sim/imu_model.hpp"

#include <cmath>
#include <random>

namespace liod::sim {

namespace {

/// Clamps each axis to [-range, range] when range > 0; returns true when any axis was clamped.
bool saturate(Eigen::Vector3d& value, double range) {
  if (!(range > 0.0)) return false;
  bool clamped = false;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(value[i]) > range) {
      value[i] = std::copysign(range, value[i]);
      clamped = true;
    }
  }
  return clamped;
}

}  // namespace

ImuSimulation simulate_imu(const Trajectory& trajectory, const ImuModel& model,
                           std::uint64_t seed) {
  ImuSimulation out;
  if (!trajectory.valid() || !(model.rate_hz > 0.0) || !std::isfinite(model.rate_hz)) return out;
  const double period_ns = 1e9 / model.rate_hz;
  const StampNs start_ns = trajectory.start_ns();
  const StampNs span_ns = trajectory.end_ns() - start_ns;
  const StampNs offset_ns = from_seconds(model.clock_offset_s);
  // Sample k at start + round(k * period): no accumulated rounding over long runs.
  const auto count =
      static_cast<std::size_t>(std::floor(static_cast<double>(span_ns) / period_ns + 1e-9)) + 1;

  const double gyro_sigma = model.gyro_noise_density * std::sqrt(model.rate_hz);
  const double accel_sigma = model.accel_noise_density * std::sqrt(model.rate_hz);
  const double gyro_walk_sigma = model.gyro_bias_random_walk * std::sqrt(1.0 / model.rate_hz);
  const double accel_walk_sigma = model.accel_bias_random_walk * std::sqrt(1.0 / model.rate_hz);
  const Eigen::Vector3d gravity_world(0.0, 0.0, -model.gravity_mps2);

  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  auto draw = [&]() { return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)); };

  out.samples.reserve(count);
  out.gyro_bias.reserve(count);
  out.accel_bias.reserve(count);
  Eigen::Vector3d gyro_bias = model.gyro_bias_initial;
  Eigen::Vector3d accel_bias = model.accel_bias_initial;
  for (std::size_t k = 0; k < count; ++k) {
    const StampNs t_ns =
        start_ns + static_cast<StampNs>(std::llround(static_cast<double>(k) * period_ns));
    if (t_ns > trajectory.end_ns()) break;
    const KinematicState state = trajectory.evaluate(t_ns);
    const Eigen::Matrix3d R_world_body = state.q_world_body.toRotationMatrix();
    // Fixed draw order per sample (gyro noise, accel noise, gyro walk, accel walk) keeps the
    // stream reproducible for a seed.
    const Eigen::Vector3d gyro_noise = gyro_sigma * draw();
    const Eigen::Vector3d accel_noise = accel_sigma * draw();
    const Eigen::Vector3d gyro_walk = gyro_walk_sigma * draw();
    const Eigen::Vector3d accel_walk = accel_walk_sigma * draw();

    ImuSample sample;
    sample.stamp_ns = t_ns + offset_ns;
    sample.gyro_radps = state.omega_body + gyro_bias + gyro_noise;
    sample.accel_mps2 =
        R_world_body.transpose() * (state.a_world - gravity_world) + accel_bias + accel_noise;
    const bool gyro_clamped = saturate(sample.gyro_radps, model.gyro_range_radps);
    const bool accel_clamped = saturate(sample.accel_mps2, model.accel_range_mps2);
    sample.saturated = gyro_clamped || accel_clamped;
    out.samples.push_back(sample);
    out.gyro_bias.push_back(gyro_bias);
    out.accel_bias.push_back(accel_bias);

    gyro_bias += gyro_walk;
    accel_bias += accel_walk;
  }
  return out;
}

}  // namespace liod::sim
