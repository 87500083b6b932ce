#pragma once
/// @file imu_model.hpp
/// A MEMS IMU: white noise and bias random walk per axis, constant initial bias, rate, gravity,
/// optional saturation, and a clock offset between the IMU's and the LiDAR's (true) clock.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "liod/sim/trajectory.hpp"
#include "liod/types/imu_sample.hpp"

namespace liod::sim {

inline constexpr double kStandardGravity = 9.80665;  ///< [m/s^2]

struct ImuModel {
  double rate_hz = 200.0;                                        ///< 100 - 1000 Hz
  double gyro_noise_density = 1.7e-4;                            ///< white noise [rad/s/sqrt(Hz)]
  double accel_noise_density = 2.0e-3;                           ///< white noise [m/s^2/sqrt(Hz)]
  double gyro_bias_random_walk = 2.0e-5;                         ///< [rad/s^2/sqrt(Hz)]
  double accel_bias_random_walk = 3.0e-4;                        ///< [m/s^3/sqrt(Hz)]
  Eigen::Vector3d gyro_bias_initial = Eigen::Vector3d::Zero();   ///< [rad/s]
  Eigen::Vector3d accel_bias_initial = Eigen::Vector3d::Zero();  ///< [m/s^2]
  double gravity_mps2 = kStandardGravity;
  double gyro_range_radps = 0.0;  ///< saturation limit per axis; 0 = none
  double accel_range_mps2 = 0.0;  ///< saturation limit per axis; 0 = none
  /// Stamps are written as true_time + clock_offset (the IMU clock runs ahead by this much).
  double clock_offset_s = 0.0;
};

/// The simulated stream and the true biases at each sample.
struct ImuSimulation {
  std::vector<ImuSample> samples;           ///< stamps on the IMU clock
  std::vector<Eigen::Vector3d> gyro_bias;   ///< true gyro bias at each sample [rad/s]
  std::vector<Eigen::Vector3d> accel_bias;  ///< true accel bias at each sample [m/s^2]
};

/// Samples the trajectory at rate_hz from its start to its end (sample k at true time
/// start + k / rate_hz). Measurement model, body = IMU frame, world z up, g = (0, 0, -gravity):
///   gyro  = omega_body + b_g + n_g,   accel = R_world_body^T (a_world - g) + b_a + n_a,
/// with discrete white noise sigma = density * sqrt(rate) and bias random walk
/// b_{k+1} = b_k + density * sqrt(1 / rate) * N(0, 1) (sample k carries b_k; b_0 = the initial
/// bias). Saturation clamps each axis to +-range and sets ImuSample::saturated. Same seed, same
/// output (std::mt19937_64, a fixed draw order per sample). An invalid trajectory or a
/// non-positive rate gives an empty simulation. Thread-safe (no shared state).
ImuSimulation simulate_imu(const Trajectory& trajectory, const ImuModel& model, std::uint64_t seed);

}  // namespace liod::sim
